"""`glocdiff bag record|play|info`: rosbag2-layout MCAP bags (see glocdiff_ros.bag).

    glocdiff bag record out/run1 /camera/image_raw /scan /sim/ground_truth [--duration 30]
    glocdiff bag play out/run1 [--rate 2] [--loop] [--remap /camera/image_raw:=/cam] [--clock]
    glocdiff bag info out/run1
    glocdiff bag eval out/demo/bag      # the policy replayed offline: ADE/FDE against the driven path
    glocdiff bag depth-view out/demo/bag   # frames, predicted depth and chosen waypoints as a PNG
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading
import time


def _node(name):
    import rclpy

    rclpy.init(signal_handler_options=__import__("rclpy.signals", fromlist=["SignalHandlerOptions"])
               .SignalHandlerOptions.NO)
    return rclpy.create_node(name)


def record(args) -> int:
    import rclpy
    from rclpy.qos import QoSProfile

    from glocdiff_ros.bag import BagWriter, qos_to_dict, type_class

    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    node = _node("glocdiff_bag_recorder")
    writer = BagWriter(args.output)
    lock = threading.Lock()
    subscribed: dict = {}
    wanted = list(args.topics)
    deadline = time.monotonic() + args.discovery_timeout
    last_flush = time.monotonic()
    t_end = None   # --duration counts from the moment every named topic is subscribed
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and (t_end is None or time.monotonic() < t_end):
            for topic, types in node.get_topic_names_and_types():
                if topic in subscribed or not (args.all or topic in wanted):
                    continue
                cls = type_class(types[0])
                if cls is None:
                    print(f"bag record: skipping {topic}: unknown message type {types[0]}", file=sys.stderr)
                    subscribed[topic] = None
                    continue
                infos = node.get_publishers_info_by_topic(topic)
                if not infos:      # only subscribers so far: wait for a publisher, to record its QoS
                    continue
                qos = [qos_to_dict(i.qos_profile) for i in infos]
                writer.add_topic(topic, types[0], qos)
                profile = infos[0].qos_profile if infos else QoSProfile(depth=10)
                # deep: a burst (a clock at 100 Hz, guidance on every pose) waits here, not lost
                profile = QoSProfile(depth=max(200, profile.depth), reliability=profile.reliability,
                                     durability=profile.durability)

                def cb(data, topic=topic):
                    with lock:
                        writer.write(topic, data, time.time_ns())

                subscribed[topic] = node.create_subscription(cls, topic, cb, profile, raw=True)
                print(f"bag record: {topic} [{types[0]}]", flush=True)
            missing = [t for t in wanted if t not in subscribed]
            if args.duration > 0 and t_end is None and subscribed and (not missing or time.monotonic() > deadline):
                t_end = time.monotonic() + args.duration
            if missing and time.monotonic() > deadline and not subscribed:
                print(f"bag record: no publisher for {', '.join(missing)} after {args.discovery_timeout} s",
                      file=sys.stderr)
                return 2
            # every ready message, for a while, before the next (costly) look at the graph: one
            # message per graph query capped recording near 300 msg/s and dropped messages
            busy_until = time.monotonic() + 0.25
            while time.monotonic() < busy_until and not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - last_flush > 1.0:
                with lock:
                    writer.flush()
                last_flush = time.monotonic()
    finally:
        with lock:
            writer.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    n = sum(t.count for t in writer.topics.values())
    print(f"bag record: {n} messages on {len(writer.topics)} topics -> {args.output}", flush=True)
    return 0


def _profile(d: dict):
    """The QoS a topic was recorded with (latched topics stay latched), depth at least 100."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    durability = {"transient_local": DurabilityPolicy.TRANSIENT_LOCAL}.get(str(d.get("durability", "")).lower(),
                                                                        DurabilityPolicy.VOLATILE)
    reliability = {"best_effort": ReliabilityPolicy.BEST_EFFORT}.get(str(d.get("reliability", "")).lower(),
                                                                   ReliabilityPolicy.RELIABLE)
    depth = d.get("depth", 10)
    # a deep history: a subscriber that is briefly busy must not lose what a replay sends it
    return QoSProfile(depth=max(100, int(depth) if isinstance(depth, int) else 100), durability=durability,
                      reliability=reliability)


