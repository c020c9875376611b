"""KISS-ICP odometry started from the wheels' increment (a wedged robot's sudden turn)."""
import math

import pytest

from glocdiff_ros.core.odometry import ScanOdometry, WheelPrior, sensor_increment
from worlds import room_scan as scan


def turn_after_standing(prior: bool, turn=0.8):
    od = ScanOdometry()
    still = (0.0, 0.0, 0.0)
    for _ in range(5):
        od.register(scan(still))
    now = (0.3, 0.1, turn)
    return od.register(scan(now), sensor_increment(still, now) if prior else None)


def test_the_wheels_increment_keeps_a_sudden_turn_that_icp_alone_loses():
    x, y, yaw = turn_after_standing(prior=True)
    assert abs(yaw - 0.8) < 0.02 and math.hypot(x - 0.3, y - 0.1) < 0.02
    # KISS-ICP's own guess (the last increment: standing still) settles 0.8 rad short of it
    assert abs(turn_after_standing(prior=False)[2] - 0.8) > 0.3


def test_sensor_increment_moves_with_the_sensors_place_on_the_base():
    # the base turns a quarter on the spot: a sensor 0.2 m ahead of it swings along an arc
    dx, dy, dyaw = sensor_increment((1.0, 2.0, 0.5), (1.0, 2.0, 0.5 + math.pi / 2), (0.2, 0.0))
    assert dyaw == pytest.approx(math.pi / 2)
    assert (dx, dy) == pytest.approx((-0.2, 0.2))
    assert sensor_increment((1.0, 2.0, 0.5), (1.0, 2.0, 0.5 + math.pi / 2)) == pytest.approx((0.0, 0.0, math.pi / 2))


def test_a_non_finite_prior_is_named():
    od = ScanOdometry()
    od.register(scan((0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="prior must be finite"):
        od.register(scan((0.0, 0.0, 0.0)), (float("nan"), 0.0, 0.0))


def test_the_wheel_prior_pairs_scans_and_gives_none_for_a_stale_wheel():
    prior = WheelPrior(sensor_xy=(0.2, 0.0), timeout=0.2)
    assert prior.at_scan(0.0) == (None, True) and not prior.heard      # no wheel odometry yet
    assert not prior.wheel(0.0, (float("nan"), 0.0, 0.0)) and not prior.heard
    assert prior.wheel(0.0, (1.0, 2.0, 0.5)) and prior.heard
    assert prior.at_scan(0.05) == (None, False)               # the first pair: nothing to take the increment from
    prior.wheel(0.1, (1.0, 2.0, 0.5 + math.pi / 2))
    guess, silent = prior.at_scan(0.12)
    assert not silent
    assert guess == pytest.approx(sensor_increment((1.0, 2.0, 0.5), (1.0, 2.0, 0.5 + math.pi / 2), (0.2, 0.0)))
    assert not prior.wheel(0.2, (float("nan"), 0.0, 0.0))     # refused: the last good pose stays
    assert prior.at_scan(0.5) == (None, True) and prior.heard   # the last wheel pose is 0.4 s old: silent
    prior.wheel(0.6, (1.0, 2.0, 0.0))
    assert prior.at_scan(0.6) == (None, False)                # the pairing starts again
