"""`glocdiff eval --graph` and the fast evaluator on the same short episode: the deployed graph
(separate processes, sim time) and the evaluator's loop reach the goal the same way."""
import math
from pathlib import Path

import numpy as np
import pytest

from glocdiff_ros.benchmark.episode import EvalConfig, run_episode
from glocdiff_ros.benchmark.methods import METHODS, make_method
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.world import Episode, World

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]


def _corridor():
    """A 7 m x 3 m room, nothing in it the floor plan lacks: a 4 m drive that needs the whole loop."""
    w, h, t = 7.0, 3.0, 0.1
    walls = [(0, 0, w, t), (0, h - t, w, h), (0, 0, t, h), (w - t, 0, w, h)]
    world = World.from_walls(walls, w, h)
    world.episodes = [Episode(start=(1.0, 1.5, 0.0), goal=(5.0, 1.5), geodesic=4.0, euclidean=4.0,
                              floorplan_length=4.0, blocked=False)]
    world.name = "corridor"
    return world


@pytest.mark.timeout(400)
def test_the_graph_and_the_fast_evaluator_agree_on_a_short_episode(tmp_path):
    from glocdiff_ros.benchmark.graph import GraphSceneRunner

    world = _corridor()
    cfg = EvalConfig.from_params(max_time=40.0)
    fast = run_episode(world, world.episodes[0], make_method("glocdiff", world, cfg, str(ROOT / "models"), "runs"),
                       AgvSim(world), cfg, rng=np.random.default_rng(0))
    folder = world.save(tmp_path / "world")
    graph = GraphSceneRunner(real_time_factor=1.0, overrides={"sim_agv_node": {"pace_pose_lag": 0.2}}).episode(world, folder, 0, METHODS["glocdiff"],
                                                           str(ROOT / "models"), "runs", cfg)
    for r in (fast, graph):
        assert r.success and r.collisions == 0, r
        assert 3.6 < r.path_length < 4.6 and r.final_distance <= cfg.goal_tolerance + 0.05   # 4 m less tau_d
    assert graph.outcome == "NONE" and graph.latency_ms > 0
    assert abs(graph.path_length - fast.path_length) < 0.3
    # the graph's drive takes longer only by what its predictions cost (on this CPU, in real time)
    assert fast.time <= graph.time + 1.0 and math.isfinite(graph.time)
