"""A LaserScan whose geometry no sensor has is refused by name before KISS-ICP sees it."""
import math

import numpy as np
import pytest

from glocdiff_ros.core.odometry import scan_geometry_error, scan_to_points

REAL = dict(n=360, angle_min=-math.pi, angle_increment=2 * math.pi / 360, range_min=0.1, range_max=12.0)


def test_a_real_scans_geometry_passes():
    assert scan_geometry_error(**REAL) == ""
    assert scan_geometry_error(**dict(REAL, n=1, angle_increment=0.0)) == ""     # one beam needs no spacing


@pytest.mark.parametrize("change, named", [
    (dict(angle_increment=float("nan")), "non-finite angle_increment"),
    (dict(range_max=float("inf")), "non-finite range_max"),
    (dict(angle_min=-1e9), "beyond one turn"),
    (dict(angle_increment=1e9), "beyond one turn"),
    (dict(angle_increment=0.0), "angle_increment 0"),
    (dict(range_min=5.0, range_max=1.0), "range window"),
    (dict(range_min=-1e9), "range window"),
])
def test_an_impossible_geometry_is_named(change, named):
    assert named in scan_geometry_error(**dict(REAL, **change))


def test_points_are_finite_even_from_an_overflowing_angle():
    ranges = np.full(360, 2.0)
    pts = scan_to_points(ranges, 1e308, 1e308, 0.1, 12.0)               # the angles overflow to inf
    assert pts.shape[1] == 3 and np.isfinite(pts).all()
    pts = scan_to_points(ranges, REAL["angle_min"], REAL["angle_increment"], 0.1, 12.0)
    assert len(pts) == 360 and np.allclose(np.hypot(pts[:, 0], pts[:, 1]), 2.0)
