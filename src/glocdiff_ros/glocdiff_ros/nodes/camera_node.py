"""camera_node: camera frames -> /glocdiff/image at the model's size, stamps kept.

Sources: a V4L2 device or a video file through OpenCV (`device`, `video_path`), or an
existing image topic (`input_topic`, e.g. /camera/image_raw from the simulator or a
driver). At most `fps` frames a second, always the newest: frames it cannot keep up with
are dropped, never queued. A topic's frames go out as they arrive (no timer phase added to
the latency); a device or file is read on a timer at `fps`. With `depth_topic`, an aligned
depth camera's images go out on /glocdiff/image_depth, cropped and resized as the frames are
(nearest neighbour; 32FC1 metres, no return NaN), at their own stamps."""
from __future__ import annotations

import cv2
from sensor_msgs.msg import CameraInfo, Image

from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.image import fov_crop_box, prepare_depth, prepare_image
from glocdiff_ros.core.settings import CameraNodeConfig
from glocdiff_ros.ros.qos import LATEST
from glocdiff_ros.ros.conversions import image_to_msg, msg_to_image
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node



class CameraNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("camera_node", **node_args)

    def configure(self):
        c = declare_config(self, CameraNodeConfig)
        self.device, self.video_path, self.input_topic = str(c.device), str(c.video_path), str(c.input_topic)
        self.fps, self.width, self.height = float(c.fps), int(c.width), int(c.height)
        self.loop, self.frame_id = bool(c.loop), str(c.frame_id)
        self.model_fov = float(c.model_fov_deg)
        self.box = None                 # the crop from camera_info; None: centre crop
        self.info_problem = "waiting for camera_info" if c.camera_info_topic else ""
        if self.fps <= 0:
            raise GlocDiffError(f"camera_node: fps must be > 0, got {self.fps}")
        self.pub = self.create_publisher(Image, "/glocdiff/image", 5)
        self.diag = Diagnostics(self)
        self.published = self.dropped = 0
        self.capture = None
        if self.device or self.video_path:
            source = self.video_path or (int(self.device) if self.device.isdigit() else self.device)
            self.capture = cv2.VideoCapture(source)
            if not self.capture.isOpened():
                what = f"video file {self.video_path}" if self.video_path else f"camera device {self.device}"
                raise GlocDiffError(f"camera_node: cannot open {what}")
            self.get_logger().info(f"reading {self.video_path or 'device ' + self.device} at {self.fps} Hz")
            self.create_timer(1.0 / self.fps, self._tick)
        else:
            self.create_subscription(Image, self.input_topic, self._on_image, LATEST)
            self.get_logger().info(f"resizing {self.input_topic} to {self.width}x{self.height} at {self.fps} Hz")
        self._last_stamp = None
        self.depth_scale, self._last_depth_stamp = float(c.depth_scale), None
        if c.depth_topic:
            self.depth_pub = self.create_publisher(Image, "/glocdiff/image_depth", 5)
            self.create_subscription(Image, str(c.depth_topic), self._on_depth, LATEST)
            self.get_logger().info(f"passing {c.depth_topic} through as /glocdiff/image_depth")
        if c.camera_info_topic:
            self.create_subscription(CameraInfo, str(c.camera_info_topic), self._on_info, LATEST)
            self.get_logger().info(f"cropping to a {self.model_fov:.0f} degree field of view from {c.camera_info_topic}")

    def _on_info(self, msg: CameraInfo):
        fx, fy, cx, cy = msg.k[0], msg.k[4], msg.k[2], msg.k[5]
        try:
            box = fov_crop_box(int(msg.width), int(msg.height), fx, fy, cx, cy, self.model_fov, self.width / self.height)
        except GlocDiffError as e:
            if self.info_problem != str(e):
                self.get_logger().error(f"camera_node: refusing this camera's frames: {e}")
            self.info_problem, self.box = str(e), None
            self.diag.set(Diagnostics.ERROR, str(e))
            return
        if box != self.box:
            self.get_logger().info(f"camera_info {msg.width}x{msg.height}: cropping to {box}")
        self.box, self.info_problem = box, ""

    def _on_image(self, msg: Image):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self._last_stamp is not None and 0 <= t - self._last_stamp < 0.9 / self.fps:
            self.dropped += 1      # faster than fps: drop
            return
        try:
            rgb = msg_to_image(msg, ("rgb8", "bgr8"))
        except ValueError as e:
            self.get_logger().error(f"{self.input_topic}: {e}", throttle_duration_sec=5.0)
            return
        self._last_stamp = t
        self._emit(rgb, msg.header.stamp)

    def _on_depth(self, msg: Image):
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if self._last_depth_stamp is not None and 0 <= t - self._last_depth_stamp < 0.9 / self.fps:
            return
        if self.info_problem:
            return
        try:
            depth = prepare_depth(msg_to_image(msg, ("32FC1", "16UC1")), self.width, self.height, self.box,
                                  self.depth_scale)
        except (ValueError, GlocDiffError) as e:
            self.get_logger().error(f"depth: {e}", throttle_duration_sec=5.0)
            return
        self._last_depth_stamp = t
        self.depth_pub.publish(image_to_msg(depth, "32FC1", msg.header.stamp, self.frame_id))

    def _read_capture(self):
        ok, bgr = self.capture.read()
        if not ok and self.loop and self.video_path:
            self.capture.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, bgr = self.capture.read()
        if not ok:
            return None
        return bgr[..., ::-1], self.get_clock().now().to_msg()

    def _tick(self):
        item = self._read_capture()
        if item is None:
            self.diag.set(Diagnostics.WARN, "end of video" if self.video_path else "no frame from the device")
            return
        self._emit(*item)

    def _emit(self, rgb, stamp):
        if self.info_problem:           # no intrinsics yet, or a camera the model cannot use
            self.dropped += 1
            waiting = self.info_problem.startswith("waiting")
            self.diag.set(Diagnostics.WARN if waiting else Diagnostics.ERROR, self.info_problem)
            return
        try:
            small = prepare_image(rgb, self.width, self.height, self.box)
        except GlocDiffError as e:
            self.get_logger().error(str(e), throttle_duration_sec=5.0)
            return
        self.pub.publish(image_to_msg(small, "rgb8", stamp, self.frame_id))
        self.published += 1
        self.diag.set(Diagnostics.OK, "publishing", published=self.published, dropped=self.dropped)

    def cleanup(self):
        if self.capture is not None:
            self.capture.release()


def main(args=None):
    return run_node(CameraNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
