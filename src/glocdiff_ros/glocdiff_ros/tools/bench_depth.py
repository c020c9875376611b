"""`glocdiff bench depth`: how well the depth network sees in each look, and which part of the
held-out look costs it the most.

The same poses (spread along each procedural-test or validation episode's true shortest path,
facing along it) are rendered in the plain look, the randomised look, the held-out look, and
the held-out look with one of its parts switched off at a time. For each: the depth network's
error against the renderer's depth (AbsRel over the pixels 0.1-10 m away; AbsRel over those
nearer than 2 m, where the furniture that stops the robot is; the share within 25%), and how
far its latent, the policy's depth feature, moves from the plain look's on the same pose
(relative L2). A part whose removal brings the held-out row back toward the training looks is
the one the training data lacks. Deterministic for a seed; no navigation is run. Last line:
JSON."""
from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

NEAR = 2.0            # m: the range that matters for the next bump
# (row name, look, parts switched off)
CONFIGS = (
    ("plain", "plain", ""),
    ("randomized", "randomized", ""),
    ("held_out", "held_out", ""),
    ("held_out without its textures", "held_out", "textures"),
    ("held_out without shadows", "held_out", "shadows"),
    ("held_out without its lens", "held_out", "lens"),
    ("held_out without exposure, white balance, noise", "held_out", "exposure,white_balance,noise"),
)


def path_poses(world, episode, per_episode: int, rng) -> list:
    """Poses spread along the episode's true shortest path, each facing 0.5 m further on (plus
    a little yaw noise, as a robot that weaves)."""
    from glocdiff_ros.core.controller import PDController
    from glocdiff_ros.core.planner import FloorPlanPlanner

    path = FloorPlanPlanner(world.true_map()).plan(episode.start[:2], episode.goal).path
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    poses = []
    for d in np.linspace(0.0, s[-1], per_episode + 2)[1:-1]:
        k = min(int(np.searchsorted(s, d, side="right")) - 1, len(seg) - 1)
        p = path[k] + (d - s[k]) / max(seg[k], 1e-12) * (path[k + 1] - path[k])
        ahead = PDController.lookahead_point(path[k + 1:] - p, 0.5) if k + 1 < len(path) else np.zeros(2)
        yaw = math.atan2(ahead[1], ahead[0]) + float(rng.normal(0.0, 0.2))
        poses.append((float(p[0]), float(p[1]), yaw))
    return poses


def depth_errors(pred: np.ndarray, true: np.ndarray, near: float = NEAR) -> dict:
    """pred, true: (N, H, W) metres (true inf: nothing within range). -> AbsRel over 0.1-10 m,
    AbsRel under `near`, share with max(pred/true, true/pred) < 1.25."""
    from glocdiff_ros.core.model.depth import MAX_DEPTH, MIN_DEPTH

    pred = np.asarray(pred, np.float64)
    true = np.asarray(true, np.float64)
    valid = np.isfinite(true) & (true >= MIN_DEPTH) & (true <= MAX_DEPTH)
    if not valid.any():
        raise ValueError("no pixel of the true depth lies within 0.1-10 m")
    rel = np.abs(pred - true) / np.where(valid, true, 1.0)
    ratio = np.maximum(pred / np.where(valid, true, 1.0), np.where(valid, true, 1.0) / np.maximum(pred, 1e-6))
    close = valid & (true < near)
    return {"abs_rel": float(rel[valid].mean()),
            "abs_rel_near": float(rel[close].mean()) if close.any() else float("nan"),
            "delta_1_25": float((ratio[valid] < 1.25).mean())}


