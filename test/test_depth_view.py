"""glocdiff bag depth-view on a recorded stream: frames, predicted depth, chosen waypoints."""
import cv2
from geometry_msgs.msg import Point
from rclpy.serialization import serialize_message

from glocdiff_msgs.msg import WaypointPlan
from glocdiff_ros.bag import BagWriter
from glocdiff_ros.ros.conversions import image_to_msg, sec_to_stamp
from glocdiff_ros.sim.agv import AgvSim, SimConfig
from glocdiff_ros.sim.world import WorldConfig, generate_world
from glocdiff_ros.tools.depth_view import main


def _bag(folder, frames=4, plans=True):
    world = generate_world(900003, WorldConfig(size=(8.0, 10.0), episodes=1))
    sim = AgvSim(world, SimConfig())
    w = BagWriter(folder)
    w.add_topic("/glocdiff/image", "sensor_msgs/msg/Image")
    w.add_topic("/glocdiff/waypoints", "glocdiff_msgs/msg/WaypointPlan")
    for i in range(frames):
        sim.run(0.2, 0.3, 0.2)
        rgb, _ = sim.render()
        stamp = sec_to_stamp(1.0 + i * 0.2)
        w.write("/glocdiff/image", serialize_message(image_to_msg(rgb, "rgb8", stamp, "camera_link")),
                1_000_000_000 + i * 200_000_000)
        if plans:
            plan = WaypointPlan()
            plan.header.stamp, plan.header.frame_id = stamp, "base_link"
            pts = [Point(x=0.3 + 0.045 * j, y=0.01 * j, z=0.0) for j in range(32)]
            plan.waypoints = pts
            plan.samples = pts + [Point(x=p.x, y=-p.y, z=0.0) for p in pts]
            plan.num_samples, plan.horizon, plan.chosen_index = 2, 32, 0
            w.write("/glocdiff/waypoints", serialize_message(plan), 1_000_000_000 + i * 200_000_000 + 1000)
    w.close()
    sim.close()
    return folder


def test_depth_view_draws_frames_depth_and_the_chosen_waypoints(tmp_path):
    bag = _bag(tmp_path / "run")
    assert main([str(bag), "--frames", "3"]) == 0
    img = cv2.imread(str(bag / "depth_view.png"))
    assert img.shape[1] == 96 * 3 * 2 + 4 and img.shape[0] == 20 + 3 * (18 + 96 * 3)
    frame = img[20 + 18:20 + 18 + 288, :288].astype(int)
    orange = (frame[..., 2] > 200) & (frame[..., 1] > 150) & (frame[..., 1] < 230) & (frame[..., 0] < 60)
    assert orange[144:].sum() > 50                     # the chosen waypoints, on the floor below the horizon
    depth = img[20 + 18:20 + 18 + 288, 292:]
    assert depth.std() > 5                             # a depth image, not a flat fill


def test_depth_view_names_a_missing_topic(tmp_path, capsys):
    bag = _bag(tmp_path / "run", frames=1, plans=False)
    assert main([str(bag), "--image-topic", "/camera/image_raw"]) == 2
    assert "/camera/image_raw" in capsys.readouterr().err
