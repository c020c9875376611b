"""rosbag2-layout MCAP bags: readable by rosbags, robust to truncation and corruption."""
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Image

from glocdiff_ros.bag import BagError, BagReader, BagWriter, message_definition
from glocdiff_ros.ros.conversions import image_to_msg, msg_to_image, sec_to_stamp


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


@pytest.mark.ros
def test_record_then_play_a_simulated_robot(ros_graph, tmp_path, helper):
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import LaserScan

    from glocdiff_ros.sim.world import WorldConfig, generate_world

    folder = generate_world(3, WorldConfig(size=(8.0, 9.0))).save(tmp_path / "world")
    ros_graph.start("sim_agv_node", executable="sim_agv_node",
                    parameters={"world_dir": str(folder), "real_time_factor": 1.0})
    bag = tmp_path / "bag"
    rec = ros_graph.start("bag_record", command=[sys.executable, "-m", "glocdiff_ros", "bag", "record", str(bag),
                                                 "/scan", "/camera/image_raw", "--duration", "3"], wait=False)
    assert rec.wait(60) == 0, ros_graph.output("bag_record")
    ros_graph.stop("sim_agv_node")
    scans = [m for m in BagReader(bag).messages(["/scan"])]
    images = [m for m in BagReader(bag).messages(["/camera/image_raw"])]
    assert 20 <= len(scans) <= 40 and 20 <= len(images) <= 40         # 10 Hz for ~3 s
    got = ros_graph.collect(LaserScan, "/scan_replay")
    clock = ros_graph.collect(Clock, "/clock")
    play = ros_graph.start("bag_play", command=[sys.executable, "-m", "glocdiff_ros", "bag", "play", str(bag),
                                                "--remap", "/scan:=/scan_replay", "--clock", "--rate", "2",
                                                "--wait-subscribers", "10"], wait=False)
    assert play.wait(60) == 0, ros_graph.output("bag_play")
    time.sleep(0.5)
    assert len(got) == len(scans)
    assert list(got[5].ranges) == list(deserialize_message(scans[5].data, LaserScan).ranges)
    assert clock and clock[-1].clock.sec * 1e9 + clock[-1].clock.nanosec <= images[-1].log_time_ns + 1e9


def test_recorder_stopped_by_sigterm_leaves_a_readable_bag(tmp_path):
    from glocdiff_ros.tools.bringup import DomainLease, child_env

    lease = DomainLease()
    env = child_env(lease.domain_id)
    pub = subprocess.Popen([sys.executable, "-c", (
        "import rclpy, time\nfrom std_msgs.msg import String\nrclpy.init(); n = rclpy.create_node('p')\n"
        "pub = n.create_publisher(String, '/chatter', 10)\n"
        "while True:\n    pub.publish(String(data='hello')); time.sleep(0.02)\n")], env=env)
    rec = subprocess.Popen([sys.executable, "-m", "glocdiff_ros", "bag", "record", str(tmp_path / "b"), "/chatter"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (tmp_path / "b" / "b_0.mcap").exists():
            time.sleep(0.1)
        time.sleep(2.0)
        rec.terminate()
        out, _ = rec.communicate(timeout=30)
    finally:
        pub.kill()
        lease.release()
    assert rec.returncode == 0 and "Traceback" not in out
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "b") as reader:
        assert reader.message_count > 20


@pytest.mark.ros
def test_play_as_fast_as_it_goes_loses_nothing_on_a_reliable_topic(ros_graph, tmp_path):
    # 600 images in 0.6 s of bag time, played at 100x: a reliable writer that never waits for
    # acknowledgements overwrites its history (measured: 59% lost at --rate 1000)
    folder = tmp_path / "fast"
    w = BagWriter(folder)
    w.add_topic("/camera/image_raw", "sensor_msgs/msg/Image")
    for i, msg in _images(600):
        w.write("/camera/image_raw", serialize_message(msg), 1_000_000_000 + i * 1_000_000)
    w.close()
    got = ros_graph.collect(Image, "/camera/image_raw", qos=1000)
    play = ros_graph.start("bag_play", command=[sys.executable, "-m", "glocdiff_ros", "bag", "play", str(folder),
                                                "--rate", "100", "--wait-subscribers", "10"], wait=False)
    assert play.wait(60) == 0, ros_graph.output("bag_play")
    deadline = time.monotonic() + 10
    while len(got) < 600 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert len(got) == 600
    assert [m.header.stamp.nanosec for m in got[:3]] == [0, 100_000_000, 200_000_000]
