"""sim_agv_node: the MuJoCo AGV as a ROS robot, clock source of the simulation.

Steps the simulator at its fixed physics step, paced by `real_time_factor` (0: as fast as
the CPU goes), publishes /clock, camera RGB and depth, /scan, /wheel/odom, ground truth and
collision events at their rates in sim time, and obeys /cmd_vel until it goes quiet for
`cmd_timeout` seconds of sim time. On a test bench, `pace_pose_lag` > 0 makes the clock wait
for a lagging /localization/pose (sim.pacing).
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, LaserScan

from glocdiff_msgs.msg import CollisionEvent
from glocdiff_msgs.srv import LoadEpisode
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.settings import SimNodeConfig
from glocdiff_ros.ros.conversions import image_to_msg, pose_to_xyyaw, sec_to_stamp, stamp_to_sec, xyyaw_to_pose
from glocdiff_ros.ros.node import Diagnostics, GuardedNode, declare_config, run_node
from glocdiff_ros.sim.agv import AgvSim, SimConfig
from glocdiff_ros.sim.depth_camera import DepthCameraConfig, depth_camera
from glocdiff_ros.sim.pacing import PoseLagPacer
from glocdiff_ros.sim.world import World, load_world


class SimAgvNode(GuardedNode):
    def __init__(self, **node_args):   # node_args: rclpy Node options (the one-process container passes cli_args)
        super().__init__("sim_agv_node", **node_args)

    def configure(self):
        c = declare_config(self, SimNodeConfig)
        self.world_params = dict(world_dir=c.world_dir, map_yaml=c.map_yaml, furniture_seed=int(c.furniture_seed),
                                 world_seed=int(c.world_seed), style=c.world_style, out_dir=c.world_out_dir)
        episode = int(c.episode)
        start = [float(v) for v in c.start]
        self.rtf, self.cmd_timeout = float(c.real_time_factor), float(c.cmd_timeout)
        self.pacer = PoseLagPacer(float(c.pace_pose_lag))
        self.use_twist_stamped = bool(c.use_twist_stamped)
        rates = {k: float(getattr(c, f"{k}_rate")) for k in ("camera", "scan", "odom", "clock")}
        self.publish_depth = bool(c.publish_depth)
        self.sim_config = declare_config(self, SimConfig)
        depth_config = declare_config(self, DepthCameraConfig, "depth.")
        self.depth_camera = depth_config if c.depth_faults else None
        self.depth_rng = np.random.default_rng(self.sim_config.seed)

        world = load_world(**self.world_params)
        self.sim = AgvSim(world, self.sim_config)
        self.t_base = 0.0      # sim time is t_base + sim.time: it never runs backwards on a reset
        self._retired = []     # simulators replaced by /sim/load_episode, closed by the loop thread
        self.floorplan_yaml = self._floorplan_yaml(world)
        self._start(world, episode, start)
        self.get_logger().info(f"world '{world.name}' ({len(world.furniture)} furniture), floor plan "
                               f"{self.floorplan_yaml}, start {tuple(round(v, 2) for v in self.sim.pose)}")

        self._lock = threading.Lock()
        self.cmd = (0.0, 0.0)
        self.cmd_time = -math.inf   # sim time of the last command
        self.periods = {k: 1.0 / r for k, r in rates.items() if r > 0}
        self.next_pub = {k: 0.0 for k in self.periods}
        self.clock_pub = self.create_publisher(Clock, "/clock", 10)
        self.rgb_pub = self.create_publisher(Image, "/camera/image_raw", 5)
        self.depth_pub = self.create_publisher(Image, "/camera/depth/image_raw", 5)
        self.scan_pub = self.create_publisher(LaserScan, "/scan", 5)
        self.odom_pub = self.create_publisher(Odometry, "/wheel/odom", 10)
        self.gt_pub = self.create_publisher(Odometry, "/sim/ground_truth", 10)
        self.collision_pub = self.create_publisher(CollisionEvent, "/sim/collision", 10)
        cmd_type = TwistStamped if self.use_twist_stamped else Twist
        self.create_subscription(cmd_type, "/cmd_vel", self._on_cmd, 10)
        self.create_service(LoadEpisode, "/sim/load_episode", self._on_load)
        if self.pacer.max_lag > 0:
            self.create_subscription(PoseWithCovarianceStamped, "/localization/pose", self._on_pose, 10)
        self.diag = Diagnostics(self)
        self._running = True
        self._thread = threading.Thread(target=self._loop, name="sim_loop", daemon=True)
        self._thread.start()

    @staticmethod
    def _floorplan_yaml(world: World) -> str:
        return world.floorplan.source or ""

    def _start(self, world, episode, start):
        self.sim.randomize_look(max(episode, 0))     # the look the evaluator draws for this episode
        if not math.isnan(start[0]):
            self.sim.reset(tuple(start))
            self.goal = None
        elif world.episodes:
            ep = world.episodes[min(max(episode, 0), len(world.episodes) - 1)]
            self.sim.reset(ep.start)
            self.goal = ep.goal
        else:
            self.goal = None

    # -- inputs ----------------------------------------------------------------------------
    def _on_cmd(self, msg):
        twist = msg.twist if isinstance(msg, TwistStamped) else msg
        v, w = twist.linear.x, twist.angular.z
        if not (math.isfinite(v) and math.isfinite(w)):
            self.get_logger().warn(f"ignoring non-finite cmd_vel ({v}, {w})", throttle_duration_sec=2.0)
            return
        with self._lock:
            self.cmd, self.cmd_time = (v, w), self.t_base + self.sim.time

    def _on_pose(self, msg):
        self.pacer.on_pose(stamp_to_sec(msg.header.stamp), time.monotonic())

    def _on_load(self, req: LoadEpisode.Request, resp: LoadEpisode.Response):
        try:
            params = dict(self.world_params)
            if req.world_dir or req.map_yaml or req.world_seed > 0:
                params.update(world_dir=req.world_dir, map_yaml=req.map_yaml,
                              furniture_seed=int(req.furniture_seed), world_seed=int(req.world_seed))
                world = load_world(**params)
            else:
                world = self.sim.world
            with self._lock:
                before = (self.t_base, self.sim, self.floorplan_yaml, self.goal)
                try:
                    self.t_base += self.sim.time
                    if world is not self.sim.world:
                        self.sim = AgvSim(world, self.sim_config)
                        self.floorplan_yaml = self._floorplan_yaml(world)
                    if req.episode >= 0:
                        if req.episode >= len(world.episodes):
                            raise GlocDiffError(f"episode {req.episode} does not exist ({len(world.episodes)} episodes)")
                        self._start(world, req.episode, [math.nan, math.nan, 0.0])
                    else:
                        self._start(world, -1, list(pose_to_xyyaw(req.start)))
                except Exception:
                    # refused: the robot stays in its world, where it was, and the clock runs on
                    if self.sim is not before[1]:
                        self._retired.append(self.sim)      # its GL context belongs to the loop thread
                    self.t_base, self.sim, self.floorplan_yaml, self.goal = before
                    raise
                if self.sim is not before[1]:
                    self._retired.append(before[1])
                self.cmd, self.cmd_time = (0.0, 0.0), -math.inf
        except (GlocDiffError, ValueError, OSError) as e:
            resp.success, resp.message = False, str(e)[:500]
            return resp
        resp.success = True
        resp.floorplan_yaml = self.floorplan_yaml
        resp.start = xyyaw_to_pose(*self.sim.pose)
        if self.goal is not None:
            resp.goal.x, resp.goal.y = float(self.goal[0]), float(self.goal[1])
        return resp

    # -- loop ------------------------------------------------------------------------------
    def _loop(self):
        wall0, sim0 = time.monotonic(), self.t_base + self.sim.time
        while self._running:
            if self.pacer.holds(self.t_base + self.sim.time, time.monotonic()):
                time.sleep(0.002)
                wall0, sim0 = time.monotonic(), self.t_base + self.sim.time   # no catching up after a hold
                continue
            with self._lock:
                while self._retired:
                    self._retired.pop().close()
                t = self.t_base + self.sim.time
                v, w = self.cmd if t - self.cmd_time <= self.cmd_timeout else (0.0, 0.0)
                result = self.sim.step(v, w)
                t = self.t_base + self.sim.time
                if result.new_collision:
                    self._publish_collision(t, result.bearing)
                self._publish_due(t)
            if self.rtf > 0:
                target = wall0 + (t - sim0) / self.rtf
                delay = target - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                elif delay < -1.0:  # far behind (a debugger, a loaded CPU): do not try to catch up
                    wall0, sim0 = time.monotonic(), t

    def _due(self, key, t) -> bool:
        if key in self.periods and t + 1e-9 >= self.next_pub[key]:
            self.next_pub[key] = max(self.next_pub[key] + self.periods[key], t)
            return True
        return False

    def _publish_due(self, t):
        stamp = sec_to_stamp(t)
        if self._due("clock", t):
            self.clock_pub.publish(Clock(clock=stamp))
        if self._due("odom", t):
            self._publish_odom(stamp)
        if self._due("scan", t):
            self._publish_scan(stamp)
        if self._due("camera", t):
            rgb, depth = self.sim.render()
            self.rgb_pub.publish(image_to_msg(rgb, "rgb8", stamp, "camera_link"))
            if self.publish_depth:
                if self.depth_camera is not None:
                    depth = depth_camera(depth, self.depth_rng, self.depth_camera)
                self.depth_pub.publish(image_to_msg(depth, "32FC1", stamp, "camera_link"))
            self.diag.set(Diagnostics.OK, "running", sim_time=f"{t:.2f}", collisions=self.sim.collisions)

    def _publish_odom(self, stamp):
        x, y, yaw = self.sim.pose
        gt = Odometry()
        gt.header.stamp, gt.header.frame_id, gt.child_frame_id = stamp, "map", "base_link"
        gt.pose.pose = xyyaw_to_pose(x, y, yaw)
        gt.twist.twist.linear.x, gt.twist.twist.angular.z = self.sim.v, self.sim.w
        self.gt_pub.publish(gt)
        od = Odometry()
        od.header.stamp, od.header.frame_id, od.child_frame_id = stamp, "odom", "base_link"
        od.pose.pose = xyyaw_to_pose(*self.sim.odom)
        od.twist.twist.linear.x, od.twist.twist.angular.z = self.sim.odom_twist
        self.odom_pub.publish(od)

    def _publish_scan(self, stamp):
        cfg = self.sim.config
        scan = LaserScan()
        scan.header.stamp, scan.header.frame_id = stamp, "laser"
        scan.angle_min = 0.0
        scan.angle_increment = 2 * math.pi / cfg.lidar_beams
        scan.angle_max = scan.angle_increment * (cfg.lidar_beams - 1)
        scan.range_min, scan.range_max = cfg.lidar_range_min, cfg.lidar_range_max
        scan.scan_time = self.periods.get("scan", 0.1)
        scan.ranges = self.sim.scan().tolist()
        self.scan_pub.publish(scan)

    def _publish_collision(self, t, bearing):
        ev = CollisionEvent()
        ev.header.stamp, ev.header.frame_id = sec_to_stamp(t), "map"
        ev.pose = xyyaw_to_pose(*self.sim.pose)
        ev.count = self.sim.collisions
        ev.bearing = float(bearing)
        self.collision_pub.publish(ev)

    def cleanup(self):
        self._running = False
        self._thread.join(timeout=2.0)
        self.sim.close()


def main(args=None):
    return run_node(SimAgvNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
