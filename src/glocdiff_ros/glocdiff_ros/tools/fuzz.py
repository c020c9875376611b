"""`glocdiff fuzz`: attack a running sim graph with malformed messages, then drive it to a goal.

Starts params/sim_bringup.yaml on a generated apartment (a private ROS domain, loopback
only), finds every topic and service that the graph's nodes subscribe to or serve (not
/clock, the parameter and lifecycle services or the simulator's episode loader), and for --seconds sends each of them generated
malformed messages (ros/fuzz.py: NaN and inf in every float, empty and huge arrays, images
whose data is not their size, wrong encodings and frame ids, stamps far in the past and
future), plus malformed NavigateToGoal goals. Meanwhile it watches the controller's /cmd_vel
(the fuzzer's own /cmd_vel messages are told apart by their values) against the controller's
limits. Then the fuzzing stops, every goal still running is cancelled (the action's cancel-all
request: a fuzzed goal may have been a valid one), the simulator puts the robot back at the
episode's start (the fuzzed /cmd_vel drove it around), and the graph must still reach that
episode's goal; a try that does not prints each node's newest /diagnostics line. Counts each node's
warnings, and whether any node died or printed a traceback. Exit 0 when no node died, every
speed stayed inside the limits and the goal was reached. Last line: JSON."""
from __future__ import annotations

import argparse
import collections
import json
import math
import threading
import time
from pathlib import Path

SKIPPED_TOPICS = ("/clock", "/parameter_events")   # time itself, and the parameter services' events
# the simulator's episode loader moves the robot into another world by design (its bad requests
# are refused by name, fuzzed in the suite): a goal in the first world would then mean nothing
SKIPPED_SERVICES = ("/sim/load_episode",)
REAL_FRAMES = ("map", "odom", "base_link", "laser", "camera_link")   # used in a share of the messages


def _publisher_qos(infos):
    """A publisher QoS that every subscription on the topic accepts: reliable, transient local,
    and a liveliness lease where one is asked for."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    leases = [i.qos_profile.liveliness_lease_duration for i in infos]
    if any(lease.nanoseconds > 0 and lease.nanoseconds < 10 ** 15 for lease in leases):
        qos.liveliness = LivelinessPolicy.AUTOMATIC
        qos.liveliness_lease_duration = Duration(seconds=0.1)
    return qos


def _import_type(name: str):
    import importlib

    package, kind, cls = name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), cls)


def _restart_episode(node, nav, episode: int) -> bool:
    """The simulator's /sim/load_episode for `episode` of the loaded world: True once it did."""
    from glocdiff_msgs.srv import LoadEpisode

    client = node.create_client(LoadEpisode, "/sim/load_episode")
    if not client.wait_for_service(timeout_sec=10.0):
        return False
    done = threading.Event()
    futures = []
    nav._in_executor(lambda: futures.append(client.call_async(LoadEpisode.Request(episode=episode))))
    futures[0].add_done_callback(lambda _: done.set())
    ok = done.wait(10.0) and futures[0].result().success
    time.sleep(1.0)                                       # poses from the new start reach every node
    return bool(ok)


def _cancel_every_goal(node, nav, navigator_state, timeout: float = 10.0) -> bool:
    """The action's cancel service with an empty request (a zero goal id and stamp: every goal,
    as ROS 2 actions define it), then until the navigator reports no goal running: a fuzzed goal
    the navigator accepted, whose answer came too late to be cancelled by its handle, would
    otherwise refuse the goal afterwards. True once the navigator is idle."""
    from action_msgs.srv import CancelGoal

    from glocdiff_msgs.msg import NavStatus

    client = node.create_client(CancelGoal, "navigate_to_goal/_action/cancel_goal")
    if not client.wait_for_service(timeout_sec=timeout):
        return False
    done, futures = threading.Event(), []
    nav._in_executor(lambda: futures.append(client.call_async(CancelGoal.Request())))
    futures[0].add_done_callback(lambda _: done.set())
    done.wait(timeout)
    deadline = time.monotonic() + timeout
    active = (None, NavStatus.NAVIGATING, NavStatus.RECOVERING)     # None: no status heard since
    while navigator_state[0] in active and time.monotonic() < deadline:
        time.sleep(0.1)
    return navigator_state[0] not in active


