"""`glocdiff train`: the shipped model from nothing but the simulator.

Stages (each skipped when its output exists; --force redoes it):
  data      expert episodes in procedural worlds -> data/train/chunk_*.npz  (glocdiff dataset)
  depth     DepthNet pre-trained on RGB -> depth                  -> models/depth_rgb.safetensors
  features  frozen depth features of every frame                  -> data/train/feat_*.npy
  replans   (--perturbation localization) every frame's path replanned from K wrong positions,
            the localization's U(0, 1 m) error                    -> data/train/replan_*.npz
  policy    GlocDiffNet on the samples (AdamW, cosine LR, the paper's perturbations, EMA)
                                                                  -> models/glocdiff.safetensors
  dagger    (--dagger-rounds N, default 1) N rounds of on-policy data: the current policy
            drives the training worlds, the expert labels every state it visited
            (sim/onpolicy.py) -> data/train/chunk_r<k>_*.npz; with --plain-worlds N (default
            40), the first N worlds' expert episodes in the plain look too
            -> data/train/chunk_plain_*.npz (made once); features; the policy retrained on all
            samples. A round is done when data/train/dagger_round_<k>.json exists (resumable
            per round)
  invariance the depth encoder fine-tuned so that a pose in any draw of the randomised look
            gives the latent its plain frame gives, the policy unchanged (tools/invariance.py)
            -> models/depth_rgb.safetensors, the pre-trained one kept as
            models/depth_rgb_pretrained.safetensors (the policy's features are the pre-trained
            encoder's; the policy is not retrained on the invariant one's)
--input depth trains the RGB-D model the same way from the same data: its depth cue a
denoising autoencoder from the depth camera's image (sim.depth_camera's faults on each frame's
true depth) -> models/depth_autoencoder.safetensors, its features data/train/dfeat_*.npy, its
policy -> models/glocdiff_rgbd.safetensors, its on-policy rounds chunk_r<k>d_*.npz and
dagger_round_<k>d.json (no plain-look share, no invariance stage: depth has no look).
The defaults are the shipped model's recipe: randomised looks, one on-policy round with a
plain-look share, then the look-invariant encoder. --look plain (no rounds unless asked) is the model shipped before it.
Seeded; uses CUDA when present; under torchrun each rank trains on its own batches (DDP).
Checkpoints every --ckpt-every iterations (safetensors + JSON), resumed automatically.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import time
import zlib
from pathlib import Path

import numpy as np

from glocdiff_ros.core.guidance import localization_offsets, perturbation_bound


def _device():
    import torch

    if torch.cuda.is_available():
        return torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
    return torch.device("cpu")


def _chunks(data_dir, prefix="feat_"):
    """The chunks a model with these features learns from: the expert's, and its own on-policy
    rounds' (an RGB-D model's features, DEPTH_FEATURES: chunk_r<k>d_; its depth does not change
    with the look, so not the plain-look share either)."""
    files = sorted(Path(data_dir).glob("chunk_*.npz"))
    if prefix == DEPTH_FEATURES:
        files = [f for f in files if not re.match(r"chunk_(r\d+_|plain_)", f.name)]
    else:
        files = [f for f in files if not re.match(r"chunk_r\d+d_", f.name)]
    if not files:
        raise SystemExit(f"train: no chunks in {data_dir}; run the data stage (glocdiff dataset)")
    return files


# The benchmark's ablations (DESIGN section 6): what each changes against the shipped model.
# 'localization-noise' is not an ablation but a candidate: the shipped recipe with the
# test-time localization error as the pose perturbation (PERTURBATIONS).
ABLATIONS = {
    "no-path": {"name": "nopath", "use_path": False},                 # goal only: guidance zeroed
    "no-perturbation": {"name": "noperturb", "perturbation": "none"},
    "rgb-encoder": {"name": "rgb", "rgb_encoder": True},               # an RGB encoder, no depth
    "localization-noise": {"name": "locnoise", "perturbation": "localization"},
}
# pose perturbation of training: none; the paper's (path U(0, B_i), pose N(0, 0.1 m) and
# N(0, 5 deg)); or the paper's with a share of the samples, growing like B_i to
# LOCALIZATION_SHARE, given the localization's own error instead: U(0, LOCALIZATION_BOUND) m
# (the benchmark's worst noise) in a random direction, the path replanned from there
PERTURBATIONS = ("none", "paper", "localization")
LOCALIZATION_BOUND = 1.0
LOCALIZATION_SHARE = 0.5
REPLANS_PER_FRAME = 3
# --input depth (the RGB-D model): its depth cue, its features and its policy, beside the RGB ones
DEPTH_FEATURES = "dfeat_"
RGBD_DEPTH_NAME, RGBD_POLICY_NAME = "depth_autoencoder.safetensors", "glocdiff_rgbd.safetensors"


def camera_depth(depth: np.ndarray, rng) -> np.ndarray:
    """Frames' true depth (N, H, W) -> what a depth camera gives (sim.depth_camera, the simulator's
    depth.* settings): the RGB-D model learns from and reads this, never the true depth."""
    from glocdiff_ros.core.settings import node_config
    from glocdiff_ros.sim.depth_camera import DepthCameraConfig, depth_camera

    cfg = node_config("sim_agv_node", DepthCameraConfig, prefix="depth.")
    return np.stack([depth_camera(d, rng, cfg) for d in np.asarray(depth, np.float32)])


# -- depth --------------------------------------------------------------------------------
def train_depth(data_dir, out, iters, batch, seed, log_every=50, target="depth", source="rgb"):
    """target 'depth': the depth module. 'image': the same network, same budget, taught to
    reconstruct the frame's grey level instead (the w/o-depth ablation's RGB encoder).
    source 'depth': the RGB-D model's depth cue, a denoising autoencoder from the depth
    camera's image (camera_depth: holes, range limits, quantisation, noise) to the true depth."""
    import torch
    from tqdm import tqdm

    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.weights import save_module

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    files = _chunks(data_dir)
    dev = _device()
    net = DepthNet(in_channels=1 if source == "depth" else 3).to(dev)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=1e-3, total_steps=iters, pct_start=0.05)
    pool_rgb, pool_depth = None, None
    bar = tqdm(range(iters), desc="depth", unit="it")
    losses = []
    for it in bar:
        if it % 200 == 0:  # stream: a fresh pool of frames from a few chunks
            pick = rng.choice(len(files), min(4, len(files)), replace=False)
            rgbs, depths = [], []
            for i in pick:
                with np.load(files[i]) as d:
                    sel = rng.choice(len(d["rgb"]), min(1500, len(d["rgb"])), replace=False)
                    rgbs.append(d["rgb"][sel])
                    depths.append(d["depth"][sel].astype(np.float32))
            pool_rgb, pool_depth = np.concatenate(rgbs), np.concatenate(depths)
            if source == "depth":        # the input: the depth camera's image of each frame
                pool_rgb = camera_depth(pool_depth, rng)
        j = rng.integers(0, len(pool_rgb), batch)
        if source == "depth":
            x = torch.from_numpy(pool_rgb[j][:, None]).to(dev)
        else:
            x = torch.from_numpy(pool_rgb[j]).permute(0, 3, 1, 2).float().div(255).to(dev)
        flip = rng.random() < 0.5   # horizontal flip: the target flips with it
        if target == "image":       # grey level + 0.5 as a positive "depth": the same log-L1 loss
            x = x.flip(-1) if flip else x
            dep = x.mean(dim=1, keepdim=True) + 0.5
        elif flip:
            x, dep = x.flip(-1), torch.from_numpy(pool_depth[j][:, None, :, ::-1].copy()).to(dev)
        else:
            dep = torch.from_numpy(pool_depth[j][:, None]).to(dev)
        loss = net.loss(x, dep)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        losses.append(float(loss))
        if it % log_every == 0:
            bar.set_postfix(loss=f"{np.mean(losses[-log_every:]):.4f}")
    save_module(net.cpu(), out, None, {"kind": "DepthNet", "in_channels": net.in_channels, "feature_dim": net.feature_dim,
                                       "target": target, "final_loss": float(np.mean(losses[-200:])),
                                       "iters": iters})
    return float(np.mean(losses[-200:]))


