"""Message conversions the nodes share (no cv_bridge on the registries)."""
import numpy as np
import pytest

from glocdiff_ros.ros.conversions import image_to_msg, msg_to_image, sec_to_stamp, stamp_to_sec


@pytest.mark.parametrize("t", [0.0, 12.9999999999, 1.5, 1e6 + 0.25, 7.0 - 1e-10])
def test_stamps_round_trip_without_losing_a_second(t):
    s = sec_to_stamp(t)
    assert 0 <= s.nanosec < 1_000_000_000
    assert stamp_to_sec(s) == pytest.approx(t, abs=1e-9)


def test_images_round_trip_and_bad_images_are_named():
    rgb = np.random.default_rng(0).integers(0, 255, (5, 7, 3), dtype=np.uint8)
    msg = image_to_msg(rgb, "rgb8", sec_to_stamp(1.0), "camera_link")
    assert np.array_equal(msg_to_image(msg, "rgb8"), rgb)
    bgr = image_to_msg(rgb[..., ::-1], "bgr8", sec_to_stamp(1.0), "c")
    assert np.array_equal(msg_to_image(bgr), rgb)
    depth = np.linspace(0, 5, 35, dtype=np.float32).reshape(5, 7)
    assert np.array_equal(msg_to_image(image_to_msg(depth, "32FC1", sec_to_stamp(0), "c")), depth)
    with pytest.raises(ValueError, match="expected rgb8"):
        msg_to_image(image_to_msg(depth, "32FC1", sec_to_stamp(0), "c"), "rgb8")
    msg.data = msg.data[:-10]
    with pytest.raises(ValueError, match="do not hold it"):
        msg_to_image(msg)
    msg.encoding = "yuv422"
    with pytest.raises(ValueError, match="unsupported image encoding 'yuv422'"):
        msg_to_image(msg)


def test_pose_covariance_puts_x_y_yaw_where_ros_reads_them():
    from glocdiff_ros.ros.conversions import covariance_from_msg, covariance_to_msg

    cov = [[0.04, 0.01, 0.002], [0.01, 0.09, 0.003], [0.002, 0.003, 0.25]]
    msg = covariance_to_msg(cov)
    assert (msg[0], msg[7], msg[35], msg[1], msg[6], msg[5], msg[30], msg[11]) == (0.04, 0.09, 0.25, 0.01, 0.01,
                                                                                   0.002, 0.002, 0.003)
    assert sum(v != 0 for v in msg) == 9
    assert covariance_from_msg(msg) == cov
