"""The floor-plan localizer: a scan matched to the plan's walls returns the pose it was taken
at, shrugs off furniture the plan lacks, and says when the walls cannot pin a direction."""
import math

import numpy as np
import pytest

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.floorplan import FloorPlan
from glocdiff_ros.core.floorplan_localizer import (FloorPlanLocalizer, LikelihoodField, match_scan, raycast,
                                                   scan_points)
from worlds import three_rooms

TRUE = (0.8, 0.3, 0.4)          # in the first room of three_rooms


def _error(pose, truth=TRUE):
    return math.hypot(pose[0] - truth[0], pose[1] - truth[1]), abs(math.remainder(pose[2] - truth[2], 2 * math.pi))


def _scan(plan, pose, furniture=0.0, seed=0):
    ranges = raycast(plan, pose, 360, step=0.005)
    if furniture:
        rng = np.random.default_rng(seed)
        hit = rng.random(len(ranges)) < furniture
        start = rng.integers(0, 360)                 # furniture is in a few places, not scattered
        hit = np.zeros(360, bool)
        for k in range(3):                           # three pieces, each a tenth of the view
            a = (start + 120 * k) % 360
            hit[np.arange(a, a + int(furniture * 120)) % 360] = True
        ranges = np.where(hit, np.minimum(ranges, 0.4 + 0.3 * rng.random(360)), ranges)
    return scan_points(ranges)


@pytest.mark.parametrize("offset", [(0.1, -0.08, 0.05), (-0.15, 0.1, -0.08), (0.0, 0.0, 0.0)])
def test_a_scan_returns_the_pose_it_was_taken_at(offset):
    plan = three_rooms()
    seed = (TRUE[0] + offset[0], TRUE[1] + offset[1], TRUE[2] + offset[2])
    result = match_scan(LikelihoodField(plan), _scan(plan, TRUE), seed)
    dist, yaw = _error(result.pose)
    assert dist < 0.05 and yaw < math.radians(2), (result.pose, dist, math.degrees(yaw))
    assert result.inlier_share > 0.9


def test_furniture_the_plan_lacks_moves_it_less_than_ten_centimetres():
    plan = three_rooms()
    for seed in range(5):
        result = match_scan(LikelihoodField(plan), _scan(plan, TRUE, furniture=0.3, seed=seed),
                            (TRUE[0] + 0.08, TRUE[1] - 0.06, TRUE[2] + 0.04))
        dist, yaw = _error(result.pose)
        assert dist < 0.10 and yaw < math.radians(3), (seed, result.pose)
        assert 0.5 < result.inlier_share < 0.8       # the furniture's returns are the outliers


def test_a_corridor_leaves_the_covariance_long_along_it():
    occ = np.zeros((20, 400), bool)                  # 40 m x 2 m at 0.1 m, walls on both long sides
    occ[0, :] = occ[-1, :] = True
    plan = FloorPlan(np.where(occ, 100, 0).astype(np.int8), 0.1, (0.0, 0.0, 0.0))
    truth = (20.0, 1.0, 0.0)
    loc = FloorPlanLocalizer(plan)
    loc.set_pose((20.1, 1.1, 0.03), np.diag([0.2 ** 2, 0.2 ** 2, 0.05 ** 2]), odom=(0.0, 0.0, 0.0))
    loc.predict((0.0, 0.0, 0.0))
    result = loc.correct(_scan(plan, truth))
    cov = result.covariance
    assert abs(result.pose[1] - truth[1]) < 0.03      # across the corridor: pinned
    assert cov[0, 0] > 20 * cov[1, 1]                 # along it: as uncertain as before
    values, vectors = np.linalg.eigh(cov[:2, :2])
    assert abs(vectors[:, np.argmax(values)][0]) > 0.99   # the long axis is the corridor's


