"""`glocdiff bench policy`: one full policy step (a new frame -> depth feature -> attention ->
denoising of K=8 samples -> clearance choice) on 2 CPU threads, p50 and p95, next to an
eager run of the same model (no JIT, no GEMM convolutions, floor plan re-encoded every step;
both share the U-Net's condition over the K samples and 10 steps, `Policy._denoise`), in
the same process, on the same frames (rendered before the timing). Uses the shipped weights when present (else an untrained model of the same
shape: the cost does not depend on the weights). Last line: JSON."""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np


def _frames(world, n):
    """A drive's frames, poses and guidance, rendered before any timing: the renderer's
    threads (software OpenGL here) are not part of a policy step, and on the robot the
    camera is another process."""
    from glocdiff_ros.core.guidance import path_guidance
    from glocdiff_ros.core.planner import FloorPlanPlanner
    from glocdiff_ros.sim.agv import AgvSim

    sim = AgvSim(world)
    ep = world.episodes[0]
    sim.reset(ep.start)
    planner = FloorPlanPlanner(world.floorplan)
    out = []
    for _ in range(n):
        sim.run(0.2, 0.3, 0.1)
        rgb, _ = sim.render()
        pose = sim.pose
        out.append((rgb, pose, path_guidance(planner.plan(pose[:2], ep.goal).path, pose)))
    sim.close()
    return ep.goal, out


def _time_steps(policy, world, goal, frames, reencode):
    times, phases = [], []
    for i, (rgb, pose, guidance) in enumerate(frames):
        t0 = time.perf_counter()
        if reencode:
            policy._fp_cache.clear()
            policy.set_floorplan(world.floorplan, key=world.name)
        policy.push_frame(rgb)
        t1 = time.perf_counter()
        out = policy.step(pose, goal, guidance)
        if i >= 5:
            times.append(time.perf_counter() - t0)
            phases.append({"frame": t1 - t0, **out.phases})
    return np.array(times) * 1e3, {k: 1e3 * float(np.median([p[k] for p in phases])) for k in phases[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench policy", description=__doc__)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--models", default="models")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--diffusion-steps", type=int, default=0, help="0: the model's (10, DDPM)")
    args = ap.parse_args(argv)
    import torch

    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
    from glocdiff_ros.core.policy import Policy, PolicyConfig
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    torch.set_num_threads(args.threads)
    world = generate_world(900001, WorldConfig(size=(10.0, 14.0)))
    base = PolicyConfig(model_path=str(Path(args.models) / "glocdiff.safetensors"),
                        depth_path=str(Path(args.models) / "depth_rgb.safetensors"), threads=args.threads,
                        num_samples=args.samples, diffusion_steps=args.diffusion_steps)
    shipped = Path(base.model_path).exists() and Path(base.depth_path).exists()
    goal, frames = _frames(world, args.steps + 5)
    results = {}
    for label, jit, reencode in (("cached", True, False), ("eager", False, True)):
        cfg = dataclasses.replace(base, jit=jit)
        if shipped:
            policy = Policy.load(cfg)
        else:
            torch.manual_seed(0)
            policy = Policy(GlocDiffNet(ModelConfig()), DepthNet(), cfg)
        policy.set_floorplan(world.floorplan, key=world.name)
        ms, parts = _time_steps(policy, world, goal, frames, reencode)
        results[label] = ms
        print(f"{label:>6}: p50 {np.percentile(ms, 50):.1f} ms, p95 {np.percentile(ms, 95):.1f} ms "
              f"({'GEMM convolutions, JIT-frozen U-Net, floor plan cached' if jit else 'eager, floor plan re-encoded'}); "
              "median ms: " + ", ".join(f"{k} {v:.1f}" for k, v in parts.items()), flush=True)
    out = {"p50_ms": round(float(np.percentile(results["cached"], 50)), 2),
           "p95_ms": round(float(np.percentile(results["cached"], 95)), 2),
           "eager_p50_ms": round(float(np.percentile(results["eager"], 50)), 2),
           "eager_p95_ms": round(float(np.percentile(results["eager"], 95)), 2),
           "samples": args.samples, "diffusion_steps": args.diffusion_steps or 10, "threads": args.threads,
           "weights": "shipped" if shipped else "untrained"}
    print(json.dumps(out))
    return 0