def compute_features(data_dir, depth_weights, batch=256, prefix="feat_"):
    import torch
    from tqdm import tqdm

    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.weights import load_module

    dev = _device()
    net = DepthNet.load(depth_weights).to(dev)
    for f in tqdm(_chunks(data_dir, prefix), desc="features", unit="chunk"):
        out = f.with_name(f.name.replace("chunk_", prefix).replace(".npz", ".npy"))
        if out.exists():
            continue
        with np.load(f) as d:
            # an RGB-D model's features: of the depth camera's image, seeded by the chunk's name
            frames = (camera_depth(d["depth"], np.random.default_rng(zlib.crc32(f.name.encode())))
                      if net.in_channels == 1 else d["rgb"])
        feats = []
        with torch.no_grad():
            for i in range(0, len(frames), batch):
                if net.in_channels == 1:
                    x = torch.from_numpy(frames[i:i + batch][:, None]).to(dev)
                else:
                    x = torch.from_numpy(frames[i:i + batch]).permute(0, 3, 1, 2).float().div(255).to(dev)
                feats.append(net.encode(x).cpu().numpy().astype(np.float16))
        np.save(out, np.concatenate(feats))


# -- replans ------------------------------------------------------------------------------
def replan_chunk(chunk, k=3, bound=1.0, seed=0, size=None):
    """chunk_*.npz -> replan_*.npz: for every frame, k position errors as the localization
    draws them and the guidance the planner gives from each wrong position (what the policy
    meets under a noisy pose). A wrong position the planner refuses is drawn again (5 tries),
    then left at zero error. Checks first that it replans the chunk's own paths."""
    from glocdiff_ros.core.errors import PlanningError
    from glocdiff_ros.core.guidance import GuidanceConfig, guidance_points
    from glocdiff_ros.core.planner import FloorPlanPlanner
    from glocdiff_ros.tools.dataset import chunk_world

    chunk = Path(chunk)
    out = chunk.with_name(chunk.name.replace("chunk_", "replan_"))
    cseed = int(chunk.stem.split("_")[1])
    with np.load(chunk) as d:
        pose, goal, guid = d["pose"].astype(np.float64), d["goal"].astype(np.float64), d["guidance_w"]
    planner = FloorPlanPlanner(chunk_world(cseed, 1, size=size).floorplan)
    cfg = GuidanceConfig()

    def guidance_from(xy, i):
        return guidance_points(planner.plan(xy, goal[i]).path, cfg)

    for i in np.linspace(0, len(pose) - 1, 3).astype(int):
        if not np.allclose(guidance_from(pose[i, :2], i), guid[i], atol=1e-3):
            raise SystemExit(f"train: {chunk} was not recorded in world {cseed} as generated now "
                             f"(its paths do not replan); rebuild the data stage")
    rng = np.random.default_rng([seed, cseed])
    offsets = np.zeros((len(pose), k, 2), np.float32)
    replans = np.repeat(guid[:, None].astype(np.float32), k, axis=1)
    for i in range(len(pose)):
        for j in range(k):
            for e in localization_offsets(rng, bound, 5):
                try:
                    replans[i, j] = guidance_from(pose[i, :2] + e, i)
                except PlanningError:
                    continue
                offsets[i, j] = e
                break
    np.savez(out, offset=offsets, guidance_w=replans)
    return out