def _node_states(diagnostics: dict) -> str:
    """Each node's newest /diagnostics line: why a graph that did not reach its goal held."""
    levels = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}
    return "; ".join(f"{name.lstrip('/')} {levels.get(level, level)} '{message}'"
                     for name, (level, message) in sorted(diagnostics.items()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff fuzz", description=__doc__)
    ap.add_argument("--seconds", type=float, default=30.0, help="how long to fuzz (wall seconds)")
    ap.add_argument("--messages", type=int, default=0,
                    help="stop once this many malformed messages are sent (--seconds stays the cap); 0: no count, "
                         "fuzz for --seconds. A count makes a run the same size on a slow machine as on a fast one")
    ap.add_argument("--rate", type=float, default=500.0, help="malformed messages a second, over all topics")
    ap.add_argument("--pool", type=int, default=40, help="messages made per topic before the attack, sent in turn")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--world-seed", type=int, default=7)
    ap.add_argument("--goal-timeout", type=float, default=150.0, help="s (sim time) for the goal afterwards")
    ap.add_argument("--attempts", type=int, default=2,
                    help="tries at the goal afterwards, each from the episode's start (the policy misses some goals)")
    ap.add_argument("--models", default="models")
    ap.add_argument("--log", default="out/fuzz/graph.log", help="every node's output, prefixed by its name")
    ap.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE", help="override a node parameter")
    args = ap.parse_args(argv)
    from glocdiff_ros.tools.cli import sets_or_exit

    extra = sets_or_exit(ap, args.set)
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from rclpy.action import ActionClient

    from glocdiff_msgs.action import NavigateToGoal
    from glocdiff_msgs.msg import NavStatus
    from glocdiff_ros.core.controller import ControllerConfig
    from glocdiff_ros.core.settings import ControllerNodeConfig, project_root, read_params
    from glocdiff_ros.navigator_client import GlocDiffNavigator
    from glocdiff_ros.ros.fuzz import MessageFuzzer, twist_key
    from glocdiff_ros.sim.world import WorldConfig, generate_world
    from glocdiff_ros.tools.bringup import graph_session, node_names, sim_episode_graph, wait_for_graph

    root = project_root()
    world = generate_world(args.world_seed, WorldConfig(style="apartment", size=(8.0, 10.0)))
    ep = min(world.episodes, key=lambda e: abs(e.geodesic - 5.0))       # a goal some 5 m away
    specs = sim_episode_graph(world, root / "out" / "fuzz" / "world", world.episodes.index(ep), args.models, extra)
    overrides = extra
    names = node_names(specs)
    params = {**read_params("controller_node"), **overrides.get("controller_node", {})}
    limits = ControllerConfig(**{k: v for k, v in params.items() if k in ControllerConfig.__dataclass_fields__})
    recovery_speed = float(params.get("recovery_angular_speed", ControllerNodeConfig.recovery_angular_speed))
    sent_twists, speeds, lock = set(), {"linear": 0.0, "angular": 0.0, "nonfinite": 0, "commands": 0}, threading.Lock()

    def on_cmd(msg):
        key = twist_key(msg)
        with lock:
            if key in sent_twists:
                return
            speeds["commands"] += 1
            v, w = msg.linear.x, msg.angular.z
            if not (math.isfinite(v) and math.isfinite(w)):
                speeds["nonfinite"] += 1
                return
            speeds["linear"], speeds["angular"] = max(speeds["linear"], abs(v)), max(speeds["angular"], abs(w))

    fuzzer = MessageFuzzer(args.seed, real_frames=REAL_FRAMES)
    counts = collections.Counter()
    goal_handles, goal_count = [], [0]
    navigator_state, diagnostics = [None], {}

    def on_status(msg):
        navigator_state[0] = msg.state

    def on_diagnostics(msg):
        for status in msg.status:
            diagnostics[status.name] = (int.from_bytes(status.level, "little") if isinstance(status.level, bytes)
                                        else int(status.level), status.message)
    Path(args.log).parent.mkdir(parents=True, exist_ok=True)
    with open(args.log, "w") as log, graph_session("glocdiff_fuzz", out=log) as (graph, node):
        node.create_subscription(Twist, "/cmd_vel", on_cmd, 100)
        node.create_subscription(NavStatus, "/glocdiff/status", on_status, 10)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diagnostics, 50)
        nav = GlocDiffNavigator(node=node)
        try:
            for s in specs:
                graph.start(s)
            wait_for_graph(graph, node, names)
            if not nav.wait_for_server(60):
                print("glocdiff fuzz: navigator_node's action server did not come up")
                return 1
            time.sleep(2.0)                                   # subscriptions of every node discovered
            topics, services = {}, {}
            for name in names:
                for topic, types in node.get_subscriber_names_and_types_by_node(name, "/"):
                    if topic not in SKIPPED_TOPICS and "/_action/" not in topic:   # actions: as goals
                        topics.setdefault(topic, types[0])
                for service, types in node.get_service_names_and_types_by_node(name, "/"):
                    # the parameter and lifecycle services are management, not input: a well-formed
                    # request to shut a node down is obeyed, as it should be
                    if not types[0].startswith(("rcl_interfaces/", "type_description_interfaces/", "lifecycle_msgs/")) \
                            and "/_action/" not in service and service not in SKIPPED_SERVICES:
                        services.setdefault(service, types[0])
            pubs = {t: node.create_publisher(_import_type(ty), t,
                                             _publisher_qos(node.get_subscriptions_info_by_topic(t)))
                    for t, ty in sorted(topics.items())}
            clients, made = {}, []

            def make_clients():                               # waitables: made where the node is spun
                clients.update({s: (node.create_client(_import_type(ty), s), _import_type(ty))
                                for s, ty in services.items()})
                made.append(ActionClient(node, NavigateToGoal, "navigate_to_goal"))

            nav._in_executor(make_clients)
            action = made[0]
            time.sleep(1.0)                                   # the publishers matched

            def hostile_calls():                              # in the spinning thread (rclpy's clients)
                for s, (client, srv) in clients.items():
                    client.call_async(fuzzer.message(srv.Request))
                    counts["service " + s] += 1
                goal = fuzzer.message(NavigateToGoal.Goal)
                fut = action.send_goal_async(goal)
                fut.add_done_callback(lambda f: goal_handles.append(f.result()))
                goal_count[0] += 1

            calls = node.create_timer(0.1, hostile_calls)
            pool = {t: [fuzzer.message(p.msg_type) for _ in range(args.pool)] for t, p in pubs.items()}
            with lock:
                sent_twists.update(twist_key(m) for m in pool.get("/cmd_vel", []))
            size = f"{args.messages} messages (at most {args.seconds:.0f} s)" if args.messages else f"{args.seconds:.0f} s"
            print(f"fuzzing {len(pubs)} topics and {len(clients)} services for {size}: "
                  + ", ".join(sorted(pubs) + sorted(clients)), flush=True)
            t0, period, k = time.monotonic(), 1.0 / args.rate, 0
            order = sorted(pubs)
            while time.monotonic() - t0 < args.seconds and not (args.messages and k >= args.messages):
                topic = order[k % len(order)]
                pubs[topic].publish(pool[topic][(k // len(order)) % len(pool[topic])])
                counts[topic] += 1
                k += 1
                time.sleep(max(0.0, t0 + k * period - time.monotonic()))
            nav._in_executor(calls.cancel)
            fuzz_wall = time.monotonic() - t0
            for pub in pubs.values():
                node.destroy_publisher(pub)
            time.sleep(1.0)                                   # the last goals' answers
            for handle in list(goal_handles):                 # a malformed goal may have been a valid one
                if handle is not None and handle.accepted:
                    nav._in_executor(lambda h=handle: h.cancel_goal_async())
            time.sleep(3.0)                                   # the navigator ends what was accepted
            navigator_state[0] = None                         # from here on, only the navigator's statuses
            diagnostics.clear()
            dead = sorted(n for n, p in graph.procs.items() if p.poll() is not None)
            reached, result, restarted, attempts = False, None, False, 0
            # the policy misses some goals on its own (the benchmark measures how many): more
            # tries from the start (--attempts) tell a graph that still works from one the fuzz broke
            while not dead and not reached and attempts < max(1, args.attempts):
                attempts += 1
                if not _cancel_every_goal(node, nav, navigator_state):
                    print(f"goal afterwards, try {attempts}: the navigator still runs a goal after cancelling "
                          f"every goal; {_node_states(diagnostics)}", flush=True)
                # the fuzzed /cmd_vel drove the robot somewhere: back to the start
                restarted = _restart_episode(node, nav, world.episodes.index(ep))
                accepted = restarted and nav.go_to_pose(*ep.goal, timeout=args.goal_timeout)
                if restarted and not accepted:
                    print(f"goal afterwards, try {attempts}: refused by the navigator; {_node_states(diagnostics)}",
                          flush=True)
                if accepted:
                    deadline = time.monotonic() + args.goal_timeout * 2 + 30
                    while not nav.is_task_complete(0.5) and time.monotonic() < deadline:
                        pass
                    result = nav.get_result()
                    reached = result is not None and result.error_code == 0
                    if not reached:
                        print(f"goal afterwards, try {attempts}: "
                              f"{nav.code_name(result.error_code) + ': ' + result.error_msg if result else 'no result'}; "
                              f"{_node_states(diagnostics)}", flush=True)
                dead = sorted(n for n, p in graph.procs.items() if p.poll() is not None)
            dead = sorted(n for n, p in graph.procs.items() if p.poll() is not None)
            outputs = {n: graph.output(n) for n in graph.procs}
        finally:
            nav.destroy()
    warnings = {n: sum(1 for line in out.splitlines() if "[WARN]" in line or "[ERROR]" in line)
                for n, out in outputs.items()}
    tracebacks = {n: out.count("Traceback") for n, out in outputs.items() if "Traceback" in out}
    messages = sum(v for key, v in counts.items() if not key.startswith("service "))
    inside = (speeds["nonfinite"] == 0 and speeds["linear"] <= limits.max_linear + 1e-6
              and speeds["angular"] <= max(limits.max_angular, recovery_speed) + 1e-6)
    print(f"{messages} malformed messages on {len(pubs)} topics ({messages / fuzz_wall:.0f}/s), "
          f"{sum(v for key, v in counts.items() if key.startswith('service '))} service requests, "
          f"{goal_count[0]} goals; node deaths: {len(dead)}{' (' + ', '.join(dead) + ')' if dead else ''}")
    print(f"controller's /cmd_vel ({speeds['commands']} commands): |v| <= {speeds['linear']:.3f} m/s, "
          f"|w| <= {speeds['angular']:.3f} rad/s, {speeds['nonfinite']} not finite (limits {limits.max_linear} m/s, "
          f"{limits.max_angular} rad/s): {'inside' if inside else 'OUTSIDE'}")
    print(f"goal afterwards, from the episode's start again ({'restarted' if restarted else 'NOT restarted'}): "
          f"{'reached' if reached else 'NOT reached'}"
          + (f" ({result.error_msg})" if result is not None and result.error_msg else ""))
    print("warnings and errors logged, per node: " + ", ".join(f"{n} {c}" for n, c in warnings.items()))
    if tracebacks:
        print("tracebacks: " + ", ".join(f"{n} {c}" for n, c in tracebacks.items()))
    print(f"every node's output: {args.log}")
    print(json.dumps({"messages": messages, "topics": len(pubs), "services": len(clients), "goals": goal_count[0],
                      "seconds": round(fuzz_wall, 1), "node_deaths": len(dead), "dead": dead,
                      "max_linear": round(speeds["linear"], 4), "max_angular": round(speeds["angular"], 4),
                      "nonfinite_commands": speeds["nonfinite"], "speeds_inside_limits": inside,
                      "goal_reached_after": reached, "goal_attempts": attempts, "restarted": restarted, "tracebacks": sum(tracebacks.values()),
                      "warnings": warnings, "per_topic": dict(sorted(counts.items()))}))
    return 0 if not dead and inside and reached else 1


if __name__ == "__main__":
    raise SystemExit(main())
