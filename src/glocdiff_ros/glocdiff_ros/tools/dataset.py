"""`glocdiff dataset`: expert driving in procedural worlds -> training chunks on disk.

One compressed .npz chunk per world (numpy arrays only, no pickles), made by a pool of workers
(one per core) or by Ray tasks (`--ray`), seeded by the world seed, skipped when present
(resumable). Frames are rendered in the randomised look by default (sim.looks: textures,
lights, camera faults; each episode its own), so that a model trained on them has seen more
than one look; `--look plain` gives the flat-coloured frames the model shipped before was
trained on alone (the shipped one has a share of them: glocdiff train --plain-worlds)."""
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


def build_chunk(seed: int, out_dir: str, episodes: int, style_mix: bool = True, size=None,
                look: str = "randomized", path=None) -> tuple[int, int, int]:
    """make_chunk, written to out_dir/chunk_<seed>.npz or `path` (skipped when there) -> (seed,
    frames or -1 when skipped, goals reached)."""
    path = chunk_path(out_dir, seed) if path is None else Path(path)
    if path.exists():
        return seed, -1, 0
    out, n, reached = make_chunk(seed, episodes, style_mix, size, look)
    write_chunk(path, out)
    return seed, n, reached


def chunk_path(out_dir, seed: int) -> Path:
    return Path(out_dir) / f"chunk_{seed:07d}.npz"


def plain_chunk_path(out_dir, seed: int) -> Path:
    return Path(out_dir) / f"chunk_plain_{seed:07d}.npz"


def build_plain_share(out_dir, worlds: int, workers: int = 2, episodes: int = 6) -> int:
    """The first `worlds` training worlds' expert episodes again, in the plain look, beside a
    randomised-look dataset: out_dir/chunk_plain_<seed>.npz (skipped when there) -> new frames.
    The same episodes as their randomised chunks, so the plain look is one more variation."""
    seeds = [s for s in range(TRAIN_FIRST_SEED, TRAIN_FIRST_SEED + worlds) if not plain_chunk_path(out_dir, s).exists()]
    if not seeds:
        return 0
    from tqdm import tqdm

    with mp.get_context("spawn").Pool(workers) as pool:
        jobs = [pool.apply_async(build_chunk, (s, str(out_dir), episodes, True, None, "plain",
                                               str(plain_chunk_path(out_dir, s)))) for s in seeds]
        return sum(max(job.get()[1], 0) for job in tqdm(jobs, desc="plain-look share", unit="world"))


