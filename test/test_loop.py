"""The navigation loop's decisions (core.loop), each written once for the nodes, the
benchmark and bag eval, and the replay of a recorded plan (core.replay)."""
import math
from pathlib import Path

import numpy as np
import pytest

from glocdiff_ros.core.geometry import agent_to_world, reexpress
from glocdiff_ros.core.loop import (REACHED, TIMEOUT, TOO_MANY_COLLISIONS, ContextSchedule, RecoveryConfig,
                                    Recovery, episode_end, plan_in_base_frame)
from glocdiff_ros.core.timeline import PoseHistory

ROOT = Path(__file__).resolve().parents[1]


def test_context_frames_are_taken_by_stamp_at_the_frame_spacing():
    s = ContextSchedule(0.2)
    stamps = [round(0.1 * k, 3) for k in range(10)]                  # a 10 Hz camera
    taken = [t for t in stamps if s.admit(t)]
    assert taken == [0.0, 0.2, 0.4, 0.6, 0.8]
    assert not s.admit(0.95) and s.admit(0.9995)                     # stamps within 1 ms are the same instant
    assert s.predict_on([1.05]) and not s.predict_on([1.05, 1.2])    # behind: only the newest context frame


def test_a_new_drive_restarts_the_context_and_the_same_drive_keeps_it():
    s = ContextSchedule(0.2)
    assert s.begin(("goal", 1)) and s.admit(10.0)
    assert not s.begin(("goal", 1)) and not s.admit(10.1)            # the same drive: spacing from 10.0
    assert s.begin(("goal", 2)) and s.admit(10.1)                    # a new goal: this frame starts afresh
    with pytest.raises(ValueError, match="frame_spacing"):
        ContextSchedule(float("nan"))


def test_a_frame_stamped_far_in_the_future_does_not_stop_the_context_for_the_rest_of_the_drive():
    s = ContextSchedule(0.2)
    assert s.admit(100.0) and s.admit(2 ** 31 - 1.0)                 # one bad stamp is taken
    assert s.admit(100.3) and not s.admit(100.4) and s.admit(100.5)  # time went back: spacing from 100.3
    assert not s.admit(99.9)                                          # out of order by less than a second: dropped


def test_the_recovery_turns_until_its_angle_or_its_timeout():
    turn = Recovery(RecoveryConfig(angle=math.pi / 4, timeout=3.0, angular_speed=1.0))
    d = turn.start(bearing=0.3, pose=(1.0, 2.0, 0.5), t=10.0)        # touched on the left: turn right
    assert d == -1.0 and turn.active and not turn.backing
    assert Recovery.command(d, turn.config) == (0.0, -1.0)
    assert turn.update((1.0, 2.0, 0.5 - 0.4), 10.4)                   # 0.4 rad: on
    assert not turn.update((1.0, 2.0, 0.5 - 0.79), 10.8) and not turn.active   # 45 degrees: done
    turn.start(bearing=0.3, pose=(1.0, 2.02, 0.5), t=20.0)           # touched again where it turned: wedged
    assert turn.direction == -1.0 and not turn.backing and turn.backups == 0   # backing out is off
    assert turn.update((1.0, 2.02, 0.5), 22.9) and not turn.update((1.0, 2.02, 0.5), 23.1)   # the timeout ends it


def test_a_wedged_robot_backs_out_before_it_turns():
    cfg = RecoveryConfig(angle=math.pi / 4, timeout=3.0, backup_distance=0.3, backup_speed=0.15)
    rec = Recovery(cfg)
    rec.start(bearing=0.0, pose=(1.0, 2.0, 0.0), t=0.0)              # a first collision: only a turn
    assert not rec.backing and not rec.update((1.0, 2.0, 0.8), 1.0)
    rec.start(bearing=0.0, pose=(1.03, 2.0, 0.8), t=2.0)             # touched again on the spot: wedged
    assert rec.backing and rec.backups == 1
    assert Recovery.command(rec.direction, cfg, rec.backing) == (-0.15, 0.0)
    assert rec.update((0.9, 2.0, 0.8), 3.0) and rec.backing          # 0.13 m back: on
    assert rec.update((0.7, 2.0, 0.8), 4.0) and not rec.backing      # 0.33 m back: now the turn
    assert rec.update((0.7, 2.0, 1.0), 4.5)
    assert not rec.update((0.7, 2.0, 0.8 + math.pi / 4 + 0.01), 5.0) and not rec.active
    rec.start(bearing=0.0, pose=(5.0, 5.0, 0.0), t=10.0)             # far from the last: not wedged
    assert not rec.backing
    rec.start(bearing=0.0, pose=(5.0, 5.0, 0.0), t=20.0)             # wedged, and the way back is blocked:
    assert rec.backing and rec.update((5.0, 5.0, 0.0), 22.9)
    assert rec.update((5.0, 5.0, 0.0), 23.1) and not rec.backing     # the timeout turns it anyway
    with pytest.raises(ValueError, match="backup_speed"):
        Recovery(RecoveryConfig(backup_distance=0.3, backup_speed=0.0))


