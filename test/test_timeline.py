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


def test_policy_inputs_are_chosen_by_stamp_and_re_expressed():
    import math

    import numpy as np

    from glocdiff_ros.core.timeline import PoseHistory, policy_inputs_at

    poses = PoseHistory(horizon=10.0)
    for k in range(11):                                   # driving +x at 1 m/s, poses at 10 Hz
        poses.add(k * 0.1, (k * 0.1, 0.0, 0.0))
    ahead = np.array([[1.0, 0.0], [2.0, 0.0]])
    guidances = [(0.0, ahead), (0.5, ahead)]
    pose, g, why, used = policy_inputs_at(0.5, poses, guidances, 0.5, 1.0)
    assert why == "" and used == (0.5, 0.5) and np.allclose(pose, (0.5, 0.0, 0.0)) and np.allclose(g, ahead)
    pose, g, why, used = policy_inputs_at(0.3, poses, guidances, 0.5, 1.0)   # guidance made at 0.0, 0.3 m back
    assert why == "" and used == (0.3, 0.0) and np.allclose(g, ahead - [0.3, 0.0])
    _, g, why, used = policy_inputs_at(0.3, poses, guidances, 0.5, 0.2)      # ... but too old
    assert g is None and "older than the image" in why and used == (0.3, 0.0)
    _, _, why, used = policy_inputs_at(-0.5, poses, guidances, 2.0, 1.0)     # before any guidance
    assert "no path guidance at or before" in why and used is None
    _, _, why, _ = policy_inputs_at(3.0, poses, guidances, 0.5, 5.0)         # poses end at 1.0 s
    assert "no /localization/pose near" in why
    pose, _, why, used = policy_inputs_at(1.3, poses, guidances, 0.5, 5.0)   # the newest pose, 0.3 s off
    assert why == "" and used[0] == 1.0 and math.isclose(pose[0], 1.0)
