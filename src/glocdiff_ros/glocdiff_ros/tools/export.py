"""`glocdiff export onnx`: the policy's networks as ONNX files for ONNX Runtime and TensorRT
(core/model/onnx_export.py says which five graphs). The files are made for one K and one
denoising schedule: export with the settings the robot runs (params/policy.yaml's
num_samples and diffusion_steps). A policy with backend onnxruntime reads the folder."""
from __future__ import annotations

import argparse
import json
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff export", description=__doc__)
    ap.add_argument("format", choices=["onnx"])
    ap.add_argument("--out", default="models/onnx", help="folder for the .onnx files and manifest.json")
    ap.add_argument("--model", default="models/glocdiff.safetensors")
    ap.add_argument("--depth", default="models/depth_rgb.safetensors")
    ap.add_argument("--samples", type=int, default=None, help="K (default: params/policy.yaml's num_samples)")
    ap.add_argument("--diffusion-steps", type=int, default=None,
                    help="0: the model's DDPM steps; n: strided DDIM (default: params/policy.yaml's)")
    args = ap.parse_args(argv)
    from glocdiff_ros.core.errors import GlocDiffError
    from glocdiff_ros.core.model.onnx_export import export_onnx
    from glocdiff_ros.core.policy import Policy, PolicyConfig
    from glocdiff_ros.core.settings import node_config

    base = node_config("policy_node", PolicyConfig)
    cfg = PolicyConfig(**{**base.__dict__, "model_path": args.model, "depth_path": args.depth, "jit": False,
                          "backend": "torch",
                          "num_samples": base.num_samples if args.samples is None else args.samples,
                          "diffusion_steps": base.diffusion_steps if args.diffusion_steps is None
                          else args.diffusion_steps})
    if cfg.num_samples < 1:
        print(f"glocdiff export: --samples must be >= 1, got {cfg.num_samples}", file=sys.stderr)
        return 2
    try:
        policy = Policy.load(cfg)
    except GlocDiffError as e:
        print(f"glocdiff export: {e}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    manifest = export_onnx(policy, args.out)
    print(f"wrote {len(manifest['files'])} ONNX files and manifest.json to {args.out} in {time.perf_counter() - t0:.0f} s "
          f"(K={manifest['num_samples']}, {len(manifest['timesteps'])} denoising steps)")
    print(json.dumps({k: manifest[k] for k in ("num_samples", "timesteps", "model_sha256", "depth_sha256")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
