"""SR and SPL as the paper defines them, on hand-computed episodes."""
import math

import pytest

from glocdiff_ros.sim.evaluate import EpisodeResult, summarise


def ep(success, path, collisions, geodesic=10.0, blocked=True):
    return EpisodeResult(success, path, collisions, 30.0, geodesic, 0.1 if success else 3.0, blocked)


def test_spl_edge_cases():
    assert ep(True, 10.0, 0).spl_at(math.inf) == 1.0
    assert ep(True, 20.0, 0).spl_at(math.inf) == 0.5
    assert ep(True, 9.8, 0).spl_at(math.inf) == 1.0     # stopping within tau_d short of the goal: capped at 1
    assert ep(False, 10.0, 0).spl_at(math.inf) == 0.0


def test_tau_c_cuts_at_the_exact_collision_count():
    assert ep(True, 10.0, 9).success_at(10)
    assert not ep(True, 10.0, 10).success_at(10)        # fewer than tau_c collisions, not at most
    assert ep(True, 10.0, 10).success_at(30) and ep(True, 10.0, 10).spl_at(10) == 0.0


def test_summary_rows():
    s = summarise([ep(True, 10.0, 0), ep(True, 20.0, 12), ep(False, 5.0, 3, blocked=False), ep(True, 12.5, 40)])
    assert s["SR@10"] == 25.0 and s["SR@30"] == 50.0 and s["SR@50"] == 75.0 and s["SR@inf"] == 75.0
    assert s["SPL@inf"] == pytest.approx(100 * (1.0 + 0.5 + 0.0 + 0.8) / 4)
    assert s["blocked_share"] == 0.75 and s["collisions"] == pytest.approx(55 / 4)
