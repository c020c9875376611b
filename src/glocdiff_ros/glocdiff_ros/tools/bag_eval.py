"""`glocdiff bag eval <bag>`: a recorded run replayed through the policy offline, as
policy_node would run it. Where the bag holds the live plans (/glocdiff/waypoints), each is
remade from the inputs its stamps name (core.replay: its context frames, pose, guidance and
goal), and the table says how many came out the same to the bit; a bag without them (a robot
that recorded only its sensors) is predicted on as the live node does (core.loop's context
schedule, the newest pose and guidance at each frame). Each prediction is set against the path
the robot actually took next (ADE: mean distance over the points both have, FDE: at the last),
and drawn as a PNG overlay over the floor plan.

The bag needs /glocdiff/image (or --image-topic), /localization/pose (--pose-topic),
/glocdiff/path_guidance and /floorplan, and a goal (/glocdiff/goal, or the recorded plans'):
`glocdiff demo` records all of them."""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np


def _key(stamp):
    return (int(stamp.sec), int(stamp.nanosec))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bag eval", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag")
    ap.add_argument("--models", default="models")
    ap.add_argument("--pose-topic", default="/localization/pose", help="the pose the policy was given")
    ap.add_argument("--truth-topic", default="/sim/ground_truth",
                    help="the path driven, to score predictions against (default: the simulator's; "
                         "--pose-topic where the bag lacks it)")
    ap.add_argument("--image-topic", default="/glocdiff/image")
    ap.add_argument("--out", default=None, help="PNG path (default: <bag>/eval.png)")
    ap.add_argument("--seed", type=int, default=0, help="policy_node's seed in the recorded run")
    args = ap.parse_args(argv)
    import warnings

    warnings.simplefilter("ignore")
    from rclpy.serialization import deserialize_message

    from glocdiff_ros.bag import BagReader, type_class
    from glocdiff_ros.core.geometry import agent_to_world, world_to_agent
    from glocdiff_ros.core.guidance import resample_path
    from glocdiff_ros.core.loop import ContextSchedule
    from glocdiff_ros.core.planner import obstacle_points
    from glocdiff_ros.core.policy import Policy, PolicyConfig
    from glocdiff_ros.core.replay import InputStore, PlanRecord, remake_plan, resolve, stamp_sec
    from glocdiff_ros.core.settings import node_config
    from glocdiff_ros.ros.conversions import msg_to_floorplan, msg_to_image, msg_to_points, pose_msg_xyyaw
    from glocdiff_ros.sim.topdown import DRIVEN_PATH, TopDown

    reader = BagReader(args.bag)
    topics = reader.topics()
    truth_topic = args.truth_topic if args.truth_topic in topics else args.pose_topic
    needed = [args.image_topic, args.pose_topic, "/glocdiff/path_guidance", "/floorplan"]
    missing = [t for t in needed if t not in topics]
    if missing:
        print(f"bag eval: {args.bag} lacks {', '.join(missing)}", file=sys.stderr)
        return 2
    wanted = set(needed) | {truth_topic, "/glocdiff/goal", "/glocdiff/waypoints", "/glocdiff/obstacles"}
    store, floorplan, recorded, goals, truth, frames = InputStore(max_images=10 ** 6), None, [], [], [], []
    for m in reader.messages(sorted(wanted & set(topics))):
        cls = type_class(m.msgtype)
        if cls is None:
            continue
        x = deserialize_message(m.data, cls)
        if m.topic == "/floorplan" and floorplan is None:
            floorplan = msg_to_floorplan(x)
        elif m.topic == args.image_topic:
            store.add_image(_key(x.header.stamp), msg_to_image(x, "rgb8"))
            frames.append(_key(x.header.stamp))
        elif m.topic == "/glocdiff/path_guidance":
            store.add_guidance(_key(x.header.stamp), msg_to_points(x.points))
        elif m.topic == "/glocdiff/obstacles":      # planner_node's windows (policy_node map_clearance)
            store.add_obstacles(_key(x.header.stamp), obstacle_points(msg_to_floorplan(x)))
        elif m.topic == "/glocdiff/waypoints":
            recorded.append(x)
        elif m.topic == "/glocdiff/goal" and x.header.frame_id:
            goals.append((m.log_time_ns, (x.pose.position.x, x.pose.position.y)))
        if m.topic == args.pose_topic:
            store.add_pose(_key(x.header.stamp), pose_msg_xyyaw(x))
        if m.topic == truth_topic:
            truth.append([stamp_sec(_key(x.header.stamp)), *pose_msg_xyyaw(x)[:2]])
    if floorplan is None:
        print(f"bag eval: {args.bag}: /floorplan holds no OccupancyGrid", file=sys.stderr)
        return 2
    # policy_node's settings (params/policy.yaml: K, schedule, backend), on these weights
    base = node_config("policy_node", PolicyConfig)
    policy = Policy.load(dataclasses.replace(base, model_path=str(Path(args.models) / "glocdiff.safetensors"),
                                             depth_path=str(Path(args.models) / "depth_rgb.safetensors"),
                                             seed=args.seed))
    policy.set_floorplan(floorplan, key="bag")
    records = [PlanRecord(_key(p.header.stamp), tuple(_key(s) for s in p.context_stamps), _key(p.pose_stamp),
                          _key(p.guidance_stamp), (p.goal.x, p.goal.y)) for p in recorded if p.context_stamps]
    live = {_key(p.header.stamp): p for p in recorded}
    if not records:                          # no live plans: the live node's rule on the recorded stream
        records = _scheduled(frames, store, goals, ContextSchedule(policy.config.frame_spacing))
    truth = np.array(sorted(truth)) if truth else np.zeros((0, 3))
    rows, overlays, identical, remade, lacking = [], [], 0, 0, 0
    for rec in records:
        try:
            inputs = resolve(rec, store)
        except KeyError:
            lacking += 1
            continue
        near = store.obstacles.get(rec.guidance_stamp) if policy.config.map_clearance else None
        out = remake_plan(policy, rec, inputs, args.seed, map_obstacles=near)
        remade += 1
        if rec.stamp in live:
            samples = np.array([(q.x, q.y) for q in live[rec.stamp].samples], dtype=np.float32)
            identical += bool(np.array_equal(samples, out.samples.reshape(-1, 2).astype(np.float32)))
        pose, t = inputs[1], stamp_sec(rec.stamp)
        k = int(np.searchsorted(truth[:, 0], t)) if len(truth) else 0
        future = truth[k:, 1:3]
        if len(future) < 2:
            continue
        actual = world_to_agent(resample_path(future, policy.model_config.spacing,
                                              policy.model_config.horizon + 1)[1:], pose)
        n = min(len(actual), len(out.chosen))
        if n < 4:
            continue
        err = np.linalg.norm(out.chosen[:n] - actual[:n], axis=1)
        rows.append((t, float(err.mean()), float(err[-1]), n))
        overlays.append(agent_to_world(out.chosen, pose))
    if not rows:
        print("bag eval: no frame had a goal, guidance and a future path", file=sys.stderr)
        return 2
    ade, fde = np.mean([r[1] for r in rows]), np.mean([r[2] for r in rows])
    td = TopDown(floorplan, 4)
    if len(truth):
        td.path(truth[:, 1:3], DRIVEN_PATH, 2)
    for i, w in enumerate(overlays):
        if i % 3 == 0:
            td.path(w, (200, 120, 0), 1)
    td.text([f"{len(rows)} frames: ADE {ade:.3f} m, FDE {fde:.3f} m (blue: predicted, red: driven)"])
    png = td.save(args.out or Path(args.bag) / "eval.png")
    print("| frames | ADE (m) | FDE (m) | live plans | remade | identical to the bit | inputs not in the bag |")
    print("|---|---|---|---|---|---|---|")
    print(f"| {len(rows)} | {ade:.3f} | {fde:.3f} | {len(live)} | {remade} | {identical} | {lacking} |")
    print(f"bag eval: PNG {png}")
    print(json.dumps({"frames": len(rows), "ade_m": round(float(ade), 4), "fde_m": round(float(fde), 4),
                      "live_plans": len(live), "remade": remade, "identical": identical, "lacking_inputs": lacking}))
    return 0


def _scheduled(frames, store, goals, schedule):
    """Plan records for a bag without live plans: the context frames by core.loop's schedule,
    a prediction on each, with the newest pose and guidance at or before the frame's stamp and
    the goal in force (the newest /glocdiff/goal)."""
    import bisect

    from glocdiff_ros.core.replay import PlanRecord, stamp_sec

    poses, guidances = sorted(store.poses), sorted(store.guidances)

    def at_or_before(keys, k):
        i = bisect.bisect_right(keys, k)
        return keys[i - 1] if i else None

    goal = goals[-1][1] if goals else None
    records, context = [], []
    for f in sorted(frames):
        if goal is None or not schedule.admit(stamp_sec(f)):
            continue
        context = (context or [f] * 4)[-4:] + [f]
        pose = at_or_before(poses, f)
        guidance = at_or_before(guidances, pose or f)
        if pose is not None and guidance is not None:
            records.append(PlanRecord(f, tuple(context), pose, guidance, goal))
    return records
