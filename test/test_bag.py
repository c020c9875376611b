"""rosbag2-layout MCAP bags: readable by rosbags, robust to truncation and corruption."""
import os
import shutil
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Image

from glocdiff_ros.bag import BagError, BagReader, BagWriter, message_definition
from glocdiff_ros.nodes.common import image_to_msg, msg_to_image, sec_to_stamp


def _images(n, seed=0):
    rng = np.random.default_rng(seed)
    for i in range(n):
        yield i, image_to_msg(rng.integers(0, 255, (96, 96, 3), dtype=np.uint8), "rgb8", sec_to_stamp(i * 0.1), "cam")


def write_bag(folder, n=50, chunk_size=64 * 1024):
    w = BagWriter(folder, chunk_size=chunk_size)
    w.add_topic("/camera/image_raw", "sensor_msgs/msg/Image")
    for i, msg in _images(n):
        w.write("/camera/image_raw", serialize_message(msg), 1_000_000_000 + i * 100_000_000)
    w.close()
    return folder


def test_bag_opens_with_rosbags_and_round_trips(tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    folder = write_bag(tmp_path / "run")
    assert (folder / "metadata.yaml").is_file() and (folder / "run_0.mcap").is_file()
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(folder) as reader:
        assert reader.message_count == 50
        conns = [c for c in reader.connections if c.topic == "/camera/image_raw"]
        assert conns and conns[0].msgtype == "sensor_msgs/msg/Image"
        first = next(reader.messages(connections=conns))
        img = store.deserialize_cdr(first[2], "sensor_msgs/msg/Image")
        assert (img.height, img.width, img.encoding) == (96, 96, "rgb8")
    ours = list(BagReader(folder).messages())
    assert len(ours) == 50
    back = msg_to_image(deserialize_message(ours[7].data, Image))
    assert np.array_equal(back, msg_to_image(dict(_images(8))[7]))


def test_message_definition_carries_dependencies():
    text = message_definition("glocdiff_msgs/msg/WaypointPlan")
    assert "geometry_msgs/Point[] waypoints" in text
    assert "MSG: std_msgs/Header" in text and "MSG: builtin_interfaces/Time" in text
    with pytest.raises(BagError, match="no message definition"):
        message_definition("nope_msgs/msg/Nothing")


def test_truncated_bag_reads_up_to_the_cut_with_a_warning(tmp_path):
    folder = write_bag(tmp_path / "run")
    mcap = folder / "run_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: int(len(data) * 0.6)])           # cut mid-chunk
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        reader = BagReader(folder)
        msgs = list(reader.messages())
    assert 5 < len(msgs) < 50
    assert reader.warnings and "truncated or damaged" in reader.warnings[0]


def test_corrupt_chunk_is_skipped_and_the_rest_is_read(tmp_path):
    folder = write_bag(tmp_path / "run")
    mcap = folder / "run_0.mcap"
    data = bytearray(mcap.read_bytes())
    mid = len(data) // 3
    data[mid:mid + 64] = bytes(64)                         # zero a stretch inside a chunk
    mcap.write_bytes(bytes(data))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        reader = BagReader(folder)
        msgs = list(reader.messages())
    assert 0 < len(msgs) < 50 and reader.warnings


def test_missing_bag_and_empty_folder_are_clear_errors(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        BagReader(tmp_path / "none")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="no .mcap file"):
        BagReader(tmp_path / "empty")
    write_bag(tmp_path / "full", n=2)
    with pytest.raises(BagError, match="not empty"):
        BagWriter(tmp_path / "full")


def test_bag_info_on_no_matching_topics_is_a_message_not_a_traceback(tmp_path):
    folder = write_bag(tmp_path / "run", n=3)
    out = subprocess.run([sys.executable, "-m", "glocdiff_ros", "bag", "play", str(folder), "--topics", "/nope"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no matching topics" in out.stderr and "Traceback" not in out.stderr
