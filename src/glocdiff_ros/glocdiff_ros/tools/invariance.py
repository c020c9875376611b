"""The depth encoder made look-invariant, after the policy is trained on its features.

The policy reads the depth network's latent, so a camera whose frames move that latent moves
the policy. This stage renders the same poses of training worlds in the plain look and in
several draws of the randomised look, and fine-tunes the encoder so that every draw of a pose
gives the latent the frozen encoder gives its plain frame (the look the encoder sees best),
while its frozen decoder still reads the frame's own depth from it. The policy is not
retrained: the latents it learned from stay where they were. The held-out look is never
rendered here."""
from __future__ import annotations

import time

import numpy as np

from glocdiff_ros.tools.dataset import TRAIN_FIRST_SEED, chunk_world


def training_poses(world, per_episode: int, rng) -> list:
    """Free poses along each of the world's episodes' true shortest paths, facing along them."""
    from glocdiff_ros.sim.agv import AgvSim
    from glocdiff_ros.tools.bench_depth import fits, path_poses

    sim = AgvSim(world)
    try:
        return [p for ep in world.episodes for p in path_poses(world, ep, per_episode, rng) if fits(sim, p)]
    finally:
        sim.close()


def render_pairs(seed: int, episodes: int = 4, per_episode: int = 6, draws: int = 6) -> dict:
    """Training world `seed`'s pairs (world_pairs). Deterministic in the seed."""
    return world_pairs(chunk_world(seed, episodes), per_episode, draws)


def world_pairs(world, per_episode: int, draws: int) -> dict:
    """A world's poses, rendered plain once and in `draws` randomised looks -> {"plain": (P, H,
    W, 3) uint8, "rgb": (P * draws, H, W, 3) uint8, "depth": (P * draws, H, W) float16 metres,
    "index": (P * draws,) the plain frame of each}. Deterministic in the world's seed."""
    from glocdiff_ros.sim.agv import AgvSim, SimConfig

    rng = np.random.default_rng([world.seed, 17])
    poses = training_poses(world, per_episode, rng)
    out = {"plain": [], "rgb": [], "depth": [], "index": []}
    sim = AgvSim(world)
    for pose in poses:
        sim.reset(pose)
        out["plain"].append(sim.render()[0])
    sim.close()
    sim = AgvSim(world, SimConfig(look="randomized", look_seed=int(rng.integers(1 << 30))))
    for d in range(draws):
        sim.randomize_look(d)
        for i, pose in enumerate(poses):
            sim.reset(pose)
            rgb, depth = sim.render()
            out["rgb"].append(rgb)
            out["depth"].append(depth.astype(np.float16))
            out["index"].append(i)
    sim.close()
    empty = {"plain": (0, 96, 96, 3), "rgb": (0, 96, 96, 3), "depth": (0, 96, 96)}
    return {k: (np.stack(v) if v else np.zeros(empty.get(k, (0,)), np.uint8)) for k, v in out.items()}


def _pairs_worker(args):
    return render_pairs(*args)


def render_dataset(worlds: int, first_seed: int = TRAIN_FIRST_SEED, workers: int = 2, episodes: int = 4,
                   per_episode: int = 6, draws: int = 6) -> dict:
    """render_pairs over `worlds` training worlds, in `workers` processes -> the arrays joined,
    "index" pointing into the joined "plain". The same for any number of workers."""
    import multiprocessing as mp

    from tqdm import tqdm

    jobs = [(s, episodes, per_episode, draws) for s in range(first_seed, first_seed + worlds)]
    if workers > 1:
        with mp.get_context("spawn").Pool(workers) as pool:
            parts = list(tqdm(pool.imap(_pairs_worker, jobs), total=len(jobs), desc="look pairs", unit="world"))
    else:
        parts = [render_pairs(*j) for j in tqdm(jobs, desc="look pairs", unit="world")]
    offset, index = 0, []
    for p in parts:
        index.append(p["index"] + offset)
        offset += len(p["plain"])
    return {"plain": np.concatenate([p["plain"] for p in parts]), "rgb": np.concatenate([p["rgb"] for p in parts]),
            "depth": np.concatenate([p["depth"] for p in parts]), "index": np.concatenate(index)}


def latent_loss(z: "torch.Tensor", target: "torch.Tensor") -> "torch.Tensor":
    """Mean squared distance of the latents relative to the target's squared norm: the
    benchmark's latent shift, squared."""
    return ((z - target) ** 2).sum(1).div(target.pow(2).sum(1).clamp_min(1e-6)).mean()


