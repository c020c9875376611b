"""Training on several processes: torchrun with the gloo backend on CPU, as on several machines."""
import json
import os
import socket
import subprocess
import sys

import numpy as np
import pytest


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(600)
def test_torchrun_trains_the_policy_on_two_processes_with_gloo(tmp_path):
    from glocdiff_ros.core.weights import read_metadata
    from glocdiff_ros.tools.dataset import build_chunk

    data = tmp_path / "data"
    build_chunk(4244, str(data), episodes=1, size=(8.0, 9.0))
    n = len(np.load(data / "chunk_0004244.npz")["pose"])
    np.save(data / "feat_0004244.npy", np.random.default_rng(0).normal(size=(n, 256)).astype(np.float16))
    # what docs name for several machines (--nnodes, --node_rank, --master_addr), here on one
    argv = [sys.executable, "-m", "torch.distributed.run", "--nnodes", "1", "--node_rank", "0",
            "--nproc_per_node", "2", "--master_addr", "127.0.0.1", "--master_port", str(_free_port()),
            "-m", "glocdiff_ros", "train", "--stages", "policy", "--data", str(data), "--models", str(tmp_path / "m"),
            "--iters", "4", "--batch", "4", "--ckpt-dir", str(tmp_path / "ckpt"), "--ckpt-every", "2"]
    env = {**os.environ, "GLOCDIFF_THREADS": "1", "OMP_NUM_THREADS": "1"}
    run = subprocess.run(argv, capture_output=True, text=True, timeout=500, env=env)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    meta = read_metadata(tmp_path / "m" / "glocdiff.safetensors")
    assert int(meta["batch"]) == 8                       # 4 per rank, 2 ranks
    assert json.loads((tmp_path / "ckpt" / "state.json").read_text())["step"] == 4
