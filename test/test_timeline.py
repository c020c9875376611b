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