def test_a_plan_is_followed_in_the_current_base_frame_until_it_is_stale():
    odom = PoseHistory(horizon=5.0)
    for k in range(11):                                               # driving +x at 1 m/s, 10 Hz
        odom.add(0.1 * k, (0.1 * k, 0.0, 0.0))
    plan = np.array([[1.0, 0.0], [2.0, 0.0]])                         # made at t = 0.5 (x = 0.5)
    wp, why = plan_in_base_frame(plan, 0.5, 1.0, odom, waypoint_timeout=0.6)
    assert why == "" and np.allclose(wp, [[0.5, 0.0], [1.5, 0.0]])    # the robot moved 0.5 m since
    assert np.allclose(wp, reexpress(plan, (0.5, 0.0, 0.0), (1.0, 0.0, 0.0)))
    wp, why = plan_in_base_frame(plan, 0.3, 1.0, odom, waypoint_timeout=0.6)
    assert wp is None and "0.70 s old" in why
    wp, why = plan_in_base_frame(plan, 0.5, 1.0, PoseHistory(), waypoint_timeout=0.6)
    assert wp is None and why == "no odometry yet"


def test_reexpress_is_the_motion_between_two_poses():
    pts = np.array([[1.0, 0.0]])
    then, now = (0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2)             # turned left in place
    assert np.allclose(reexpress(pts, then, now), [[0.0, -1.0]])
    assert np.allclose(agent_to_world(reexpress(pts, then, now), now), agent_to_world(pts, then))


def test_an_episode_ends_at_the_goal_the_time_limit_or_too_many_collisions():
    assert episode_end(0.2, 50.0, 3, 0.25, 120.0) == REACHED
    assert episode_end(0.2, 130.0, 99, 0.25, 120.0, 10) == REACHED    # reaching wins
    assert episode_end(1.0, 120.5, 0, 0.25, 120.0) == TIMEOUT
    assert episode_end(1.0, 10.0, 10, 0.25, 120.0, 10) == TOO_MANY_COLLISIONS
    assert episode_end(1.0, 10.0, 10, 0.25, 120.0, 0) is None         # 0: no limit


def test_a_recorded_plan_is_remade_to_the_bit_from_its_stamped_inputs():
    """What policy_node does live (push frames as they come, step with the newest pose and the
    guidance re-expressed into it) and what a replay does from the recorded stamps give the
    same samples."""
    from glocdiff_ros.core.policy import Policy, PolicyConfig, stamp_seed
    from glocdiff_ros.core.replay import InputStore, PlanRecord, remake_plan, resolve
    from glocdiff_ros.core.timeline import newest_inputs
    from worlds import three_rooms

    cfg = PolicyConfig(model_path=str(ROOT / "models" / "glocdiff.safetensors"),
                       depth_path=str(ROOT / "models" / "depth_rgb.safetensors"), threads=1, jit=False)
    live, again = Policy.load(cfg), Policy.load(cfg)
    for p in (live, again):
        p.set_floorplan(three_rooms(), key="plan")
    rng = np.random.default_rng(0)
    store, poses, guidances = InputStore(), PoseHistory(), []
    schedule = ContextSchedule(0.2)
    goal = (4.5, -0.5)
    made = []
    for k in range(45):                                               # poses at 50 Hz, frames at 10 Hz
        stamp = (100, 20_000_000 * k)
        t = 100 + 0.02 * k
        pose = (0.5 + 0.3 * (t - 100), 0.1 * (t - 100), 0.05 * (t - 100))
        poses.add(t, pose)
        store.add_pose(stamp, pose)
        if k % 10 == 3:                                                # guidance at 5 Hz, stamped with its pose
            g = rng.normal(size=(32, 2))
            guidances.append((t, g))
            store.add_guidance(stamp, g)
        if k % 5 == 0:
            rgb = rng.integers(0, 255, (96, 96, 3), dtype=np.uint8)
            store.add_image(stamp, rgb)
            if schedule.admit(t):
                live.push_frame(rgb, stamp=stamp)
                p, g, why, used = newest_inputs(t, poses, guidances, 0.5, 1.0)
                if why:                                                # no guidance yet: hold
                    assert k == 0 and "no path guidance" in why
                    continue
                out = live.step(p, goal, g, seed=stamp_seed(0, *stamp))
                key = {round(100 + 0.02 * j, 6): (100, 20_000_000 * j) for j in range(k + 1)}
                made.append((PlanRecord(stamp, tuple(live.context_stamps), key[round(used[0], 6)],
                                        key[round(used[1], 6)], goal), out.samples.copy()))
    assert len(made) == 4 and all(rec.guidance_stamp != rec.pose_stamp for rec, _ in made)
    for rec, samples in reversed(made):                               # any order
        out = remake_plan(again, rec, resolve(rec, store), seed=0)
        assert np.array_equal(out.samples, samples)
    lacking = PlanRecord((999, 0), ((999, 0),), (999, 0), (999, 0), goal)
    with pytest.raises(KeyError, match="image 999.000"):
        resolve(lacking, store)
