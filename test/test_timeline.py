"""PoseHistory: what policy_node and the controller look poses up in."""
import math

from glocdiff_ros.core.timeline import PoseHistory


def test_a_stamp_with_a_sample_gives_that_sample_bit_for_bit_whatever_came_before():
    a, b = PoseHistory(), PoseHistory()
    a.add(1.0, (0.1, 0.2, 0.3))
    b.add(0.98, (0.7, -0.4, 2.9))        # another neighbour (a message the other run lost)
    for h in (a, b):
        h.add(1.02, (0.123456789, 0.987654321, -1.2345))
    assert a.at(1.02) == b.at(1.02) == (0.123456789, 0.987654321, -1.2345)


def test_between_samples_it_interpolates_and_outside_it_says_none():
    h = PoseHistory()
    h.add(1.0, (0.0, 0.0, math.pi - 0.1))
    h.add(2.0, (1.0, 2.0, -math.pi + 0.1))   # across the +-pi seam
    x, y, yaw = h.at(1.5)
    assert (x, y) == (0.5, 1.0) and abs(abs(yaw) - math.pi) < 1e-9
    assert h.at(0.5) is None and h.at(2.5) is None


def test_time_going_backwards_starts_a_new_history():
    h = PoseHistory()
    h.add(10.0, (1.0, 1.0, 0.0))
    h.add(0.5, (2.0, 2.0, 0.0))           # a sim reset
    assert h.at(10.0) is None and h.latest == (0.5, (2.0, 2.0, 0.0))


def test_status_timeline_gives_the_epoch_and_goal_in_force_at_a_stamp():
    from glocdiff_ros.core.timeline import StatusTimeline

    s = StatusTimeline(always_navigating=False)
    assert s.epoch_at(1.0) is None
    s.add(1.0, False)
    s.add(2.0, True, (4.0, 1.0))
    s.add(2.05, True, (4.0, 1.0))          # a heartbeat: the same epoch
    s.add(3.0, False)                      # a recovery turn
    s.add(3.8, True, (4.0, 1.0))           # a new epoch, same goal
    assert s.latest_stamp == 3.8
    assert s.epoch_at(1.5) is None and s.epoch_at(3.5) is None
    assert s.epoch_at(2.0) == s.epoch_at(2.9) != s.epoch_at(3.8) is not None
    assert s.goal_at(2.5) == (4.0, 1.0) and s.goal_at(3.2) is None
    before = s.epoch_at(5.0)
    s.add(0.5, True, (1.0, 1.0))           # time went backwards (a sim reset): a new generation
    assert s.epoch_at(5.0) != before and s.goal_at(0.6) == (1.0, 1.0) and s.latest_stamp == 0.5
    assert StatusTimeline(always_navigating=True).epoch_at(0.0) == 0


def test_a_drive_spans_the_recovery_turns_of_one_goal():
    from glocdiff_ros.core.timeline import StatusTimeline

    s = StatusTimeline(always_navigating=False)
    s.add(1.0, True, (4.0, 1.0))
    s.add(2.0, False, recovering=True)      # a recovery turn
    s.add(2.8, True, (4.0, 1.0))
    s.add(3.0, False, recovering=True)      # another
    s.add(3.8, True, (4.0, 1.0))
    assert s.epoch_at(1.5) != s.epoch_at(3.9)
    assert s.drive_at(1.5) == s.drive_at(2.9) == s.drive_at(3.9) is not None
    assert s.drive_at(2.5) is None
    s.add(4.0, False, recovering=True)      # a recovery, then the goal ends (idle)
    s.add(4.3, False)
    s.add(5.0, True, (4.0, 1.0))            # the same goal sent again: a new drive
    assert s.drive_at(5.1) != s.drive_at(3.9)
    s.add(6.0, False, recovering=True)
    s.add(6.5, True, (1.0, 1.0))            # another goal after a turn: a new drive
    assert s.drive_at(6.6) != s.drive_at(5.1)


def test_a_live_step_takes_the_newest_pose_and_guidance_re_expressed_into_it():
    import numpy as np

    from glocdiff_ros.core.timeline import PoseHistory, newest_inputs

    poses = PoseHistory(horizon=10.0)
    ahead = np.array([[1.0, 0.0], [2.0, 0.0]])
    _, _, why, used = newest_inputs(0.0, poses, [], 0.5, 1.0)
    assert "no /localization/pose yet" in why and used is None
    for k in range(6):                                    # driving +x at 1 m/s, poses at 10 Hz up to 0.5 s
        poses.add(k * 0.1, (k * 0.1, 0.0, 0.0))
    _, _, why, _ = newest_inputs(0.5, poses, [], 0.5, 1.0)
    assert "no path guidance yet" in why
    guidances = [(0.2, ahead), (0.7, ahead)]              # the one at 0.7 s: its pose has not come yet
    pose, g, why, used = newest_inputs(0.5, poses, guidances, 0.5, 1.0)
    assert why == "" and used == (0.5, 0.2) and np.allclose(pose, (0.5, 0.0, 0.0))
    assert np.allclose(g, ahead - [0.3, 0.0])             # made 0.3 m back: re-expressed into the newest pose
    _, g, why, used = newest_inputs(0.5, poses, guidances, 0.5, 0.2)      # ... but too old for this image
    assert g is None and "older than the image" in why and used == (0.5, 0.2)
    _, _, why, _ = newest_inputs(1.2, poses, guidances, 0.5, 5.0)          # the image is 0.7 s past the pose
    assert "0.70 s away from the image" in why
    pose, g, why, used = newest_inputs(0.3, poses, guidances, 0.5, 5.0)    # an older image: still the newest pose
    assert why == "" and used == (0.5, 0.2)
