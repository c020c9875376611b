"""The simulated AGV on MuJoCo: differential drive, collisions, RGB-D camera, 2-D LiDAR,
wheel odometry with drift, ground truth.

Motion is kinematic: each physics step integrates the (acceleration-limited) command, and
MuJoCo's collision detection checks the new pose; a move that would penetrate geometry is
not taken, and the first blocked step of a contact counts one collision. The camera renders
RGB and depth in one pass (mjr_render + mjr_readPixels), the LiDAR is one mj_multiRay.
"""
from __future__ import annotations

import atexit
import dataclasses
import math
import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
import mujoco  # noqa: E402

from glocdiff_ros.core.geometry import wrap_angle  # noqa: E402
from glocdiff_ros.sim.looks import Look  # noqa: E402
from glocdiff_ros.sim.mjcf import world_xml  # noqa: E402
from glocdiff_ros.sim.world import ROBOT_RADIUS, World  # noqa: E402


@dataclasses.dataclass
class CameraConfig:
    width: int = 96
    height: int = 96
    fov_deg: float = 90.0       # horizontal
    height_m: float = 0.45      # mount height above the floor


@dataclasses.dataclass
class SimConfig:
    robot_radius: float = ROBOT_RADIUS
    dt: float = 0.02                 # s, fixed physics step
    max_linear: float = 0.5          # m/s
    max_angular: float = 1.5         # rad/s
    max_linear_accel: float = 1.0    # m/s^2
    max_angular_accel: float = 4.0   # rad/s^2
    camera_width: int = 96
    camera_height: int = 96
    camera_fov_deg: float = 90.0
    camera_height_m: float = 0.45
    lidar_beams: int = 360
    lidar_height: float = 0.3        # m above the floor
    lidar_range_max: float = 12.0    # m
    lidar_range_min: float = 0.05
    odom_linear_noise: float = 0.02  # relative std of wheel odometry speed
    odom_angular_noise: float = 0.02
    odom_angular_bias: float = 0.0   # rad/s gyro-like drift
    # the share of the wheels' motion the wheel odometry counts while contact holds the base
    # (wheels turning against furniture, as on a real base); 0: they stop with it
    odom_contact_slip: float = 0.0
    seed: int = 0
    look: str = "plain"              # sim.looks: plain | randomized | held_out
    look_seed: int = 0               # mixed with the world's seed (and the episode's, at randomize_look)
    look_off: str = ""               # comma-separated parts switched off (sim.looks.PARTS), e.g. "shadows,jpeg"

    @property
    def camera(self) -> CameraConfig:
        return CameraConfig(self.camera_width, self.camera_height, self.camera_fov_deg, self.camera_height_m)


@dataclasses.dataclass
class StepResult:
    collided: bool      # this step's move was blocked
    new_collision: bool # ... and it is the first blocked step of this contact (counted)
    bearing: float = math.nan   # where the blocked move touched, rad in the base frame (0 ahead, +left)


