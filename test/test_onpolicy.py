"""On-policy data (DAgger): the policy drives, every state it visited is labelled with the
expert's plan from exactly there, and the chunk trains like any other."""
import dataclasses

import numpy as np

from glocdiff_ros.benchmark.episode import EvalConfig
from glocdiff_ros.benchmark.methods import make_method
from glocdiff_ros.core.controller import ControllerConfig
from glocdiff_ros.sim.agv import AgvSim, SimConfig
from glocdiff_ros.sim.expert import ExpertConfig, expert_planner_for, expert_waypoints
from glocdiff_ros.sim.onpolicy import onpolicy_episodes
from glocdiff_ros.tools.dataset import assemble_chunk, chunk_world, write_chunk
from glocdiff_ros.tools.train import SampleBank


def test_onpolicy_labels_are_the_experts_plan_from_the_visited_state(tmp_path):
    world = chunk_world(4250, 1, size=(8.0, 9.0))
    cfg = dataclasses.replace(EvalConfig.from_params(), max_time=6.0)
    sim = AgvSim(world, SimConfig(look="randomized"))
    method = make_method("glocdiff", world, cfg, "models", "runs/ablations")
    (arrays, _), = onpolicy_episodes(world, sim, method, cfg, ControllerConfig(), seed=4250)
    n = len(arrays["pose"])
    assert n >= 20                                              # 6 s at a context frame every 0.2 s
    start = np.asarray(world.episodes[0].start[:2])
    assert np.linalg.norm(arrays["pose"][-1][:2] - start) > 0.2   # the policy drove
    experts = expert_planner_for(world, ExpertConfig())
    goal = np.asarray(world.episodes[0].goal)
    for i in (0, n // 2, n - 1):
        want = expert_waypoints(experts, arrays["pose"][i], goal, 32, 0.045, 5)
        assert np.allclose(arrays["waypoints_w"][i], want, atol=1e-6)
    assert arrays["rgb"].shape == (n, 96, 96, 3) and arrays["rgb"].dtype == np.uint8
    chunk = assemble_chunk(world, [arrays], "randomized")
    write_chunk(tmp_path / "chunk_r1_0004250.npz", chunk)
    np.save(tmp_path / "feat_r1_0004250.npy", np.zeros((n, 256), np.float16))
    bank = SampleBank(str(tmp_path))
    batch = bank.batch(np.random.default_rng(0), 8, 0.0, pose_noise=False)
    assert bank.n == n and batch["waypoints"].shape == (8, 32, 2)
    sim.close()
