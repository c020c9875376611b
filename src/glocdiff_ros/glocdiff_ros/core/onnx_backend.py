"""The policy's networks run by ONNX Runtime, from the files `glocdiff export onnx` writes.

ONNX Runtime is imported only here, and only when a Policy asks for backend onnxruntime.
Providers: CUDA and TensorRT where this onnxruntime build has them and `providers` asks,
else the CPU provider. The files are refused, with the reason, when they were exported from
other weights or for another K, schedule, context or image size than the Policy's.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.model.onnx_export import FORMAT, MANIFEST, PARTS, file_sha256


class OnnxNetworks:
    def __init__(self, folder, expect: dict, weights: dict, threads: int = 2, providers=("CPUExecutionProvider",)):
        """folder: an export's folder; expect: manifest values the Policy needs (num_samples,
        timesteps, horizon, context, image_size, image_channels); weights: {"model_sha256": path,
        "depth_sha256": path}, the safetensors files the Policy was loaded from."""
        folder = Path(folder)
        where = f"policy: backend onnxruntime: {folder}"
        manifest_path = folder / MANIFEST
        if not manifest_path.is_file():
            raise GlocDiffError(f"{where} has no {MANIFEST}; write the ONNX files with `glocdiff export onnx --out {folder}`")
        try:
            manifest = json.loads(manifest_path.read_text())
        except (OSError, ValueError) as e:
            raise GlocDiffError(f"{where}/{MANIFEST} is not readable JSON ({e})") from None
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise GlocDiffError(f"{where}/{MANIFEST}: format {manifest.get('format') if isinstance(manifest, dict) else '?'}"
                                f", this version reads {FORMAT}; export again")
        for key, value in expect.items():
            if manifest.get(key) != value:
                raise GlocDiffError(f"{where} was exported for {key}={manifest.get(key)}, the policy runs {key}={value}; "
                                    "export again with the policy's settings")
        for key, path in weights.items():
            if manifest.get(key) != file_sha256(path):
                raise GlocDiffError(f"{where} was exported from other weights than {path}; export again")
        try:
            import onnxruntime as ort
        except ImportError:
            raise GlocDiffError("policy: backend onnxruntime needs the onnxruntime package") from None
        options = ort.SessionOptions()
        options.intra_op_num_threads = int(threads)
        options.inter_op_num_threads = 1
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")   # torch's sampler ops run between calls
        options.log_severity_level = 3      # errors only: the optimiser's notes are not the user's business
        available = set(ort.get_available_providers())
        chosen = [p for p in providers if p in available] or ["CPUExecutionProvider"]
        self.providers = chosen
        # TensorRT builds an engine per graph on first use (minutes on a Jetson): fp16, cached
        # beside the files so that the next start reuses it
        trt = {"trt_fp16_enable": True, "trt_engine_cache_enable": True,
               "trt_engine_cache_path": str(folder / "trt_cache")}
        chosen = [(p, trt) if p == "TensorrtExecutionProvider" else p for p in chosen]
        self.graphs = {}
        for name in PARTS:
            path = folder / manifest["files"][name]
            try:
                self.graphs[name] = ort.InferenceSession(str(path), options, providers=chosen)
            except Exception as e:  # noqa: BLE001 - a missing, truncated or foreign file
                raise GlocDiffError(f"{where}: cannot load {path.name} ({e})") from None
        self.manifest = manifest

    def _run(self, name, **inputs):
        feeds = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in inputs.items()}
        return self.graphs[name].run(None, feeds)

    def encode(self, image: np.ndarray) -> np.ndarray:
        return self._run("depth_encoder", image=image)[0]

    def depth_from_latent(self, latent: np.ndarray) -> np.ndarray:
        return self._run("depth_decoder", latent=latent)[0]

    def floorplan(self, image: np.ndarray) -> np.ndarray:
        return self._run("floorplan_encoder", floorplan=image)[0]

    def condition(self, depth_features, floorplan_feature, pose_goal, guidance):
        return self._run("condition_encoder", depth_features=depth_features, floorplan_feature=floorplan_feature,
                         pose_goal=pose_goal, guidance=guidance)

    def noise(self, sample, film, f2, f1) -> np.ndarray:
        return self._run("denoiser", sample=sample, film=film, f2=f2, f1=f1)[0]