class AgvSim:
    def __init__(self, world: World, config: SimConfig | None = None):
        self.world = world
        self.config = cfg = config or SimConfig()
        if not 0.0 <= cfg.odom_contact_slip <= 1.0:        # NaN fails too
            raise ValueError(f"odom_contact_slip must be within [0, 1] (a share of the wheels' motion), "
                             f"got {cfg.odom_contact_slip}")
        self.look = Look(cfg.look, cfg.look_off)
        self.model = mujoco.MjModel.from_xml_string(world_xml(world, cfg.robot_radius, cfg.camera, cfg.lidar_height,
                                                              look=cfg.look))
        self.model.opt.timestep = cfg.dt
        self.data = mujoco.MjData(self.model)
        self._qx, self._qy, self._qyaw = (self.model.joint(n).qposadr[0] for n in ("x", "y", "yaw"))
        self._robot_body = self.model.body("robot").id
        self._chassis = self.model.geom("chassis").id
        self._lidar_site = self.model.site("lidar").id
        self._cam_id = self.model.camera("rgb").id
        self._cam_base = (self.model.cam_pos[self._cam_id].copy(), self.model.cam_quat[self._cam_id].copy())
        self._focal_px = cfg.camera_width / 2 / math.tan(math.radians(cfg.camera_fov_deg) / 2)
        names = [self.model.geom(g).name for g in range(self.model.ngeom)]
        self._wall_geoms = [g for g, n in enumerate(names) if n.startswith("wall")]
        self._furniture_geoms = [g for g, n in enumerate(names) if n.startswith("furn")]
        angles = np.linspace(0.0, 2 * math.pi, cfg.lidar_beams, endpoint=False)
        self.lidar_angles = angles
        self._ray_local = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        self._ray_geomid = np.zeros(cfg.lidar_beams, dtype=np.int32)
        self._ray_dist = np.zeros(cfg.lidar_beams, dtype=np.float64)
        self._geomgroup = np.array([0, 1, 0, 0, 0, 0], dtype=np.uint8)  # walls and furniture only
        self._renderer = None
        self.rng = np.random.default_rng(cfg.seed)
        self._upload = set()
        self.randomize_look(0)
        start = world.episodes[0].start if world.episodes else self._free_pose()
        self.reset(start)

    def randomize_look(self, episode_seed: int = 0):
        """Draw the look for an episode (textures, lights, camera faults, the mount's error) from
        (look_seed, world seed, episode_seed); the plain look has nothing to draw."""
        changed = self.look.randomize(self.model, [self.config.look_seed, self.world.seed, int(episode_seed)],
                                      self._wall_geoms, self._furniture_geoms, self._cam_id, self._cam_base)
        self._upload.update(changed)      # sent by the thread that renders (GL contexts are per thread)

    def _free_pose(self):
        """The most open point of the floor plan (a start when the world has no episodes)."""
        import cv2

        fp = self.world.true_map()
        free = (~fp.obstacle_mask()).astype(np.uint8)
        clearance = cv2.distanceTransform(free, cv2.DIST_L2, 5)
        r, c = np.unravel_index(int(np.argmax(clearance)), clearance.shape)
        x, y = fp.cell_to_world([c, r])
        return float(x), float(y), 0.0

    # -- state -----------------------------------------------------------------------------
    def reset(self, pose, seed: int | None = None):
        """Start again at pose; a pose that is not finite, lies outside the world or penetrates
        its geometry is refused (ValueError) and the robot stays where it was."""
        pose = tuple(float(v) for v in pose)
        x0, y0, x1, y1 = self.world.bounds
        if not all(math.isfinite(v) for v in pose) or not (x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1):
            raise ValueError(f"start pose {pose} is not finite or outside the world [{x0:.2f}, {x1:.2f}] x "
                             f"[{y0:.2f}, {y1:.2f}]")
        before = self.pose
        self._set_pose(pose)
        bad = self.penetrating()
        self._set_pose(before)
        if bad:
            raise ValueError(f"start pose {tuple(round(v, 3) for v in pose)} penetrates geometry")
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.v = self.w = 0.0
        self.wheel_v = self.wheel_w = 0.0   # what the wheels turn at (the base's speed, but while held)
        self.time = 0.0
        self.collisions = 0
        self.in_contact = False
        self.distance = 0.0
        self._set_pose(pose)
        self.odom = (0.0, 0.0, 0.0)   # wheel odometry in its own frame (starts at zero)
        self.odom_twist = (0.0, 0.0)

    def _set_pose(self, pose):
        q = self.data.qpos
        q[self._qx], q[self._qy], q[self._qyaw] = pose[0], pose[1], pose[2]
        mujoco.mj_kinematics(self.model, self.data)

    @property
    def pose(self) -> tuple:
        q = self.data.qpos
        return float(q[self._qx]), float(q[self._qy]), float(wrap_angle(q[self._qyaw]))

    def penetrating(self) -> bool:
        mujoco.mj_collision(self.model, self.data)
        return self.data.ncon > 0

    # -- motion ----------------------------------------------------------------------------
    def step(self, v_cmd: float, w_cmd: float) -> StepResult:
        """One physics step with command (v, w): limits, integration, collision check."""
        cfg = self.config
        if not (math.isfinite(v_cmd) and math.isfinite(w_cmd)):
            v_cmd = w_cmd = 0.0
        v_cmd = float(np.clip(v_cmd, -cfg.max_linear, cfg.max_linear))
        w_cmd = float(np.clip(w_cmd, -cfg.max_angular, cfg.max_angular))
        dv, dw = cfg.max_linear_accel * cfg.dt, cfg.max_angular_accel * cfg.dt
        self.v += float(np.clip(v_cmd - self.v, -dv, dv))
        self.w += float(np.clip(w_cmd - self.w, -dw, dw))
        self.wheel_v += float(np.clip(v_cmd - self.wheel_v, -dv, dv))
        self.wheel_w += float(np.clip(w_cmd - self.wheel_w, -dw, dw))
        x, y, yaw = self.pose
        new = _unicycle(x, y, yaw, self.v, self.w, cfg.dt)
        self._set_pose(new)
        collided = self.penetrating()
        bearing = math.nan
        if collided:
            bearing = self._contact_bearing(new)
            self._set_pose((x, y, yaw))
            self.v = 0.0
            self.w = 0.0
        new_collision = collided and not self.in_contact
        self.in_contact = collided
        if new_collision:
            self.collisions += 1
        if not collided:
            self.distance += math.hypot(new[0] - x, new[1] - y)
            self.wheel_v, self.wheel_w = self.v, self.w
            self._integrate_odom(self.v, self.w)
        elif cfg.odom_contact_slip > 0.0:     # the base held, the wheels turning on
            self._integrate_odom(cfg.odom_contact_slip * self.wheel_v, cfg.odom_contact_slip * self.wheel_w)
        else:
            self.wheel_v = self.wheel_w = 0.0
        self.time += cfg.dt
        return StepResult(collided, new_collision, bearing)

    def _contact_bearing(self, pose) -> float:
        """Bearing of the mean contact point (of the collision just detected) from the base."""
        pts = np.array([self.data.contact[i].pos[:2] for i in range(self.data.ncon)])
        d = pts.mean(axis=0) - np.asarray(pose[:2])
        return float(wrap_angle(math.atan2(d[1], d[0]) - pose[2]))

    def _integrate_odom(self, v, w):
        cfg = self.config
        vm = v * (1.0 + cfg.odom_linear_noise * self.rng.standard_normal())
        wm = w * (1.0 + cfg.odom_angular_noise * self.rng.standard_normal()) + cfg.odom_angular_bias
        self.odom = _unicycle(*self.odom, vm, wm, cfg.dt)
        self.odom_twist = (vm, wm)

    def run(self, v: float, w: float, duration: float) -> int:
        """Apply a command for `duration` seconds; returns the collisions it caused."""
        before = self.collisions
        for _ in range(max(1, int(round(duration / self.config.dt)))):
            self.step(v, w)
        return self.collisions - before

    # -- sensors ---------------------------------------------------------------------------
    def render(self):
        """(rgb uint8 (H, W, 3), depth float32 (H, W) metres along the optical axis)."""
        if self._renderer is None:
            self._renderer = _RgbdRenderer(self.model, self._cam_id, self.config.camera_width,
                                           self.config.camera_height)
            self._upload.update(range(self.model.ntex) if self.look.active else [])
        if self._upload:
            self._renderer.upload(sorted(self._upload))
            self._upload.clear()
        mujoco.mj_camlight(self.model, self.data)
        self.look.place_lights(self.model, self.data, self.pose[:2])
        rgb, depth = self._renderer.render(self.data)
        return self.look.camera(rgb, self.v, self.w, self._focal_px), depth

    def scan(self) -> np.ndarray:
        """LiDAR ranges (lidar_beams,), metres, counter-clockwise from +X of the robot; inf = no return."""
        mujoco.mj_kinematics(self.model, self.data)
        cfg = self.config
        pnt = self.data.site_xpos[self._lidar_site].copy()
        yaw = self.pose[2]
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        vec = (self._ray_local @ rot.T).ravel()
        mujoco.mj_multiRay(self.model, self.data, pnt, vec, self._geomgroup, 1, self._robot_body,
                           self._ray_geomid, self._ray_dist, None, cfg.lidar_beams, cfg.lidar_range_max)
        ranges = self._ray_dist.astype(np.float32).copy()
        ranges[(ranges < 0) | (ranges > cfg.lidar_range_max)] = np.inf
        return ranges

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _unicycle(x, y, yaw, v, w, dt):
    """Exact integration of a constant (v, w) over dt."""
    if abs(w) < 1e-9:
        return x + v * dt * math.cos(yaw), y + v * dt * math.sin(yaw), yaw
    nyaw = yaw + w * dt
    r = v / w
    return x + r * (math.sin(nyaw) - math.sin(yaw)), y - r * (math.cos(nyaw) - math.cos(yaw)), float(wrap_angle(nyaw))


