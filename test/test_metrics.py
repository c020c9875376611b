"""SR and SPL as the paper defines them, on hand-computed episodes."""
import math

import pytest

from glocdiff_ros.benchmark.episode import EpisodeResult
from glocdiff_ros.benchmark.metrics import paired_comparison, summarise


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


def test_paired_comparison_on_hand_computed_episodes():
    """a reaches 3 of 4 goals (one with 12 collisions), b 2 of 4 on the same episodes; an
    episode only a ran is not paired."""
    a = {(0, 0): ep(True, 10.0, 0), (0, 1): ep(True, 20.0, 12), (1, 0): ep(False, 5.0, 3), (1, 1): ep(True, 10.0, 1),
         (2, 0): ep(True, 10.0, 0)}
    b = {(0, 0): ep(True, 12.5, 0), (0, 1): ep(False, 9.0, 2), (1, 0): ep(False, 5.0, 0), (1, 1): ep(True, 10.0, 0)}
    by_tau = {d["tau_c"]: d for d in paired_comparison(a, b)}
    assert set(by_tau) == {"10", "30", "50", "inf"}
    ten, inf = by_tau["10"], by_tau["inf"]
    assert ten["episodes"] == 4 and ten["scenes"] == 2
    assert ten["SR"] == 0.0 and ten["a_only"] == 0 and ten["b_only"] == 0   # a's 12-collision success is cut
    assert inf["SR"] == 25.0 and inf["a_only"] == 1 and inf["b_only"] == 0
    assert ten["SPL"] == pytest.approx(100 * (1.0 - 0.8) / 4)
    assert inf["SPL"] == pytest.approx(100 * (1.0 - 0.8 + 0.5) / 4)
    # resampling whole scenes: scene 0 gives +50 SR points at inf, scene 1 gives 0
    assert inf["SR_low"] == pytest.approx(0.0) and inf["SR_high"] == pytest.approx(50.0)
    assert inf["SR_low"] <= inf["SR"] <= inf["SR_high"]


def test_paired_comparison_of_a_method_with_itself_is_zero_and_needs_shared_episodes():
    a = {(s, i): ep(i % 2 == 0, 10.0 + s, i) for s in range(5) for i in range(4)}
    for d in paired_comparison(a, dict(a)):
        assert d["SR"] == d["SR_low"] == d["SR_high"] == 0.0 and d["a_only"] == d["b_only"] == 0
    with pytest.raises(ValueError, match="share no"):
        paired_comparison({(0, 0): ep(True, 10.0, 0)}, {(1, 0): ep(True, 10.0, 0)})


def test_paired_collisions_difference_and_its_interval():
    from glocdiff_ros.benchmark.metrics import paired_collisions

    a = {(s, e): ep(True, 10.0, 2) for s in range(4) for e in range(2)}
    b = {(s, e): ep(True, 10.0, 5 if s < 2 else 3) for s in range(4) for e in range(2)}
    diff, low, high = paired_collisions(a, b)
    assert diff == pytest.approx(-2.0)                      # (-3 - 3 - 1 - 1) / 4 scenes
    assert -3.0 <= low <= diff <= high <= -1.0              # scene means are -3 or -1
    assert paired_collisions(a, a) == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="share no"):
        paired_collisions(a, {(9, 0): ep(True, 10.0, 0)})
