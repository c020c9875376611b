"""`glocdiff bag depth-view BAG`: what the policy sees in a recorded run, to check a camera.

For frames spread over the bag: the camera frame with the policy's chosen waypoints (and its
other samples, faint) drawn on the floor, and beside it the depth the shipped depth network
predicts from that frame. A camera the model suits gives depth that follows walls and
furniture and waypoints that stay on free floor; blotchy depth or waypoints into obstacles
say it does not (docs/DEPLOY.md). Writes a PNG (default <bag>/depth_view.png)."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

DEPTH_RANGE = 5.0      # m at the colour scale's far end


def _key(stamp):
    return int(stamp.sec), int(stamp.nanosec)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bag depth-view", description=__doc__)
    ap.add_argument("bag")
    ap.add_argument("-o", "--output", default=None, help="PNG path (default: <bag>/depth_view.png)")
    ap.add_argument("--frames", type=int, default=6, help="rows: frames spread over the bag")
    ap.add_argument("--image-topic", default="/glocdiff/image",
                    help="the policy's input (camera_node's output; /camera/image_raw for a raw camera)")
    ap.add_argument("--plan-topic", default="/glocdiff/waypoints")
    ap.add_argument("--depth-model", default="models/depth_rgb.safetensors")
    ap.add_argument("--scale", type=int, default=3, help="pixels per frame pixel")
    args = ap.parse_args(argv)
    if args.frames < 1:
        ap.error("--frames must be at least 1")
    import warnings

    warnings.simplefilter("ignore")
    import cv2
    import torch
    from rclpy.serialization import deserialize_message

    from glocdiff_ros.bag import BagReader, type_class
    from glocdiff_ros.core.image import prepare_image
    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.policy import resolve_model_path
    from glocdiff_ros.core.settings import CameraNodeConfig, OdometryNodeConfig, node_config
    from glocdiff_ros.ros.conversions import msg_to_image

    reader = BagReader(args.bag)
    topics = reader.topics()
    if args.image_topic not in topics:
        print(f"bag depth-view: {args.bag} has no {args.image_topic} (topics: {', '.join(sorted(topics))}); "
              f"name the camera's with --image-topic", file=sys.stderr)
        return 2
    images, plans = {}, {}
    for m in reader.messages([t for t in (args.image_topic, args.plan_topic) if t in topics]):
        cls = type_class(m.msgtype)
        if cls is None:
            continue
        x = deserialize_message(m.data, cls)
        if m.topic == args.image_topic:
            images[_key(x.header.stamp)] = x
        else:
            plans[_key(x.header.stamp)] = x
    if not images:
        print(f"bag depth-view: {args.image_topic} holds no images", file=sys.stderr)
        return 2
    stamps = sorted(s for s in images if s in plans) or sorted(images)
    picks = [stamps[int(i)] for i in np.linspace(0, len(stamps) - 1, min(args.frames, len(stamps)))]
    path = resolve_model_path(args.depth_model)
    net = DepthNet.load(path)
    camera = node_config("camera_node", CameraNodeConfig)
    mount = node_config("odometry_node", OdometryNodeConfig).camera_xyz
    rows = []
    for stamp in picks:
        rgb = prepare_image(msg_to_image(images[stamp], "rgb8"), camera.width, camera.height)
        with torch.no_grad():
            x = torch.from_numpy(rgb).permute(2, 0, 1)[None].float().div(255)
            depth = net.predict_depth(x)[0, 0].numpy()
        s = args.scale
        frame = cv2.resize(rgb[..., ::-1], None, fx=s, fy=s, interpolation=cv2.INTER_NEAREST)
        plan = plans.get(stamp)
        if plan is not None:
            h = int(plan.horizon) or 1
            samples = np.array([(q.x, q.y) for q in plan.samples]).reshape(-1, h, 2) if plan.samples else []
            for k, pts in enumerate(samples):
                if k != plan.chosen_index:
                    _polyline(frame, pts, rgb.shape, camera.model_fov_deg, mount, s, (200, 200, 200), 1)
            chosen = np.array([(q.x, q.y) for q in plan.waypoints])
            _polyline(frame, chosen, rgb.shape, camera.model_fov_deg, mount, s, (0, 200, 255), 2)
        d8 = (np.clip(depth / DEPTH_RANGE, 0, 1) * 255).astype(np.uint8)
        view = cv2.resize(cv2.applyColorMap(255 - d8, cv2.COLORMAP_JET), None, fx=s, fy=s,
                          interpolation=cv2.INTER_NEAREST)
        label = np.full((18, frame.shape[1] * 2 + 4, 3), 255, np.uint8)
        text = (f"t {stamp[0] + stamp[1] * 1e-9:.2f} s   depth {np.nanmin(depth):.2f}-{np.nanmax(depth):.2f} m"
                + ("" if plan is not None else "   (no plan at this stamp)"))
        cv2.putText(label, text, (3, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        gap = np.full((frame.shape[0], 4, 3), 255, np.uint8)
        rows.append(np.concatenate([label, np.concatenate([frame, gap, view], axis=1)], axis=0))
    sheet = np.concatenate(rows, axis=0)
    key = np.full((20, sheet.shape[1], 3), 255, np.uint8)
    cv2.putText(key, f"yellow: chosen waypoints, grey: other samples; depth red near, blue {DEPTH_RANGE:.0f} m+",
                (3, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    out = Path(args.output or Path(args.bag) / "depth_view.png")
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), np.concatenate([key, sheet], axis=0))
    print(f"bag depth-view: {len(rows)} frames ({sum(s in plans for s in picks)} with a plan) -> {out}")
    return 0


def _polyline(img, points_base, shape, fov_deg, mount, scale, colour, thickness):
    import cv2

    from glocdiff_ros.core.image import project_ground

    uv, inside = project_ground(points_base, shape[1], shape[0], fov_deg, mount)
    uv = uv[inside]
    if len(uv) >= 2:
        cv2.polylines(img, [np.round(uv * scale).astype(np.int32)], False, colour, thickness, cv2.LINE_AA)
