"""`glocdiff bag eval <bag>`: a recorded run replayed through the policy offline. For each
context frame, the predicted waypoints against the path the robot actually took next
(ADE: mean distance over the points both have, FDE: at the last), as a table and a PNG
overlay of predictions and driven path over the floor plan.

The bag needs /camera/image_raw (or /glocdiff/image), a pose topic (/sim/ground_truth, or
/localization/pose), /glocdiff/path_guidance, /glocdiff/goal and /floorplan: `glocdiff demo`
records all of them."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bag eval", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bag")
    ap.add_argument("--models", default="models")
    ap.add_argument("--pose-topic", default="/sim/ground_truth")
    ap.add_argument("--image-topic", default="/glocdiff/image")
    ap.add_argument("--out", default=None, help="PNG path (default: <bag>/eval.png)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    import warnings

    warnings.simplefilter("ignore")
    from nav_msgs.msg import OccupancyGrid
    from rclpy.serialization import deserialize_message

    from glocdiff_ros.bag import BagReader, type_class
    from glocdiff_ros.core.geometry import agent_to_world, world_to_agent
    from glocdiff_ros.core.guidance import resample_path
    from glocdiff_ros.core.policy import Policy, PolicyConfig
    from glocdiff_ros.ros.conversions import msg_to_floorplan, msg_to_image, msg_to_points, pose_msg_xyyaw, stamp_to_sec
    from glocdiff_ros.sim.topdown import DRIVEN_PATH, TopDown

    reader = BagReader(args.bag)
    topics = reader.topics()
    needed = [args.image_topic, args.pose_topic, "/glocdiff/path_guidance", "/glocdiff/goal", "/floorplan"]
    missing = [t for t in needed if t not in topics]
    if missing:
        print(f"bag eval: {args.bag} lacks {', '.join(missing)}", file=sys.stderr)
        return 2
    msgs = []
    for m in reader.messages(needed):
        cls = type_class(m.msgtype)
        if cls is None:
            continue
        msgs.append((m.log_time_ns, m.topic, deserialize_message(m.data, cls)))
    floorplan = next(msg_to_floorplan(x) for _, t, x in msgs if t == "/floorplan" and isinstance(x, OccupancyGrid))
    poses = np.array([[stamp_to_sec(x.header.stamp), *pose_msg_xyyaw(x)] for _, t, x in msgs if t == args.pose_topic])
    policy = Policy.load(PolicyConfig(model_path=str(Path(args.models) / "glocdiff.safetensors"),
                                      depth_path=str(Path(args.models) / "depth_rgb.safetensors"), seed=args.seed))
    policy.set_floorplan(floorplan, key="bag")
    goal = guidance = None
    last_push = -1e9
    rows, overlays = [], []
    for _, topic, x in msgs:
        if topic == "/glocdiff/goal":
            goal = (x.pose.position.x, x.pose.position.y) if x.header.frame_id else None
        elif topic == "/glocdiff/path_guidance":
            guidance = msg_to_points(x.points)
        elif topic == args.image_topic and goal is not None and guidance is not None:
            t = stamp_to_sec(x.header.stamp)
            if t - last_push < policy.config.frame_spacing - 1e-3:
                continue
            k = int(np.searchsorted(poses[:, 0], t))
            if k >= len(poses):
                continue
            pose = tuple(poses[k, 1:])
            policy.push_frame(msg_to_image(x, "rgb8"))
            last_push = t
            out = policy.step(pose, goal, guidance)
            future = poses[k:, 1:3]
            if len(future) < 2:
                continue
            actual = resample_path(future, policy.model_config.spacing, policy.model_config.horizon + 1)[1:]
            actual = world_to_agent(actual, pose)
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
    td.path(poses[:, 1:3], DRIVEN_PATH, 2)
    for i, w in enumerate(overlays):
        if i % 3 == 0:
            td.path(w, (200, 120, 0), 1)
    td.text([f"{len(rows)} frames: ADE {ade:.3f} m, FDE {fde:.3f} m (blue: predicted, red: driven)"])
    png = td.save(args.out or Path(args.bag) / "eval.png")
    print("| frames | ADE (m) | FDE (m) |\n|---|---|---|")
    print(f"| {len(rows)} | {ade:.3f} | {fde:.3f} |")
    print(f"bag eval: PNG {png}")
    print(json.dumps({"frames": len(rows), "ade_m": round(float(ade), 4), "fde_m": round(float(fde), 4)}))
    return 0