def fine_tune(teacher_path, out_path, pairs: dict, iters: int = 1200, batch: int = 64, lr: float = 3e-4,
              weight: float = 1.0, seed: int = 0, log_every: int = 50) -> dict:
    """The encoder of `teacher_path` fine-tuned on `pairs` (render_dataset) -> out_path; the
    decoder is the teacher's, frozen. A quarter of each batch is plain frames (their target is
    their own teacher latent: the plain look stays where it was). -> the final losses."""
    import copy

    import torch
    from tqdm import tqdm

    from glocdiff_ros.core.model.depth import MAX_DEPTH, MIN_DEPTH, DepthNet
    from glocdiff_ros.core.weights import read_metadata, save_module

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    meta = read_metadata(teacher_path)
    teacher = DepthNet.load(teacher_path)
    student = copy.deepcopy(teacher)
    for p in list(student.from_latent.parameters()) + list(student.decoder.parameters()):
        p.requires_grad_(False)
    with torch.no_grad():
        plain = torch.from_numpy(pairs["plain"]).permute(0, 3, 1, 2).float().div(255)
        targets = torch.cat([teacher.encode(b) for b in torch.split(plain, 256)])
    params = [p for p in student.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=iters, pct_start=0.05)
    n_plain = batch // 4

    first = {}           # a plain frame's depth: its pose's first draw's (the mount error aside)
    for j, i in enumerate(pairs["index"]):
        first.setdefault(int(i), j)
    plain_depth = pairs["depth"][[first[i] for i in range(len(pairs["plain"]))]]
    hist = {"latent": [], "depth": []}
    bar = tqdm(range(iters), desc="invariance", unit="it")
    for it in bar:
        j = rng.integers(0, len(pairs["rgb"]), batch - n_plain)
        k = rng.integers(0, len(pairs["plain"]), n_plain)
        x = torch.cat([torch.from_numpy(pairs["rgb"][j]), torch.from_numpy(pairs["plain"][k])])
        x = x.permute(0, 3, 1, 2).float().div(255)
        target = torch.cat([targets[pairs["index"][j]], targets[k]])
        dep = torch.from_numpy(np.concatenate([pairs["depth"][j], plain_depth[k]]).astype(np.float32))[:, None]
        z = student.encode(x)
        l_lat = latent_loss(z, target)
        log_true = torch.log(torch.nan_to_num(dep, posinf=MAX_DEPTH).clamp(MIN_DEPTH, MAX_DEPTH))
        l_dep = (student.decode_log_depth(z) - log_true).abs().mean()
        loss = l_dep + weight * l_lat
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        hist["latent"].append(float(l_lat.detach()))
        hist["depth"].append(float(l_dep.detach()))
        if it % log_every == 0:
            bar.set_postfix(latent=f"{np.mean(hist['latent'][-log_every:]):.4f}",
                            depth=f"{np.mean(hist['depth'][-log_every:]):.4f}")
    final = {k: float(np.mean(v[-200:])) for k, v in hist.items()}
    save_module(student, out_path, None, {**{k: v for k, v in meta.items() if k not in ("final_loss",)},
                                          "kind": "DepthNet", "in_channels": 3, "feature_dim": student.feature_dim,
                                          "invariance": {"iters": iters, "frames": int(len(pairs["rgb"])),
                                                         "latent_loss": final["latent"],
                                                         "depth_loss": final["depth"]}})
    return final


def run_stage(models, worlds: int = 120, workers: int = 2, iters: int = 1200, seed: int = 0) -> dict:
    """The stage in `glocdiff train`: models/depth_rgb.safetensors (the policy's encoder) is
    kept as depth_rgb_pretrained.safetensors and replaced by its look-invariant fine-tune.
    Skipped when depth_rgb.safetensors already is one."""
    import shutil
    from pathlib import Path

    from glocdiff_ros.core.weights import read_metadata

    models = Path(models)
    current, teacher = models / "depth_rgb.safetensors", models / "depth_rgb_pretrained.safetensors"
    if "invariance" in read_metadata(current):
        print(f"train: {current} is already look-invariant; skipped")
        return {}
    t = time.time()
    pairs = render_dataset(worlds, workers=workers)
    t_render = time.time() - t
    shutil.copyfile(current, teacher)
    t = time.time()
    final = fine_tune(teacher, current, pairs, iters=iters, seed=seed)
    print(f"train: look invariance: {len(pairs['rgb'])} frames of {len(pairs['plain'])} poses rendered in "
          f"{t_render:.0f} s, fine-tune {time.time() - t:.0f} s, latent {final['latent']:.4f} "
          f"depth {final['depth']:.4f} -> {current} (the pre-trained one: {teacher})")
    return final