def play(args) -> int:
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from glocdiff_ros.bag import BagReader, type_class
    from glocdiff_ros.ros.conversions import sec_to_stamp

    reader = BagReader(args.bag)
    remap = dict(r.split(":=", 1) for r in args.remap or [])
    topics = reader.topics()
    if args.topics:
        topics = {t: ty for t, ty in topics.items() if t in args.topics}
    if not topics:
        print(f"bag play: no matching topics in {args.bag}", file=sys.stderr)
        return 2
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    node = _node("glocdiff_bag_player")
    offered = reader.offered_qos()
    pubs, gate = {}, {}
    for topic, msgtype in topics.items():
        cls = type_class(msgtype)
        if cls is None:
            print(f"bag play: skipping {topic}: unknown message type {msgtype!r}", file=sys.stderr)
            continue
        profile = _profile(offered.get(topic, {}))
        pubs[topic] = node.create_publisher(cls, remap.get(topic, topic), profile)
        if profile.reliability == ReliabilityPolicy.RELIABLE:   # flow control: see below
            gate[topic] = [0, profile.depth // 2]
    clock_pub = node.create_publisher(Clock, "/clock", 10) if args.clock else None
    if args.wait_subscribers > 0:
        deadline = time.monotonic() + args.wait_subscribers
        while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.05)
    count = 0
    try:
        while not stop.is_set():
            t0_bag = t0_wall = None
            next_clock = 0.0
            for m in reader.messages(list(pubs)):
                if stop.is_set():
                    break
                if t0_bag is None:
                    t0_bag, t0_wall = m.log_time_ns, time.monotonic()
                target = t0_wall + (m.log_time_ns - t0_bag) / 1e9 / args.rate
                while not stop.is_set():
                    now = time.monotonic()
                    if clock_pub is not None and now >= next_clock:
                        bag_now = t0_bag + (now - t0_wall) * args.rate * 1e9
                        clock_pub.publish(Clock(clock=sec_to_stamp(min(bag_now, m.log_time_ns) / 1e9)))
                        next_clock = now + 0.01
                    if now >= target:
                        break
                    time.sleep(min(0.005, target - now))
                pubs[m.topic].publish(m.data)
                count += 1
                g = gate.get(m.topic)
                if g is not None:   # a reliable writer overwrites unacknowledged messages once its
                    g[0] += 1       # history is full (fast play lost 60% of them): wait for acks at half
                    if g[0] % g[1] == 0:
                        pubs[m.topic].wait_for_all_acked(Duration(seconds=1.0))
            if not args.loop:
                break
        for pub in pubs.values():   # what is still in flight reaches the subscribers before we go
            pub.wait_for_all_acked(Duration(seconds=5.0))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    for w in reader.warnings:
        print(f"bag play: warning: {w}", file=sys.stderr)
    print(f"bag play: {count} messages published", flush=True)
    return 0


def info(args) -> int:
    from glocdiff_ros.bag import BagReader

    reader = BagReader(args.bag)
    counts, types, first, last = {}, {}, None, None
    for m in reader.messages():
        counts[m.topic] = counts.get(m.topic, 0) + 1
        types[m.topic] = m.msgtype
        first = m.log_time_ns if first is None else min(first, m.log_time_ns)
        last = m.log_time_ns if last is None else max(last, m.log_time_ns)
    print(f"bag {args.bag}: {sum(counts.values())} messages, {((last or 0) - (first or 0)) / 1e9:.2f} s")
    for t in sorted(counts):
        print(f"  {t:<32} {types[t]:<36} {counts[t]}")
    for w in reader.warnings:
        print(f"  warning: {w}")
    return 0


def main(argv=None) -> int:
    import warnings

    if argv is None:
        argv = sys.argv[1:]
    if argv and argv[0] == "eval":
        from glocdiff_ros.tools.bag_eval import main as eval_main

        return eval_main(argv[1:])
    if argv and argv[0] == "depth-view":
        from glocdiff_ros.tools.depth_view import main as view_main

        return view_main(argv[1:])

    warnings.simplefilter("ignore")  # BagReader warnings are printed as lines, not tracebacks
    ap = argparse.ArgumentParser(prog="glocdiff bag", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="verb", required=True)
    r = sub.add_parser("record", help="record topics to an MCAP bag")
    r.add_argument("output", help="bag folder to create")
    r.add_argument("topics", nargs="*")
    r.add_argument("-a", "--all", action="store_true", help="every topic")
    r.add_argument("--duration", type=float, default=0.0,
                   help="s from the moment the named topics are subscribed (0: until Ctrl-C / SIGTERM)")
    r.add_argument("--discovery-timeout", type=float, default=10.0)
    p = sub.add_parser("play", help="publish a bag's messages")
    p.add_argument("bag")
    p.add_argument("--topics", nargs="*")
    p.add_argument("--rate", type=float, default=1.0)
    p.add_argument("--loop", action="store_true")
    p.add_argument("--remap", action="append", metavar="FROM:=TO")
    p.add_argument("--clock", action="store_true", help="publish /clock from the bag's time")
    p.add_argument("--wait-subscribers", type=float, default=0.0, help="s to wait for subscribers first")
    i = sub.add_parser("info", help="a bag's topics, types, counts and time span")
    # dispatched above, before this parser: listed here so that --help names them
    sub.add_parser("eval", help="the policy replayed on a recorded run: ADE/FDE against the path driven (glocdiff bag eval -h)")
    sub.add_parser("depth-view", help="frames of a bag with the chosen waypoints and the predicted depth "
                   "(glocdiff bag depth-view -h)")
    i.add_argument("bag")
    args = ap.parse_args(argv)
    if args.verb == "record" and not (args.topics or args.all):
        ap.error("record: name topics or --all")
    try:
        return {"record": record, "play": play, "info": info}[args.verb](args)
    except Exception as e:  # noqa: BLE001
        from glocdiff_ros.core.errors import GlocDiffError

        if isinstance(e, GlocDiffError):
            print(f"glocdiff bag {args.verb}: {e}", file=sys.stderr)
            return 2
        raise
