"""`glocdiff dataset`: expert driving in procedural worlds -> training chunks on disk.

One compressed .npz chunk per world (numpy arrays only, no pickles), written by a pool of
workers (one per core), seeded by the world seed, skipped when present (resumable)."""
from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np

TRAIN_FIRST_SEED = 1000     # procedural-train worlds: 1000, 1001, ...
TEST_FIRST_SEED = 900000    # procedural-test worlds (held out): 900000, ...


def chunk_world(seed: int, episodes: int, style_mix: bool = True, size=None):
    """The world a chunk's seed was recorded in (its floor plan, for replanning from it later)."""
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    style = "office" if (style_mix and seed % 3 == 0) else "apartment"
    wc = WorldConfig(style=style, episodes=episodes)
    return generate_world(seed, wc if size is None else WorldConfig(style=style, episodes=episodes, size=size))


def build_chunk(seed: int, out_dir: str, episodes: int, style_mix: bool = True, size=None) -> tuple[int, int, int]:
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from glocdiff_ros.core.features import FloorPlanImage
    from glocdiff_ros.core.guidance import GuidanceConfig
    from glocdiff_ros.core.planner import FloorPlanPlanner
    from glocdiff_ros.sim.agv import AgvSim
    from glocdiff_ros.sim.expert import ExpertConfig, expert_planner_for, record_episode

    Path(out_dir).mkdir(parents=True, exist_ok=True)
    path = Path(out_dir) / f"chunk_{seed:07d}.npz"
    if path.exists():
        return seed, -1, 0
    rng = np.random.default_rng(seed)
    world = chunk_world(seed, episodes, style_mix, size)
    cfg = ExpertConfig()
    sim = AgvSim(world)
    fp_planner = FloorPlanPlanner(world.floorplan)
    true_planner = expert_planner_for(world, cfg)
    arrays = {k: [] for k in ("rgb", "depth", "pose", "guidance_w", "waypoints_w", "goal", "ctx", "episode")}
    n, reached = 0, 0
    for e, ep in enumerate(world.episodes):
        frames, ok = record_episode(sim, world, ep, rng, cfg, fp_planner, true_planner, GuidanceConfig())
        reached += int(ok)
        m = len(frames["pose"])
        if m == 0:
            continue
        for key in ("rgb", "depth", "pose", "guidance_w", "waypoints_w"):
            arrays[key].append(frames[key])
        arrays["goal"].append(np.repeat(np.asarray(ep.goal, np.float32)[None], m, 0))
        j = np.arange(m)
        arrays["ctx"].append(n + np.clip(j[:, None] + np.arange(-4, 1)[None], 0, None))
        arrays["episode"].append(np.full(m, e, np.int16))
        n += m
    sim.close()
    fpi = FloorPlanImage(world.floorplan)
    out = {k: np.concatenate(v) for k, v in arrays.items() if v}
    out["rgb"] = out["rgb"].astype(np.uint8)
    for k in ("pose", "guidance_w", "waypoints_w", "goal"):
        out[k] = out[k].astype(np.float32)
    out["ctx"] = out["ctx"].astype(np.int32)
    out["floorplan"] = (fpi.image * 255).astype(np.uint8)
    out["fp_origin"] = np.asarray(world.floorplan.origin[:2], np.float64)
    out["fp_resolution"] = np.float64(world.floorplan.resolution)
    out["fp_scale"] = np.float64(fpi.scale)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **out)
    tmp.rename(path)
    return seed, n, reached


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff dataset", description=__doc__)
    ap.add_argument("--out", default="data/train")
    ap.add_argument("--worlds", type=int, default=100)
    ap.add_argument("--first-seed", type=int, default=TRAIN_FIRST_SEED)
    ap.add_argument("--episodes", type=int, default=6, help="episodes per world")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    from tqdm import tqdm

    Path(args.out).mkdir(parents=True, exist_ok=True)
    seeds = list(range(args.first_seed, args.first_seed + args.worlds))
    t0 = time.time()
    frames = reached = done = 0
    ctx = mp.get_context("spawn")
    with ctx.Pool(args.workers) as pool, tqdm(total=len(seeds), desc="worlds", unit="world") as bar:
        jobs = [pool.apply_async(build_chunk, (s, args.out, args.episodes)) for s in seeds]
        for job in jobs:
            seed, n, r = job.get()
            if n >= 0:
                frames += n
                reached += r
                done += 1
            bar.update(1)
            bar.set_postfix(frames=frames)
    print(f"dataset: {done} new chunks, {frames} frames, expert reached {reached}/{done * args.episodes} goals, "
          f"{time.time() - t0:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
