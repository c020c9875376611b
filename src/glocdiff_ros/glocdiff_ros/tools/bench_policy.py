"""`glocdiff bench policy`: one full policy step (a new frame -> depth feature -> attention ->
denoising of K=8 samples -> clearance choice) on 2 CPU threads, p50 and p95, next to an
eager run of the same model without caching (no JIT, floor plan re-encoded every step), in
the same process. Uses the shipped weights when present (else an untrained model of the same
shape: the cost does not depend on the weights). Last line: JSON."""
from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np


def _time_steps(policy, world, n, reencode):
    from glocdiff_ros.core.guidance import path_guidance
    from glocdiff_ros.core.planner import FloorPlanPlanner
    from glocdiff_ros.sim.agv import AgvSim

    sim = AgvSim(world)
    ep = world.episodes[0]
    sim.reset(ep.start)
    planner = FloorPlanPlanner(world.floorplan)
    times = []
    for i in range(n + 5):
        sim.run(0.2, 0.3, 0.1)
        rgb, _ = sim.render()
        pose = sim.pose
        guidance = path_guidance(planner.plan(pose[:2], ep.goal).path, pose)
        t0 = time.perf_counter()
        if reencode:
            policy._fp_cache.clear()
            policy.set_floorplan(world.floorplan, key=world.name)
        policy.push_frame(rgb)
        policy.step(pose, ep.goal, guidance)
        if i >= 5:
            times.append(time.perf_counter() - t0)
    sim.close()
    return np.array(times) * 1e3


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
    results = {}
    for label, jit, reencode in (("cached", True, False), ("eager", False, True)):
        cfg = dataclasses.replace(base, jit=jit)
        if shipped:
            policy = Policy.load(cfg)
        else:
            torch.manual_seed(0)
            policy = Policy(GlocDiffNet(ModelConfig()), DepthNet(), cfg)
        policy.set_floorplan(world.floorplan, key=world.name)
        ms = _time_steps(policy, world, args.steps, reencode)
        results[label] = ms
        print(f"{label:>6}: p50 {np.percentile(ms, 50):.1f} ms, p95 {np.percentile(ms, 95):.1f} ms "
              f"({'JIT-frozen U-Net, floor plan cached' if jit else 'eager, floor plan re-encoded'})", flush=True)
    out = {"p50_ms": round(float(np.percentile(results["cached"], 50)), 2),
           "p95_ms": round(float(np.percentile(results["cached"], 95)), 2),
           "eager_p50_ms": round(float(np.percentile(results["eager"], 50)), 2),
           "eager_p95_ms": round(float(np.percentile(results["eager"], 95)), 2),
           "samples": args.samples, "diffusion_steps": args.diffusion_steps or 10, "threads": args.threads,
           "weights": "shipped" if shipped else "untrained"}
    print(json.dumps(out))
    return 0