def write_chunk(path: Path, arrays: dict):
    """Atomic: a chunk is there whole or not at all (a killed run resumes)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.rename(path)


def make_chunk(seed: int, episodes: int, style_mix: bool = True, size=None,
               look: str = "randomized") -> tuple[dict, int, int]:
    """The expert's episodes in world `seed` -> (arrays of the chunk, frames, goals reached).
    Deterministic in the seed, wherever it runs."""
    import os

    os.environ.setdefault("MUJOCO_GL", "egl")
    from glocdiff_ros.core.guidance import GuidanceConfig
    from glocdiff_ros.core.planner import FloorPlanPlanner
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.expert import ExpertConfig, expert_planner_for, record_episode

    rng = np.random.default_rng(seed)
    world = chunk_world(seed, episodes, style_mix, size)
    cfg = ExpertConfig()
    sim = AgvSim(world, SimConfig(look=look))
    fp_planner = FloorPlanPlanner(world.floorplan)
    true_planner = expert_planner_for(world, cfg)
    episodes_out, reached = [], 0
    for e, ep in enumerate(world.episodes):
        sim.randomize_look(e)
        frames, ok = record_episode(sim, world, ep, rng, cfg, fp_planner, true_planner, GuidanceConfig())
        reached += int(ok)
        episodes_out.append(frames)
    sim.close()
    out = assemble_chunk(world, episodes_out, look)
    return out, len(out["pose"]), reached


def assemble_chunk(world, episodes: list, look: str) -> dict:
    """Per-episode frame arrays (rgb, depth, pose, guidance_w, waypoints_w; episode i of the
    world) -> one chunk's arrays: samples with their 5 context frames (never from another
    episode), goals, the floor-plan image and its placement, the look."""
    from glocdiff_ros.core.features import FloorPlanImage

    arrays = {k: [] for k in ("rgb", "depth", "pose", "guidance_w", "waypoints_w", "goal", "ctx", "episode")}
    n = 0
    for e, (ep, frames) in enumerate(zip(world.episodes, episodes)):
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
    out["look"] = np.array(look)
    return out


# an on-policy round's chunks are the policy's own: chunk_r<k>_ the RGB model's, chunk_r<k>d_ the RGB-D model's
ONPOLICY_TAGS = {"glocdiff": "", "glocdiff_rgbd": "d"}


def onpolicy_chunk_path(out_dir, seed: int, round_: int, method: str = "glocdiff") -> Path:
    return Path(out_dir) / f"chunk_r{round_}{ONPOLICY_TAGS[method]}_{seed:07d}.npz"


def build_onpolicy_chunk(seed: int, out_dir: str, round_: int, episodes: int, models: str,
                         look: str = "randomized", style_mix: bool = True, size=None,
                         method: str = "glocdiff") -> tuple[int, int, int]:
    """The policy in `models` (method: the benchmark's row, glocdiff or glocdiff_rgbd) driving
    world `seed`'s episodes, every visited state labelled by the expert (sim/onpolicy.py) ->
    out_dir/chunk_r<round>[d]_<seed>.npz, skipped when there -> (seed, frames or -1 when
    skipped, goals the policy reached)."""
    import dataclasses
    import os

    path = onpolicy_chunk_path(out_dir, seed, round_, method)
    if path.exists():
        return seed, -1, 0
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    torch.set_num_threads(1)
    from glocdiff_ros.benchmark.episode import EvalConfig
    from glocdiff_ros.benchmark.methods import make_method
    from glocdiff_ros.core.controller import ControllerConfig
    from glocdiff_ros.core.settings import node_config
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.onpolicy import onpolicy_episodes

    world = chunk_world(seed, episodes, style_mix, size)
    cfg = EvalConfig.from_params()
    sim = AgvSim(world, dataclasses.replace(node_config("sim_agv_node", SimConfig), look=look))
    policy = make_method(method, world, cfg, models, models)   # the weights being trained, wherever they are
    driven = onpolicy_episodes(world, sim, policy, cfg, node_config("controller_node", ControllerConfig), seed)
    sim.close()
    out = assemble_chunk(world, [arrays for arrays, _ in driven], look)
    out["round"] = np.int16(round_)
    write_chunk(path, out)
    return seed, len(out["pose"]), sum(ok for _, ok in driven)


def chunk_look(path) -> str:
    """The look a chunk's frames were rendered in (chunks from before looks: plain)."""
    with np.load(path) as z:
        return str(z["look"]) if "look" in z.files else "plain"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff dataset", description=__doc__)
    ap.add_argument("--out", default="data/train")
    ap.add_argument("--worlds", type=int, default=100)
    ap.add_argument("--first-seed", type=int, default=TRAIN_FIRST_SEED)
    ap.add_argument("--episodes", type=int, default=6, help="episodes per world")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--look", choices=["randomized", "plain"], default="randomized",
                    help="what the camera sees (sim.looks); the held-out look is never training data")
    ap.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="worlds as Ray tasks on the cluster at ADDRESS (with no ADDRESS: a local one, "
                         "loopback only); the chunks are written here, as without it")
    args = ap.parse_args(argv)
    from tqdm import tqdm

    Path(args.out).mkdir(parents=True, exist_ok=True)
    have = sorted(Path(args.out).glob("chunk_*.npz"))
    if have and chunk_look(have[0]) != args.look:
        raise SystemExit(f"dataset: {args.out} holds chunks in the {chunk_look(have[0])} look ({have[0].name}); "
                         f"this run asks for {args.look}: use another --out, or --look {chunk_look(have[0])}")
    seeds = [s for s in range(args.first_seed, args.first_seed + args.worlds)
             if not chunk_path(args.out, s).exists()]
    t0 = time.time()
    frames = reached = done = 0
    with tqdm(total=len(seeds), desc="worlds", unit="world") as bar:
        for n, r in _build(seeds, args):
            frames += n
            reached += r
            done += 1
            bar.update(1)
            bar.set_postfix(frames=frames)
    print(f"dataset: {done} new chunks, {frames} frames, expert reached {reached}/{done * args.episodes} goals, "
          f"{time.time() - t0:.0f} s -> {args.out}")
    return 0


def _build(seeds, args):
    """Each seed's chunk, written -> (frames, goals reached), in seed order. Local: a pool of
    workers that write their own chunks. Ray: tasks that return the arrays, written here (a
    cluster's workers need not share this disk)."""
    if args.ray:
        from glocdiff_ros.ray_tasks import ordered_map, start

        start(args.ray, args.workers)
        jobs = [(s, args.episodes, True, None, args.look) for s in seeds]
        for seed, (arrays, n, r) in zip(seeds, ordered_map(make_chunk, jobs)):
            write_chunk(chunk_path(args.out, seed), arrays)
            yield n, r
        return
    with mp.get_context("spawn").Pool(args.workers) as pool:
        jobs = [pool.apply_async(build_chunk, (s, args.out, args.episodes, True, None, args.look)) for s in seeds]
        for job in jobs:
            _, n, r = job.get()
            yield max(n, 0), r


if __name__ == "__main__":
    raise SystemExit(main())