class _RgbdRenderer:
    """Off-screen RGB + depth in one render pass."""

    def __init__(self, model, cam_id, width, height):
        self.model = model
        self.width, self.height = width, height
        self.gl = mujoco.GLContext(max(width, 64), max(height, 64))
        self.gl.make_current()
        self.scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self.con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.con)
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.cam.fixedcamid = cam_id
        self.opt = mujoco.MjvOption()
        self.opt.geomgroup[:] = [1, 1, 0, 0, 0, 0]  # floor, walls, furniture; not the robot itself
        self.rect = mujoco.MjrRect(0, 0, width, height)
        self.rgb = np.zeros((height, width, 3), dtype=np.uint8)
        self.depth = np.zeros((height, width), dtype=np.float32)
        extent = model.stat.extent
        self.near = model.vis.map.znear * extent
        self.far = model.vis.map.zfar * extent
        atexit.register(self.close)

    def upload(self, texture_ids):
        """Send textures whose pixels changed in the model to the GL context."""
        self.gl.make_current()
        for t in texture_ids:
            mujoco.mjr_uploadTexture(self.model, self.con, int(t))

    def render(self, data):
        self.gl.make_current()
        mujoco.mjv_updateScene(self.model, data, self.opt, None, self.cam, mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        mujoco.mjr_render(self.rect, self.scene, self.con)
        mujoco.mjr_readPixels(self.rgb, self.depth, self.rect, self.con)
        rgb = np.flipud(self.rgb).copy()
        z = np.flipud(self.depth)
        depth = (self.near / (1.0 - z * (1.0 - self.near / self.far))).astype(np.float32)
        depth[z >= 1.0] = np.inf  # nothing hit (REP 118: +Inf is "too far")
        return rgb, depth

    def close(self):
        if self.gl is None:
            return
        try:
            self.gl.make_current()
            self.con.free()
            self.gl.free()
        except Exception:  # noqa: BLE001 - EGL may already be gone at interpreter exit
            pass
        self.gl = None