def scale_to_brightness(rgbs: np.ndarray, target: float) -> np.ndarray:
    """Each uint8 frame scaled so its mean brightness is `target` (0-1): an auto-exposure that
    goes all the way, applied after the camera."""
    f = rgbs.astype(np.float32) / 255.0
    mean = f.reshape(len(f), -1).mean(axis=1).reshape(-1, 1, 1, 1)
    return (np.clip(f * target / np.maximum(mean, 1e-3), 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)


def _predict(net, rgbs):
    import torch

    x = torch.from_numpy(rgbs).permute(0, 3, 1, 2).float().div(255)
    with torch.no_grad():
        z = torch.cat([net.encode(b) for b in torch.split(x, 256)])
        pred = torch.cat([net.depth_from_latent(b) for b in torch.split(z, 256)])[:, 0].numpy()
    return z.numpy(), pred


def measure(worlds, per_episode: int, net, configs=CONFIGS, seed: int = 0, progress=None,
            exposure_target: float = 0.0) -> list:
    """One row per config: depth errors and the latent's shift from the first config's; with
    exposure_target, also the errors on the frames scaled to that mean brightness."""
    from glocdiff_ros.sim.agv import AgvSim, SimConfig

    poses = []
    for world in worlds:
        rng = np.random.default_rng([seed, world.seed])
        sim = AgvSim(world)
        poses.append([[p for p in path_poses(world, ep, per_episode, rng) if fits(sim, p)]
                      for ep in world.episodes])
        sim.close()
    rows, reference = [], None
    for name, look, off in configs:
        rgbs, depths = [], []
        for world, per_world in zip(worlds, poses):
            sim = AgvSim(world, SimConfig(look=look, look_off=off))
            for i, episode_poses in enumerate(per_world):
                sim.randomize_look(i)
                for pose in episode_poses:
                    sim.reset(pose)
                    rgb, depth = sim.render()
                    rgbs.append(rgb)
                    depths.append(depth)
            sim.close()
        rgbs, depths = np.stack(rgbs), np.stack(depths)
        z, pred = _predict(net, rgbs)
        if reference is None:
            reference = z
        shift = np.linalg.norm(z - reference, axis=1) / np.maximum(np.linalg.norm(reference, axis=1), 1e-9)
        row = {"look": name, "frames": len(rgbs), **depth_errors(pred, depths),
               "latent_shift": float(shift.mean())}
        if exposure_target > 0:
            scaled = depth_errors(_predict(net, scale_to_brightness(rgbs, exposure_target))[1], depths)
            row.update({f"{k}_scaled": v for k, v in scaled.items()}, brightness=float(rgbs.mean() / 255.0))
        rows.append(row)
        if progress:
            progress(row)
    return rows


def fits(sim, pose) -> bool:
    """The robot fits there (a path point near a corner can touch with the chassis turned)."""
    try:
        sim.reset(pose)
    except ValueError:
        return False
    return True


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench depth", description=__doc__)
    ap.add_argument("--split", default="procedural-test", choices=["procedural-test", "validation"],
                    help="whose worlds (validation: to choose a depth network without looking at the test split)")
    ap.add_argument("--scenes", type=int, default=10, help="the split's worlds, from the first")
    ap.add_argument("--episodes", type=int, default=10, help="episodes a world (the benchmark's)")
    ap.add_argument("--poses", type=int, default=6, help="poses along each episode's shortest path")
    ap.add_argument("--depth-model", default="models/depth_rgb.safetensors")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--exposure-target", type=float, default=0.0, metavar="B",
                    help="also score every frame scaled to mean brightness B (0-1; e.g. 0.25, the randomised "
                         "look's median): would a full auto-exposure after the camera help?")
    args = ap.parse_args(argv)
    if min(args.scenes, args.episodes, args.poses) < 1:
        ap.error("--scenes, --episodes and --poses must be at least 1")
    if not 0.0 <= args.exposure_target <= 1.0:
        ap.error("--exposure-target is a mean brightness in 0-1 (0: off)")
    import torch

    from glocdiff_ros.benchmark.runner import scene_world
    from glocdiff_ros.benchmark.splits import SPLITS
    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.policy import resolve_model_path
    from glocdiff_ros.core.weights import read_metadata

    torch.set_num_threads(1)
    path = resolve_model_path(args.depth_model)
    try:
        meta = read_metadata(path)
    except (OSError, ValueError) as e:
        print(f"bench depth: cannot read the depth network {path}: {e}", file=sys.stderr)
        return 2
    if int(meta.get("in_channels", 3)) != 3:
        print(f"bench depth: {path} takes a depth image, not RGB; name an RGB depth network", file=sys.stderr)
        return 2
    net = DepthNet.load(path)
    first = SPLITS[args.split].first_seed
    worlds = [scene_world(first + k, args.episodes) for k in range(args.scenes)]
    scaled = args.exposure_target > 0
    print(f"{'look':50s} {'frames':>6s} {'AbsRel':>7s} {'<2 m':>7s} {'d<1.25':>7s} {'latent':>7s}"
          + (f" {'bright':>7s} {'scaled':>7s} {'<2 m':>7s}" if scaled else ""))

    def show(r):
        print(f"{r['look']:50s} {r['frames']:6d} {r['abs_rel']:7.3f} {r['abs_rel_near']:7.3f} "
              f"{r['delta_1_25']:7.3f} {r['latent_shift']:7.3f}"
              + (f" {r['brightness']:7.3f} {r['abs_rel_scaled']:7.3f} {r['abs_rel_near_scaled']:7.3f}"
                 if scaled else ""), flush=True)

    rows = measure(worlds, args.poses, net, seed=args.seed, progress=show, exposure_target=args.exposure_target)
    print(json.dumps({"depth_model": path, "split": args.split, "scenes": args.scenes, "rows": rows}))
    return 0
