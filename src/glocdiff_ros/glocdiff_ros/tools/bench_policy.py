"""`glocdiff bench policy`: one full policy step (a new frame -> depth feature -> attention ->
denoising of K=8 samples -> clearance choice) on 2 CPU threads, p50 and p95, for the torch
backend (GEMM convolutions, JIT-frozen U-Net), the onnxruntime backend (the files of
`glocdiff export onnx`; exported into a temporary folder first when --onnx-dir holds none for
these weights and settings) and an eager run of the same model (no JIT, no GEMM convolutions,
floor plan re-encoded every step), in the same process, on the same frames (rendered before
the timing) and the same noise: the backends' waypoints are compared too. All share the
Python sampler (`Policy._denoise`). Uses the shipped weights when present (else an untrained
model of the same shape: the cost does not depend on the weights). Last line: JSON."""
from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import tempfile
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
    times, phases, samples = [], [], []
    for i, (rgb, pose, guidance) in enumerate(frames):
        t0 = time.perf_counter()
        if reencode:
            policy._fp_cache.clear()
            policy.set_floorplan(world.floorplan, key=world.name)
        policy.push_frame(rgb)
        t1 = time.perf_counter()
        out = policy.step(pose, goal, guidance, seed=i)
        samples.append(out.samples)
        if i >= 5:
            times.append(time.perf_counter() - t0)
            phases.append({"frame": t1 - t0, **out.phases})
    return (np.array(times) * 1e3, {k: 1e3 * float(np.median([p[k] for p in phases])) for k in phases[0]},
            np.stack(samples))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench policy", description=__doc__)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--models", default="models")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--diffusion-steps", type=int, default=0, help="0: the model's (10, DDPM)")
    ap.add_argument("--onnx-dir", default="models/onnx", help="the export to time (made in a temporary folder "
                    "when this one holds none for these weights, K and schedule)")
    ap.add_argument("--no-onnx", action="store_true", help="time the torch backends only")
    args = ap.parse_args(argv)
    import torch

    from glocdiff_ros.core.policy import PolicyConfig
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    torch.set_num_threads(args.threads)
    world = generate_world(900001, WorldConfig(size=(10.0, 14.0)))
    base = PolicyConfig(model_path=str(Path(args.models) / "glocdiff.safetensors"),
                        depth_path=str(Path(args.models) / "depth_rgb.safetensors"), threads=args.threads,
                        num_samples=args.samples, diffusion_steps=args.diffusion_steps)
    shipped = Path(base.model_path).exists() and Path(base.depth_path).exists()
    goal, frames = _frames(world, args.steps + 5)
    runs = [("cached", dict(jit=True, backend="torch"), False, "torch: GEMM convolutions, JIT-frozen U-Net, floor plan cached")]
    tmp = None
    if not args.no_onnx and not shipped:
        print("bench policy: no weight files, so no ONNX export to time (the torch backends only)", flush=True)
    if not args.no_onnx and shipped:
        onnx_dir = _onnx_export_for(base, args.onnx_dir, shipped)
        tmp = onnx_dir if onnx_dir != args.onnx_dir else None
        runs.append(("onnx", dict(backend="onnxruntime", onnx_dir=onnx_dir, jit=False), False,
                     "onnxruntime CPU provider, floor plan cached"))
    runs.append(("eager", dict(jit=False, backend="torch"), True, "torch eager, floor plan re-encoded"))
    results, samples = {}, {}
    try:
        for label, changes, reencode, what in runs:
            policy = _policy(dataclasses.replace(base, **changes), shipped)
            policy.set_floorplan(world.floorplan, key=world.name)
            ms, parts, samples[label] = _time_steps(policy, world, goal, frames, reencode)
            results[label] = ms
            print(f"{label:>6}: p50 {np.percentile(ms, 50):.1f} ms, p95 {np.percentile(ms, 95):.1f} ms ({what}); "
                  "median ms: " + ", ".join(f"{k} {v:.1f}" for k, v in parts.items()), flush=True)
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    out = {"p50_ms": round(float(np.percentile(results["cached"], 50)), 2),
           "p95_ms": round(float(np.percentile(results["cached"], 95)), 2)}
    if "onnx" in results:
        diff = float(np.abs(samples["onnx"] - samples["cached"]).max())
        out.update({"onnx_p50_ms": round(float(np.percentile(results["onnx"], 50)), 2),
                    "onnx_p95_ms": round(float(np.percentile(results["onnx"], 95)), 2),
                    "onnx_over_torch_p95": round(float(np.percentile(results["onnx"], 95) /
                                                       np.percentile(results["cached"], 95)), 3),
                    "onnx_max_waypoint_diff_m": float(f"{diff:.3g}")})
        print(f"onnxruntime p95 / torch p95 = {out['onnx_over_torch_p95']:.2f}; largest waypoint difference "
              f"between the backends over {samples['onnx'].shape[0]} steps x K samples: {diff:.2g} m", flush=True)
    out.update({"eager_p50_ms": round(float(np.percentile(results["eager"], 50)), 2),
                "eager_p95_ms": round(float(np.percentile(results["eager"], 95)), 2),
                "samples": args.samples, "diffusion_steps": args.diffusion_steps or 10, "threads": args.threads,
                "weights": "shipped" if shipped else "untrained"})
    print(json.dumps(out))
    return 0


def _policy(cfg, shipped):
    import torch

    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
    from glocdiff_ros.core.policy import Policy

    if shipped:
        return Policy.load(cfg)
    torch.manual_seed(0)
    return Policy(GlocDiffNet(ModelConfig()), DepthNet(), cfg)


def _onnx_export_for(base, onnx_dir, shipped) -> str:
    """onnx_dir when its export matches base's weights, K and schedule; else a fresh export
    into a temporary folder (its path)."""
    from glocdiff_ros.core.errors import GlocDiffError
    from glocdiff_ros.core.model.onnx_export import export_onnx

    try:
        _policy(dataclasses.replace(base, backend="onnxruntime", onnx_dir=onnx_dir, jit=False), shipped)
        return onnx_dir
    except GlocDiffError as e:
        print(f"bench policy: {e}: exporting into a temporary folder first", flush=True)
    policy = _policy(dataclasses.replace(base, jit=False, backend="torch"), shipped)
    tmp = tempfile.mkdtemp(prefix="glocdiff-onnx-")
    t0 = time.perf_counter()
    export_onnx(policy, tmp)
    print(f"bench policy: exported in {time.perf_counter() - t0:.0f} s", flush=True)
    return tmp