def replan_chunks(data_dir, k=3, bound=1.0, seed=0, workers=None, size=None):
    import multiprocessing as mp

    from tqdm import tqdm

    todo = [f for f in _chunks(data_dir) if not f.with_name(f.name.replace("chunk_", "replan_")).exists()]
    if not todo:
        return
    with mp.get_context("spawn").Pool(workers or os.cpu_count() or 2) as pool:
        jobs = [pool.apply_async(replan_chunk, (f, k, bound, seed, size)) for f in todo]
        for job in tqdm(jobs, desc="replans", unit="chunk"):
            job.get()


# -- policy -------------------------------------------------------------------------------
class SampleBank:
    """Every sample of every chunk in memory (features, not pixels), batched with numpy."""

    def __init__(self, data_dir, prefix="feat_", replans=False):
        feats, ctx, pose, goal, guid, wps, cid, fps, meta = [], [], [], [], [], [], [], [], []
        offsets, replanned = [], []
        offset = 0
        for c, f in enumerate(_chunks(data_dir, prefix)):
            ff = f.with_name(f.name.replace("chunk_", prefix).replace(".npz", ".npy"))
            with np.load(f) as d:
                n = len(d["pose"])
                feats.append(np.load(ff))
                ctx.append(d["ctx"] + offset)
                pose.append(d["pose"])
                goal.append(d["goal"])
                guid.append(d["guidance_w"])
                wps.append(d["waypoints_w"])
                cid.append(np.full(n, c, np.int32))
                fps.append(d["floorplan"])
                meta.append([d["fp_origin"][0], d["fp_origin"][1], float(d["fp_resolution"]), float(d["fp_scale"])])
            if replans:
                rp = f.with_name(f.name.replace("chunk_", "replan_"))
                if not rp.exists():
                    raise SystemExit(f"train: {rp} is missing; run the replans stage")
                with np.load(rp) as r:
                    offsets.append(r["offset"])
                    replanned.append(r["guidance_w"])
            offset += n
        self.feats = np.concatenate(feats)
        self.ctx, self.pose, self.goal = np.concatenate(ctx), np.concatenate(pose), np.concatenate(goal)
        self.guid, self.wps, self.cid = np.concatenate(guid), np.concatenate(wps), np.concatenate(cid)
        self.offsets = np.concatenate(offsets) if replans else None
        self.replans = np.concatenate(replanned) if replans else None
        self.floorplans = np.stack(fps)
        self.meta = np.asarray(meta)
        self.n = len(self.pose)
        sizes = np.bincount(self.cid, minlength=len(fps))
        self.chunk_start, self.chunk_size = np.concatenate([[0], np.cumsum(sizes)[:-1]]), sizes

    def batch(self, rng, size, path_bound, pose_noise=True, sigma_xy=0.1, sigma_yaw=math.pi / 36, maps=16,
              use_path=True, localization_share=0.0):
        """A batch from `maps` worlds (the floor-plan encoder then runs on 16 images, not 192):
        each world's samples are drawn uniformly, worlds in proportion to their samples.
        localization_share: this share of the samples gets, instead of the N(0, sigma_xy)
        position noise, one of its frame's localization errors with the path replanned from
        the wrong position (the replans stage)."""
        m = min(maps, len(self.chunk_size))
        chosen = rng.choice(len(self.chunk_size), m, replace=False, p=self.chunk_size / self.n)
        per = np.full(m, size // m)
        per[: size - per.sum()] += 1
        i = np.concatenate([self.chunk_start[c] + rng.integers(0, self.chunk_size[c], k) for c, k in zip(chosen, per)])
        fp_index = np.repeat(np.arange(m), per)
        pose = self.pose[i].astype(np.float64)
        noisy = pose.copy()
        guid_w = self.guid[i]
        if pose_noise:
            noisy[:, :2] += rng.normal(0, sigma_xy, (size, 2))
            noisy[:, 2] += rng.normal(0, sigma_yaw, size)
        if localization_share > 0 and pose_noise:
            if self.replans is None:
                raise ValueError("localization_share needs SampleBank(..., replans=True)")
            pick = rng.random(size) < localization_share
            k = rng.integers(0, self.offsets.shape[1], size)
            noisy[pick, :2] = pose[pick, :2] + self.offsets[i[pick], k[pick]]
            guid_w = np.where(pick[:, None, None], self.replans[i, k], guid_w)
        guid_w = guid_w + (rng.uniform(0, path_bound, guid_w.shape) if path_bound > 0 else 0.0)
        guid = _to_agent(guid_w, noisy) if use_path else np.zeros(self.guid[i].shape)
        target = _to_agent(self.wps[i], pose)
        meta = self.meta[self.cid[i]]
        return {"feats": self.feats[self.ctx[i]].astype(np.float32), "floorplan": self.floorplans[chosen],
                "fp_index": fp_index,
                "pose_goal": _pose_goal(noisy, self.goal[i], meta), "guidance": guid.astype(np.float32),
                "waypoints": target.astype(np.float32)}


def _to_agent(pts, pose):
    """pts (B, T, 2) world, pose (B, 3) -> agent frame."""
    c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
    dx, dy = pts[..., 0] - pose[:, None, 0], pts[..., 1] - pose[:, None, 1]
    return np.stack([dx * c + dy * s, -dx * s + dy * c], axis=-1)


def _pose_goal(pose, goal, meta, size=128, goal_scale=10.0):
    """Batched core.features.pose_goal_vector (same formula; a test pins them together)."""
    def norm(xy):
        return (xy - meta[:, :2]) / meta[:, 2:3] * meta[:, 3:4] / size
    ga = _to_agent(goal[:, None, :].astype(np.float64), pose)[:, 0]
    dist = np.linalg.norm(ga, axis=1, keepdims=True)
    return np.concatenate([norm(pose[:, :2]), np.cos(pose[:, 2:3]), np.sin(pose[:, 2:3]), ga / goal_scale,
                           dist / goal_scale, norm(goal.astype(np.float64))], axis=1).astype(np.float32)


def train_policy(data_dir, out, iters, batch, seed, lr=3e-4, epochs=20, alpha=0.1, ckpt_every=500,
                 ckpt_dir="runs/policy", perturbation="paper", log_every=50, use_path=True, features="feat_"):
    import torch
    from tqdm import tqdm

    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
    from glocdiff_ros.core.weights import load_module, save_module

    if perturbation not in PERTURBATIONS:
        raise ValueError(f"perturbation must be one of {PERTURBATIONS}, got {perturbation!r}")
    no_perturbation = perturbation == "none"
    rank = int(os.environ.get("RANK", 0))
    world = int(os.environ.get("WORLD_SIZE", 1))
    if world > 1:
        torch.distributed.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
    torch.manual_seed(seed + rank)
    rng = np.random.default_rng(seed + 7919 * rank)
    dev = _device()
    bank = SampleBank(data_dir, features, replans=perturbation == "localization")
    cfg = ModelConfig()
    net = GlocDiffNet(cfg).to(dev)
    ema = GlocDiffNet(cfg).to(dev)
    ema.load_state_dict(net.state_dict())
    ema.requires_grad_(False)
    model = torch.nn.parallel.DistributedDataParallel(net) if world > 1 else net
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=1e-6)
    warmup = max(1, min(200, iters // 10))   # at least one step: fewer than 10 iterations divided by 0
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warmup) * 0.5 * (1 + math.cos(math.pi * min(s, iters) / iters)))
    ckpt = Path(ckpt_dir)
    start = 0
    if (ckpt / "state.json").exists():
        state = json.loads((ckpt / "state.json").read_text())
        load_module(net, ckpt / "model.safetensors")
        load_module(ema, ckpt / "ema.safetensors")
        _load_opt(opt, ckpt / "optim.safetensors", state["optim"])
        start = state["step"]
        rng = np.random.default_rng([seed + 7919 * rank, start])
        for _ in range(start):
            sched.step()
        if rank == 0:
            print(f"train: resumed at step {start} from {ckpt}")
    iters_per_epoch = max(1, iters // epochs)
    bar = tqdm(range(start, iters), desc="policy", unit="it", initial=start, total=iters, disable=rank != 0)
    losses = []
    t0 = time.time()
    for step in bar:
        epoch = step // iters_per_epoch
        bound = 0.0 if no_perturbation else perturbation_bound(epoch, epochs, alpha)
        share = perturbation_bound(epoch, epochs, LOCALIZATION_SHARE) if perturbation == "localization" else 0.0
        b = bank.batch(rng, batch, bound, pose_noise=not no_perturbation, use_path=use_path,
                       localization_share=share)
        t = {k: torch.from_numpy(v).to(dev) for k, v in b.items()}
        fp = t["floorplan"].float().div(255).unsqueeze(1)
        loss = model(t["feats"], fp, t["pose_goal"], t["guidance"], t["waypoints"], t["fp_index"])  # forward = loss
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()
        sched.step()
        with torch.no_grad():
            decay = min(0.999, (1 + step) / (10 + step))
            for pe, p in zip(ema.parameters(), net.parameters()):
                pe.mul_(decay).add_(p.detach(), alpha=1 - decay)
        losses.append(float(loss))
        if step % log_every == 0:
            bar.set_postfix(loss=f"{np.mean(losses[-log_every:]):.4f}", bound=f"{bound:.3f}")
        if rank == 0 and ((step + 1) % ckpt_every == 0 or step + 1 == iters):
            ckpt.mkdir(parents=True, exist_ok=True)
            save_module(net, ckpt / "model.safetensors", cfg)
            save_module(ema, ckpt / "ema.safetensors", cfg)
            meta = _save_opt(opt, ckpt / "optim.safetensors")
            (ckpt / "state.json").write_text(json.dumps({"step": step + 1, "optim": meta}))
    elapsed = time.time() - t0
    final = float(np.mean(losses[-200:])) if losses else float("nan")
    if rank == 0:
        save_module(ema.cpu(), out, cfg, {"kind": "GlocDiffNet", "iters": iters, "batch": batch * world,
                                          "samples": bank.n, "final_loss": final, "seed": seed,
                                          "perturbation": perturbation, "path": use_path,
                                          "features": features, "train_seconds": elapsed,
                                          "depth_input": "depth" if features == DEPTH_FEATURES else "rgb"})
    if world > 1:
        torch.distributed.destroy_process_group()
    return final


def _save_opt(opt, path):
    from safetensors.torch import save_file

    sd = opt.state_dict()
    tensors, meta = {}, {"param_groups": sd["param_groups"], "scalars": {}}
    for pid, st in sd["state"].items():
        for k, v in st.items():
            if hasattr(v, "shape"):
                tensors[f"{pid}.{k}"] = v.detach().cpu().contiguous()
            else:
                meta["scalars"][f"{pid}.{k}"] = v
    save_file(tensors, str(path))
    return meta


def _load_opt(opt, path, meta):
    from safetensors.torch import load_file

    tensors = load_file(str(path))
    state = {}
    for key, v in tensors.items():
        pid, k = key.split(".", 1)
        state.setdefault(int(pid), {})[k] = v
    for key, v in meta["scalars"].items():
        pid, k = key.split(".", 1)
        state.setdefault(int(pid), {})[k] = v
    opt.load_state_dict({"state": state, "param_groups": meta["param_groups"]})


def dagger_round(args, k: int, weights: Path, depth_w: Path, features: str = "feat_"):
    """Round k: rollouts of the current weights in the first --dagger-worlds training worlds
    (chunks skipped when there), the plain-look share (--plain-worlds, made once), their
    features, the policy retrained on every chunk (its own checkpoints, so an interrupted round
    resumes), then the round's marker."""
    import multiprocessing as mp

    from tqdm import tqdm

    from glocdiff_ros.tools.dataset import TRAIN_FIRST_SEED, build_onpolicy_chunk

    method = "glocdiff_rgbd" if features == DEPTH_FEATURES else "glocdiff"
    marker = Path(args.data) / f"dagger_round_{k}{'d' if method == 'glocdiff_rgbd' else ''}.json"
    if marker.exists():
        done_with = json.loads(marker.read_text()).get("plain_worlds", 0)
        if done_with != args.plain_worlds:
            raise SystemExit(f"train: on-policy round {k} was done with --plain-worlds {done_with} ({marker}), this "
                             f"run asks for {args.plain_worlds}: use another --data, or move the marker aside to "
                             "redo the round")
        return
    t = time.time()
    seeds = list(range(TRAIN_FIRST_SEED, TRAIN_FIRST_SEED + args.dagger_worlds))
    frames = reached = 0
    with mp.get_context("spawn").Pool(os.cpu_count() or 2) as pool:
        jobs = [pool.apply_async(build_onpolicy_chunk, (s, args.data, k, args.dagger_episodes, str(weights.parent),
                                                        args.look), {"method": method}) for s in seeds]
        for job in tqdm(jobs, desc=f"dagger round {k}", unit="world"):
            _, n, r = job.get()
            frames += max(n, 0)
            reached += r
    t_roll = time.time() - t
    plain = 0
    if args.plain_worlds > 0:
        from glocdiff_ros.tools.dataset import build_plain_share

        plain = build_plain_share(args.data, args.plain_worlds, os.cpu_count() or 2)
    compute_features(args.data, depth_w, prefix=features)
    t = time.time()
    loss = train_policy(args.data, weights, args.iters, args.batch, args.seed + k, args.lr,
                        ckpt_dir=f"{args.ckpt_dir}_dagger{k}", ckpt_every=args.ckpt_every,
                        perturbation=args.perturbation, features=features)
    marker.write_text(json.dumps({"round": k, "worlds": len(seeds), "episodes": args.dagger_episodes,
                                  "new_frames": frames,
                                  "plain_worlds": args.plain_worlds, "plain_look_frames": plain,
                                  "policy_reached": reached, "rollouts_s": round(t_roll),
                                  "policy_s": round(time.time() - t), "loss": float(loss)}, indent=1))
    print(f"train: dagger round {k}: {frames} new frames, the policy reached {reached} of "
          f"{len(seeds) * args.dagger_episodes} goals, rollouts {t_roll:.0f} s, policy loss {loss:.4f} -> {weights}")


def parse_args(argv=None) -> argparse.Namespace:
    """The command line, with the recipe's defaults resolved (they depend on --look and --ablation)."""
    ap = argparse.ArgumentParser(prog="glocdiff train", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="data/train")
    ap.add_argument("--models", default="models")
    ap.add_argument("--worlds", type=int, default=120)
    ap.add_argument("--look", choices=["randomized", "plain"], default="randomized",
                    help="the data stage's camera look (glocdiff dataset --look); the shipped weights were "
                         "trained on randomized (and a plain share, --plain-worlds)")
    ap.add_argument("--input", choices=["rgb", "depth"], default="rgb",
                    help="what the depth cue reads: rgb (the shipped RGB model) or depth, the RGB-D model: a "
                         f"depth autoencoder on the depth camera's image -> models/{RGBD_DEPTH_NAME} and "
                         f"models/{RGBD_POLICY_NAME}, from the same data")
    ap.add_argument("--depth-iters", type=int, default=1200)
    ap.add_argument("--depth-batch", type=int, default=48)
    ap.add_argument("--iters", type=int, default=6000)
    ap.add_argument("--batch", type=int, default=192)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ckpt-dir", default="runs/policy")
    ap.add_argument("--ckpt-every", type=int, default=500)
    ap.add_argument("--perturbation", choices=PERTURBATIONS, default="paper",
                    help="training noise on path and pose (none: the w/o perturbation ablation)")
    ap.add_argument("--ablation", choices=sorted(ABLATIONS),
                    help="train one of the benchmark's ablations into <ablation-dir>/glocdiff_<name>.safetensors "
                         "(same data, iterations and seed as the shipped model)")
    ap.add_argument("--ablation-dir", default="runs/ablations", help="where ablation weights go (not shipped)")
    ap.add_argument("--out-name", default=None, help="the policy's file name (default glocdiff.safetensors; "
                                                      f"--input depth: {RGBD_POLICY_NAME})")
    ap.add_argument("--stages", default=None,
                    help="comma-separated (default: data,depth,features,policy,dagger, then invariance for "
                         "the RGB model on randomised looks)")
    ap.add_argument("--dagger-rounds", type=int, default=None,
                    help="rounds of on-policy data and retraining (default: 1; with --look plain or an "
                         "ablation: 0)")
    ap.add_argument("--dagger-worlds", type=int, default=40, help="training worlds the policy drives per round")
    ap.add_argument("--dagger-episodes", type=int, default=3, help="episodes per world and round")
    ap.add_argument("--plain-worlds", type=int, default=None,
                    help="with --dagger-rounds: the on-policy retraining also learns from the first N training "
                         "worlds' expert episodes in the plain look (data/train/chunk_plain_*.npz), so that the "
                         "plain look is one more variation (default: 40 where there are rounds on "
                         "randomised-look data, else 0)")
    ap.add_argument("--invariance-worlds", type=int, default=120,
                    help="invariance stage: training worlds whose poses are rendered in the plain and randomised looks")
    ap.add_argument("--invariance-iters", type=int, default=1200, help="invariance stage: fine-tuning iterations")
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="the data stage's worlds as Ray tasks (glocdiff dataset --ray)")
    args = ap.parse_args(argv)
    if args.dagger_rounds is None:      # the shipped recipe; the plain-look model and the ablations had none
        args.dagger_rounds = 0 if args.look == "plain" or args.ablation else 1
    if args.stages is None:
        args.stages = "data,depth,features,policy,dagger" + (
            ",invariance" if args.look == "randomized" and args.input == "rgb" and not args.ablation else "")
    if args.dagger_rounds < 0:
        ap.error(f"--dagger-rounds must be 0 or more, got {args.dagger_rounds}")
    if args.input == "depth" and args.ablation:
        ap.error("--ablation trains a variant of the RGB model: leave out --input depth")
    if args.out_name is None:
        args.out_name = RGBD_POLICY_NAME if args.input == "depth" else "glocdiff.safetensors"
    if args.plain_worlds is None:   # the plain-look share is for the camera's look: depth has none
        args.plain_worlds = (40 if args.dagger_rounds > 0 and args.look == "randomized" and not args.ablation
                             and args.input == "rgb" else 0)
    if args.plain_worlds > 0 and args.input == "depth":
        ap.error("--plain-worlds: a plain-look share teaches the RGB model a look; an RGB-D model's depth has none")
    if args.plain_worlds < 0 or (args.plain_worlds > 0 and (args.dagger_rounds < 1 or args.look != "randomized"
                                                             or args.ablation)):
        ap.error(f"--plain-worlds {args.plain_worlds}: a plain-look share is added to randomised-look data "
                 "(--look randomized) by the on-policy rounds: give --dagger-rounds 1 or more (an ablation has none)")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    import torch

    use_path, features = True, "feat_"
    if args.ablation:
        ab = ABLATIONS[args.ablation]
        args.out_name = f"glocdiff_{ab['name']}.safetensors"
        args.ckpt_dir = f"{args.ckpt_dir}_{ab['name']}"
        stages = [s for s in args.stages.split(",") if s != "data"]   # the shipped model's data
        args.perturbation = ab.get("perturbation", args.perturbation)
        use_path = ab.get("use_path", True)
        if ab.get("rgb_encoder"):
            features = "rgbfeat_"

    torch.set_num_threads(int(os.environ.get("GLOCDIFF_THREADS", os.cpu_count() or 2)))
    if not args.ablation:
        stages = args.stages.split(",")
    models = Path(args.models)
    depth_w = models / "depth_rgb.safetensors"
    source = "rgb"
    # the policy learns from the pre-trained encoder's features; once the invariance stage has
    # replaced depth_rgb.safetensors, the pre-trained one it kept gives them
    feature_w = models / "depth_rgb_pretrained.safetensors"
    if not feature_w.exists():
        feature_w = depth_w
    if args.input == "depth":
        depth_w, features, source = models / RGBD_DEPTH_NAME, DEPTH_FEATURES, "depth"
        feature_w = depth_w
        args.ckpt_dir = f"{args.ckpt_dir}_rgbd"
    t_all = time.time()
    if "data" in stages:
        from glocdiff_ros.tools.dataset import main as dataset_main

        dataset_main(["--out", args.data, "--worlds", str(args.worlds), "--workers", str(os.cpu_count() or 2),
                      "--look", args.look]
                     + (["--ray", args.ray] if args.ray else []))
    if "depth" in stages and (args.force or not depth_w.exists()):
        t = time.time()
        loss = train_depth(args.data, depth_w, args.depth_iters, args.depth_batch, args.seed, source=source)
        print(f"train: depth module ({source} in) L1(log depth) {loss:.4f} in {time.time() - t:.0f} s -> {depth_w}")
        if feature_w != depth_w:      # a pre-trained encoder kept from before this one is stale
            feature_w.unlink()
            feature_w = depth_w
    if args.ablation and ABLATIONS[args.ablation].get("rgb_encoder"):
        rgb_w = Path(args.ablation_dir) / "rgb_encoder.safetensors"
        rgb_w.parent.mkdir(parents=True, exist_ok=True)
        if args.force or not rgb_w.exists():
            t = time.time()
            loss = train_depth(args.data, rgb_w, args.depth_iters, args.depth_batch, args.seed, target="image")
            print(f"train: RGB encoder L1(log grey) {loss:.4f} in {time.time() - t:.0f} s -> {rgb_w}")
        compute_features(args.data, rgb_w, prefix="rgbfeat_")
    elif "features" in stages:
        compute_features(args.data, feature_w, prefix=features)
    if args.perturbation == "localization" and "policy" in stages:
        t = time.time()
        replan_chunks(args.data, REPLANS_PER_FRAME, LOCALIZATION_BOUND, args.seed)
        print(f"train: replans in {time.time() - t:.0f} s")
    out = (Path(args.ablation_dir) if args.ablation else models) / args.out_name
    out.parent.mkdir(parents=True, exist_ok=True)
    if "policy" in stages and (args.force or not out.exists()):
        t = time.time()
        loss = train_policy(args.data, out, args.iters, args.batch, args.seed, args.lr, ckpt_dir=args.ckpt_dir,
                            ckpt_every=args.ckpt_every, perturbation=args.perturbation, use_path=use_path,
                            features=features)
        print(f"train: policy loss {loss:.4f} in {time.time() - t:.0f} s -> {out}")
    if "dagger" in stages and args.dagger_rounds > 0 and not args.ablation:
        for k in range(1, args.dagger_rounds + 1):
            dagger_round(args, k, out, feature_w, features)
    if "invariance" in stages and not args.ablation and args.input == "rgb":
        from glocdiff_ros.tools.invariance import run_stage

        run_stage(models, args.invariance_worlds, os.cpu_count() or 2, args.invariance_iters, args.seed)
    print(f"train: done in {time.time() - t_all:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
