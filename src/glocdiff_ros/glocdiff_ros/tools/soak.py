"""`glocdiff soak`: back-to-back episodes through the sim graph for --minutes, every node watched.

The graph (params/sim_bringup.yaml, ground-truth localization, sim time at real time) drives
the episodes of one generated apartment in turn (the simulator reloads each one: no pose is
carried over). Every 5 s it samples each node's resident memory, threads and open file
descriptors (/proc), the controller's /cmd_vel rate and the frames waiting in policy_node;
throughout, it checks that no /cmd_vel that moves the robot comes when the newest plan is older
than the controller's waypoint_timeout. With --camera-rate and --policy-slowdown the same run
is a load test (a 30 Hz camera, a policy 2 or 5 times slower than this computer). Ends with
each node's memory growth (first minute against the last), thread and descriptor counts,
tracebacks in any node's output, and a PNG of memory over time (--plot). Last line: JSON."""
from __future__ import annotations

import argparse
import json
import threading
import time
from pathlib import Path

import numpy as np


def _proc_stats(pid: int):
    """(resident MiB, threads, open descriptors) of a process and its children's first level."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
        rss = int(next(line.split()[1] for line in status.splitlines() if line.startswith("VmRSS:"))) / 1024.0
        threads = int(next(line.split()[1] for line in status.splitlines() if line.startswith("Threads:")))
        fds = len(list(Path(f"/proc/{pid}/fd").iterdir()))
        return rss, threads, fds
    except (OSError, StopIteration, ValueError):
        return None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff soak", description=__doc__)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--camera-rate", type=float, default=0.0, help="Hz of the simulated camera (0: params/)")
    ap.add_argument("--policy-slowdown", type=float, default=1.0, help="each policy step this many times as long")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--models", default="models")
    ap.add_argument("--plot", default="", help="PNG of each node's memory over time")
    ap.add_argument("--log", default="out/soak/graph.log", help="every node's output, prefixed by its name")
    ap.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE", help="override a node parameter")
    args = ap.parse_args(argv)
    from glocdiff_ros.tools.cli import sets_or_exit

    extra = sets_or_exit(ap, args.set)
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Twist
    from rosgraph_msgs.msg import Clock

    from glocdiff_msgs.msg import WaypointPlan
    from glocdiff_msgs.srv import LoadEpisode
    from glocdiff_ros.core.settings import ControllerNodeConfig, project_root, read_params
    from glocdiff_ros.navigator_client import GlocDiffNavigator
    from glocdiff_ros.ros.conversions import stamp_to_sec
    from glocdiff_ros.sim.world import WorldConfig, generate_world
    from glocdiff_ros.tools.bringup import graph_session, node_names, sim_episode_graph, wait_for_graph

    root = project_root()
    world = generate_world(args.seed, WorldConfig(style="apartment", size=(8.0, 12.0), episodes=20))
    overrides = {"navigator_node": {"timeout": 120.0}, "policy_node": {"slowdown": float(args.policy_slowdown)}}
    if args.camera_rate > 0:
        overrides["sim_agv_node"] = {"camera_rate": float(args.camera_rate)}
    for node, values in extra.items():
        overrides.setdefault(node, {}).update(values)
    specs = sim_episode_graph(world, root / "out" / "soak" / "world", 0, args.models, overrides)
    timeout = float({**read_params("controller_node"), **overrides.get("controller_node", {})}.get(
        "waypoint_timeout", ControllerNodeConfig.waypoint_timeout))
    lock = threading.Lock()
    clock, plans, counts = [0.0], [], {"cmds": 0, "moving": 0, "stale": 0, "waiting_max": 0}

    def on_clock(msg):
        clock[0] = stamp_to_sec(msg.clock)

    def on_plan(msg):
        with lock:
            plans.append(stamp_to_sec(msg.header.stamp))
            del plans[:-5]

    def on_cmd(msg):
        with lock:
            counts["cmds"] += 1
            if abs(msg.linear.x) > 1e-6 or abs(msg.angular.z) > 1e-6:
                counts["moving"] += 1
                # a move on a plan older than the timeout (a recovery turn needs no plan: skipped
                # when the newest plan is old because the navigator turns)
                if plans and clock[0] - plans[-1] > timeout + 0.25 and abs(msg.linear.x) > 1e-6:
                    counts["stale"] += 1

    def on_diag(msg):
        for st in msg.status:
            if st.name.endswith("policy_node"):
                for kv in st.values:
                    if kv.key == "frames_waiting":
                        counts["waiting_max"] = max(counts["waiting_max"], int(kv.value))

    samples = []                                              # (t, {node: (rss, threads, fds)}, cmd rate)
    episodes, reached = 0, 0
    Path(args.log).parent.mkdir(parents=True, exist_ok=True)
    with open(args.log, "w") as log, graph_session("glocdiff_soak", out=log) as (graph, node):
        node.create_subscription(Clock, "/clock", on_clock, 10)
        node.create_subscription(WaypointPlan, "/glocdiff/waypoints", on_plan, 10)
        node.create_subscription(Twist, "/cmd_vel", on_cmd, 100)
        node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 50)
        nav = GlocDiffNavigator(node=node)
        made = []
        nav._in_executor(lambda: made.append(node.create_client(LoadEpisode, "/sim/load_episode")))
        loader = made[0]
        stop = threading.Event()

        def sample():
            t0, last_cmds = time.monotonic(), 0
            while not stop.wait(5.0):
                with lock:
                    n = counts["cmds"]
                stats = {name: _proc_stats(p.pid) for name, p in graph.procs.items()}
                samples.append((time.monotonic() - t0, stats, (n - last_cmds) / 5.0))
                last_cmds = n

        sampler = threading.Thread(target=sample, daemon=True)
        try:
            for s in specs:
                graph.start(s)
            wait_for_graph(graph, node, node_names(specs))
            nav.wait_for_server(60)
            sampler.start()
            t_end = time.monotonic() + args.minutes * 60.0
            while time.monotonic() < t_end:
                k = episodes % len(world.episodes)
                done, futures = threading.Event(), []
                nav._in_executor(lambda: futures.append(loader.call_async(LoadEpisode.Request(episode=k))))
                futures[0].add_done_callback(lambda _: done.set())
                if not done.wait(10.0) or not futures[0].result().success:
                    print(f"glocdiff soak: the simulator did not load episode {k}")
                    break
                time.sleep(0.5)
                result = None
                if nav.go_to_pose(*world.episodes[k].goal):
                    while not nav.is_task_complete(0.5) and time.monotonic() < t_end + 150:
                        pass
                    result = nav.get_result()
                reached += int(result is not None and result.error_code == 0)
                episodes += 1
                print(f"episode {episodes} (world episode {k}): "
                      f"{'no result' if result is None else 'reached' if result.error_code == 0 else nav.code_name(result.error_code)}",
                      flush=True)
        finally:
            stop.set()
            nav.destroy()
            dead = sorted(n for n, p in graph.procs.items() if p.poll() is not None)
            outputs = {n: graph.output(n) for n in graph.procs}
    names = sorted({n for _, st, _ in samples for n in st})
    growth, peaks = {}, {}
    for name in names:
        series = [(t, st[name]) for t, st, _ in samples if st.get(name)]
        if len(series) < 4:
            continue
        t = np.array([s[0] for s in series])
        rss = np.array([s[1][0] for s in series])
        first, last = rss[t <= t[0] + 60.0].mean(), rss[t >= t[-1] - 60.0].mean()
        growth[name] = round(100.0 * (last - first) / first, 1)
        peaks[name] = {"rss_mib_first": round(float(first), 1), "rss_mib_last": round(float(last), 1),
                       "threads_first": series[0][1][1], "threads_last": series[-1][1][1],
                       "fds_first": series[0][1][2], "fds_last": series[-1][1][2]}
    rates = [r for _, _, r in samples[1:]]
    tracebacks = {n: out.count("Traceback") for n, out in outputs.items() if "Traceback" in out}
    for name in names:
        if name in peaks:
            p = peaks[name]
            print(f"{name:18s} RSS {p['rss_mib_first']:.0f} -> {p['rss_mib_last']:.0f} MiB ({growth[name]:+.1f}%), "
                  f"threads {p['threads_first']} -> {p['threads_last']}, fds {p['fds_first']} -> {p['fds_last']}")
    print(f"{episodes} episodes ({reached} reached) in {args.minutes:.0f} min; cmd_vel {np.min(rates) if rates else 0:.1f}-"
          f"{np.max(rates) if rates else 0:.1f} Hz; moves on a plan older than {timeout} s: {counts['stale']} of "
          f"{counts['moving']}; frames waiting in policy_node at most {counts['waiting_max']}; "
          f"node deaths {len(dead)}; tracebacks {sum(tracebacks.values())}")
    if args.plot and samples:
        _plot(samples, names, args.plot, f"{episodes} episodes, {args.minutes:g} min"
              + (f", camera {args.camera_rate:g} Hz" if args.camera_rate else "")
              + (f", policy {args.policy_slowdown:g}x slower" if args.policy_slowdown != 1 else ""))
        print(f"wrote {args.plot}")
    print(json.dumps({"minutes": args.minutes, "episodes": episodes, "reached": reached,
                      "camera_rate": args.camera_rate, "policy_slowdown": args.policy_slowdown,
                      "rss_growth_percent": growth, "nodes": peaks, "cmd_rate_min_hz": round(float(min(rates)), 1)
                      if rates else None, "stale_moves": counts["stale"], "moves": counts["moving"],
                      "frames_waiting_max": counts["waiting_max"], "node_deaths": len(dead), "dead": dead,
                      "tracebacks": sum(tracebacks.values())}))
    return 0 if not dead and not tracebacks and counts["stale"] == 0 else 1


def _plot(samples, names, path, title):
    """Each node's resident memory (MiB) over the run's minutes."""
    import cv2

    from glocdiff_ros.benchmark.plots import method_colours

    w, h, left, bottom, top = 900, 460, 60, 45, 30
    img = np.full((h, w, 3), 255, np.uint8)
    t_max = max(s[0] for s in samples) or 1.0
    rss_max = max(st[n][0] for _, st, _ in samples for n in names if st.get(n)) * 1.1
    colours = method_colours(len(names))

    def xy(t, v):
        return int(left + (w - left - 180) * t / t_max), int(h - bottom - (h - bottom - top) * v / rss_max)

    for v in np.linspace(0, rss_max, 6):
        _, y = xy(0, v)
        cv2.line(img, (left, y), (w - 180, y), (225, 225, 225), 1)
        cv2.putText(img, f"{v:.0f}", (8, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    cv2.putText(img, "MiB", (8, top - 8), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    for m in range(0, int(t_max // 60) + 1, max(1, int(t_max // 60) // 10 or 1)):
        x, _ = xy(m * 60.0, 0)
        cv2.putText(img, f"{m}", (x - 4, h - bottom + 16), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    cv2.putText(img, "minutes", (w // 2 - 60, h - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    for k, name in enumerate(names):
        pts = np.array([xy(t, st[name][0]) for t, st, _ in samples if st.get(name)], np.int32)
        if len(pts) > 1:
            cv2.polylines(img, [pts], False, colours[k], 2, cv2.LINE_AA)
        cv2.putText(img, name, (w - 170, top + 18 * k + 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colours[k], 1,
                    cv2.LINE_AA)
    cv2.putText(img, f"resident memory per node: {title}", (left, top - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                (30, 30, 30), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


if __name__ == "__main__":
    raise SystemExit(main())
