"""Transforms: world <-> pixel (paper eq. 1), world <-> agent (eq. 2), round trips."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from glocdiff_ros.core import geometry as g

coord = st.floats(-500, 500, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
res = st.floats(0.01, 1.0)


@settings(max_examples=200, deadline=None)
@given(x=coord, y=coord, r=res, ox=coord, oy=coord, oyaw=angle)
def test_world_pixel_round_trip(x, y, r, ox, oy, oyaw):
    px = g.world_to_pixel([x, y], r, (ox, oy, oyaw))
    back = g.pixel_to_world(px, r, (ox, oy, oyaw))
    assert np.allclose(back, [x, y], atol=1e-6)


@settings(max_examples=200, deadline=None)
@given(x=coord, y=coord, px=coord, py=coord, yaw=angle)
def test_world_agent_round_trip(x, y, px, py, yaw):
    a = g.world_to_agent([px, py], (x, y, yaw))
    assert np.allclose(g.agent_to_world(a, (x, y, yaw)), [px, py], atol=1e-6)
    assert math.isclose(np.hypot(*a), math.hypot(px - x, py - y), abs_tol=1e-6)


@settings(max_examples=100, deadline=None)
@given(c=st.integers(0, 999), rr=st.integers(0, 999), r=res, ox=coord, oy=coord)
def test_cell_centre_maps_back_to_its_cell(c, rr, r, ox, oy):
    w = g.cell_to_world([c, rr], r, (ox, oy, 0.0))
    assert list(g.world_to_cell(w, r, (ox, oy, 0.0))) == [c, rr]


def test_eq1_is_resolution_times_pixel_plus_offset():
    assert np.allclose(g.pixel_to_world([10, 20], 0.05, (1.0, -2.0, 0.0)), [1.5, -1.0])


def test_agent_frame_is_forward_x_left_y():
    pose = (2.0, 3.0, math.pi / 2)  # facing +y
    assert np.allclose(g.world_to_agent([2.0, 4.0], pose), [1.0, 0.0])   # ahead
    assert np.allclose(g.world_to_agent([1.0, 3.0], pose), [0.0, 1.0])   # to the left


@settings(max_examples=100, deadline=None)
@given(a=st.tuples(coord, coord, angle), b=st.tuples(coord, coord, angle))
def test_compose_with_inverse_is_identity(a, b):
    c = g.compose(g.compose(a, b), g.inverse(b))
    assert np.allclose(c[:2], a[:2], atol=1e-6)
    assert abs(g.wrap_angle(c[2] - a[2])) < 1e-6


@given(yaw=angle)
def test_quaternion_yaw_round_trip(yaw):
    assert abs(g.wrap_angle(g.yaw_from_quaternion(*g.quaternion_from_yaw(yaw)) - yaw)) < 1e-9


def test_the_recovery_turn_goes_away_from_the_side_that_touched():
    import math

    from glocdiff_ros.core.controller import recovery_turn_direction

    assert recovery_turn_direction(0.8) == -1.0       # touched on the left: turn right
    assert recovery_turn_direction(-2.5) == 1.0       # behind on the right: turn left
    assert recovery_turn_direction(0.0) == 1.0        # head-on: counter-clockwise
    assert recovery_turn_direction(math.pi) == 1.0
    assert recovery_turn_direction(math.nan) == 1.0   # a bumper that does not say where


def test_the_guided_recovery_turns_toward_the_plan_unless_it_leads_ahead():
    from glocdiff_ros.core.controller import guided_turn_direction

    assert guided_turn_direction(-2.0, 0.8) == -1.0   # plan behind on the right: right, whatever touched
    assert guided_turn_direction(1.0, 0.8) == 1.0
    assert guided_turn_direction(0.1, 0.8) == -1.0    # plan ahead: away from the touched side (left)
    assert guided_turn_direction(math.nan, -0.8) == 1.0


def test_a_wedged_robot_keeps_turning_the_same_way():
    import math

    from glocdiff_ros.core.controller import RecoveryTurns

    turns = RecoveryTurns(stuck_distance=0.1)
    assert turns.direction(0.8, (1.0, 1.0)) == -1.0   # left touched: right
    assert turns.direction(-0.8, (1.02, 1.0)) == -1.0  # right touched, but it has not moved: right again
    assert turns.direction(-0.8, (1.02, 1.01)) == -1.0
    assert turns.direction(-0.8, (1.5, 1.0)) == 1.0   # moved on: away from the right side
    assert turns.direction(0.8, (1.5, 1.0)) == 1.0    # wedged again: the same way as the last turn
    assert turns.direction(0.8, (math.nan, 1.0)) == -1.0   # no pose: never counted as stuck
    assert turns.direction(-0.8, (math.nan, 1.0)) == 1.0
    assert turns.direction(0.8, (1.5, 1.0)) == -1.0   # (after a pose again: away)
    assert turns.direction(-0.8, (1.5, 1.0)) == -1.0  # wedged: the same way
    turns.reset()
    assert turns.direction(-0.8, (1.5, 1.0)) == 1.0   # a new drive: away, whatever came before


def test_the_pd_controller_reaches_top_speed_on_a_straight():
    """kp_linear x look-ahead must reach max_linear (1.2 x 0.35 m topped at
    0.42 m/s: long episodes ran out of time); the expert data keeps the controller it was
    driven with."""
    import pytest

    from glocdiff_ros.core.controller import ControllerConfig, PDController
    from glocdiff_ros.sim.expert import ExpertConfig

    cfg = ControllerConfig()
    pd = PDController(cfg)
    straight = np.stack([np.arange(1, 33) * 0.045, np.zeros(32)], axis=1)   # the policy's 32 waypoints
    v = [pd.command(straight, 0.1)[0] for _ in range(20)]
    assert v[-1] == pytest.approx(cfg.max_linear)
    assert max(np.diff(v)) <= cfg.max_linear_accel * 0.1 + 1e-9              # acceleration-limited on the way
    assert ExpertConfig().expert_kp_linear == 1.2