def test_odometry_drift_is_held_down_by_the_walls():
    plan = three_rooms()
    loc = FloorPlanLocalizer(plan)
    start = (0.6, 0.0, 0.0)
    loc.set_pose(start, odom=(0.0, 0.0, 0.0))
    rng = np.random.default_rng(1)
    truth, odom = start, (0.0, 0.0, 0.0)
    errors = []
    for k in range(60):                               # a slow loop in the first room; odometry drifts
        step = (0.02, 0.0, 0.04)
        truth = (truth[0] + step[0] * math.cos(truth[2]), truth[1] + step[0] * math.sin(truth[2]), truth[2] + step[2])
        drift = (step[0] * 1.05, 0.002, step[2] * 1.08 + 0.002 * rng.standard_normal())
        odom = (odom[0] + drift[0] * math.cos(odom[2]) - drift[1] * math.sin(odom[2]),
                odom[1] + drift[0] * math.sin(odom[2]) + drift[1] * math.cos(odom[2]), odom[2] + drift[2])
        loc.predict(odom)
        loc.correct(_scan(plan, truth))
        errors.append(_error(loc.pose, truth)[0])
    assert max(errors) < 0.05 and not loc.lost


def test_bad_input_is_named():
    plan = three_rooms()
    loc = FloorPlanLocalizer(plan)
    with pytest.raises(GlocDiffError, match="no initial pose"):
        loc.predict((0.0, 0.0, 0.0))
    with pytest.raises(GlocDiffError, match="initial pose must be finite"):
        loc.set_pose((float("nan"), 0.0, 0.0))
    loc.set_pose(TRUE)
    with pytest.raises(GlocDiffError, match="odometry must be finite"):
        loc.predict((0.0, float("inf"), 0.0))
    empty = FloorPlan(np.zeros((10, 10), np.int8), 0.1)
    with pytest.raises(GlocDiffError, match="no wall"):
        FloorPlanLocalizer(empty)


def test_a_scan_of_somewhere_else_is_a_poor_match_and_localization_is_lost_after_a_few():
    plan = three_rooms()
    loc = FloorPlanLocalizer(plan)
    loc.set_pose(TRUE, odom=(0.0, 0.0, 0.0))
    far = _scan(plan, (4.5, -1.5, 2.0))              # what the robot would see in the third room
    for _ in range(loc.config.lost_after):
        loc.predict((0.0, 0.0, 0.0))
        result = loc.correct(far)
    assert result.inlier_share < loc.config.min_inlier_share and loc.lost
    # lost: the covariance says so, wide enough that the navigator holds the goal
    from glocdiff_ros.core.localization import position_sigma
    from glocdiff_ros.core.settings import NavigatorConfig
    assert position_sigma(loc.covariance) >= loc.config.lost_sigma[0] > NavigatorConfig().max_pose_sigma
    loc.predict((0.0, 0.0, 0.0))
    assert not loc.correct(_scan(plan, TRUE)).inlier_share < loc.config.min_inlier_share   # found again
    assert not loc.lost and position_sigma(loc.covariance) < 0.1


def test_position_sigma_is_the_wider_axis_and_inf_when_not_finite():
    from glocdiff_ros.core.localization import position_sigma
    assert position_sigma([[0.04, 0, 0], [0, 0.01, 0], [0, 0, 1.0]]) == pytest.approx(0.2)
    rot = [[0.025, 0.015, 0], [0.015, 0.025, 0], [0, 0, 0]]          # 0.04 and 0.01 along the diagonals
    assert position_sigma(rot) == pytest.approx(0.2)
    assert position_sigma([[math.nan, 0, 0], [0, 0.01, 0], [0, 0, 0]]) == math.inf


def test_the_long_run_drives_goal_to_goal_and_plots_both_errors(tmp_path, capsys):
    import json

    import cv2

    from glocdiff_ros.tools.bench_localizer import long_run
    assert long_run(900001, 1.0, str(tmp_path / "run.png")) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["scans"] >= 600 and out["goals_tried"] >= 1 and not out["lost"]
    assert out["error_p95_m"] < 0.1 < out["odometry_error_max_m"]
    img = cv2.imread(str(tmp_path / "run.png"))
    assert img is not None and img.shape == (420, 900, 3)
