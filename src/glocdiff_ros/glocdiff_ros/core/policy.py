"""The deployed GlocDiff policy (paper Fig. 2), shared by policy_node and the evaluator.

    push_frame(rgb)                      depth cue: per-frame depth feature into the context
    push_image(frame)                    the same for the frame the model reads (an RGB-D model: depth)
    step(pose, goal, guidance)           C_l from context + floor plan + pose/goal, C_g = guidance,
                                         K denoised waypoint sets, the one chosen by clearance

The floor-plan encoding is cached per map; the context queue holds the last `context`
frames at the model card's frame spacing (the caller pushes at that spacing).
"""
from __future__ import annotations

import collections
import dataclasses
import gc
import time
from pathlib import Path

import numpy as np
import torch

from glocdiff_ros.core.costmap import contact_points, depth_obstacle_points, nearest_obstacle_distance
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.core.features import FloorPlanImage, pose_goal_vector
from glocdiff_ros.core.geometry import agent_to_world, world_to_agent
from glocdiff_ros.core.model.depth import DepthNet
from glocdiff_ros.core.model.cpu_inference import for_cpu_inference
from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
from glocdiff_ros.core.weights import load_module, read_metadata


SELECTIONS = ("clearance", "guidance", "first")


@dataclasses.dataclass
class PolicyConfig:
    model_path: str = "models/glocdiff.safetensors"
    depth_path: str = "models/depth_rgb.safetensors"
    num_samples: int = 8              # K
    selection: str = "guidance"       # "guidance" | "clearance" | "first" (Policy.choose)
    safety_margin: float = 0.05       # m beyond robot_radius a sample must keep from seen obstacles
    obstacle_min_height: float = 0.2  # m; lower points are floor (predicted depth is noisy there)
    obstacle_max_range: float = 2.5   # m; farther points cannot touch a 1.4 m horizon
    clearance_cell: float = 0.01      # m; clearance is exact to a cell of this size
    diffusion_steps: int = 0          # 0: the model's; fewer = DDIM with a strided schedule
    ddim: bool = False
    image_size: int = 96
    frame_spacing: float = 0.2        # s between context frames (the model card's)
    camera_fov_deg: float = 90.0      # for clearance from depth
    camera_height_m: float = 0.45
    camera_forward_m: float = 0.108
    robot_radius: float = 0.18
    obstacle_memory: int = 0          # context frames whose seen obstacles clearance also avoids (map frame,
                                      # needs the frame's pose); 0 = the current depth only, as the paper
    # the choice also keeps samples off the map's obstacles the step is given (the floor plan's walls
    # and the planner's marks: what is beside or behind the camera's view): a sample may come no
    # nearer to them than robot_radius + map_margin, or than the robot is now when it is nearer
    map_clearance: bool = True
    map_margin: float = 0.05          # m; 0: the planner's own inflation (its robot_radius), so a gap
                                      # the guidance leads through is one the choice lets it take
    threads: int = 2
    jit: bool = True
    seed: int = 0
    # torch | onnxruntime (the files of `glocdiff export onnx` in onnx_dir) | auto: onnxruntime
    # when onnx_dir holds an export of these weights and settings, else torch
    backend: str = "auto"
    onnx_dir: str = "models/onnx"
    onnx_providers: str = "CPUExecutionProvider"   # comma-separated, in order of preference (CUDA, TensorRT)


@dataclasses.dataclass
class PolicyOutput:
    samples: np.ndarray       # (K, T, 2) metres, agent frame
    chosen: np.ndarray        # (T, 2)
    index: int
    clearance: np.ndarray     # (K,) metres (inf where nothing was seen)
    latency: float            # s
    phases: dict = dataclasses.field(default_factory=dict)   # s per part of the step (bench policy prints them)


class Policy:
    def __init__(self, net: GlocDiffNet, depth: DepthNet, config: PolicyConfig | None = None,
                 from_files: bool = False):
        """from_files: net and depth are config's model_path and depth_path (Policy.load), so an
        ONNX export of those files may run them."""
        self.config = cfg = config or PolicyConfig()
        if cfg.selection not in SELECTIONS:
            raise GlocDiffError(f"policy: selection must be one of {', '.join(SELECTIONS)}, got {cfg.selection!r}")
        torch.set_num_threads(cfg.threads)
        self.net = net.eval()
        self.depth = depth.eval()
        # an RGB-D model's depth cue reads the depth camera (a depth autoencoder, in_channels 1)
        self.reads_depth = int(getattr(depth, "in_channels", 3)) == 1
        self.model_config: ModelConfig = net.config
        self.context = collections.deque(maxlen=self.model_config.context)
        self.context_stamps = collections.deque(maxlen=self.model_config.context)   # what each frame was stamped
        self.last_depth = None
        self._last_input = None   # the newest frame (tensor, latent): its depth is predicted only when a step needs it
        self.memory = collections.deque(maxlen=max(1, cfg.obstacle_memory))   # (N, 2) map-frame points per frame
        self._fp_cache: dict = {}
        self._fp_key = None
        self.generator = torch.Generator().manual_seed(cfg.seed)
        self._cond_unet = self.net.unet            # computes the U-Net's condition
        self._unet = _SamplePath(self.net.unet)    # one denoising step
        self.onnx = None                           # OnnxNetworks with backend onnxruntime
        self.backend_note = ""                     # why auto chose torch
        if cfg.backend not in ("torch", "onnxruntime", "auto"):
            raise GlocDiffError(f"policy: backend must be torch, onnxruntime or auto, got {cfg.backend!r}")
        if cfg.backend == "onnxruntime" and not from_files:
            raise GlocDiffError("policy: backend onnxruntime runs the export of model_path and depth_path; "
                                "load the policy from those files (Policy.load)")
        if cfg.backend == "onnxruntime" or (cfg.backend == "auto" and from_files):
            try:
                self._load_onnx()
            except GlocDiffError as e:
                if cfg.backend == "onnxruntime":
                    raise
                self.backend_note = str(e)
        if self.onnx is None and cfg.jit:
            self._trace()
        self.backend = "onnxruntime" if self.onnx else "torch"

    @classmethod
    def load(cls, config: PolicyConfig | None = None) -> "Policy":
        cfg = config or PolicyConfig()
        cfg = dataclasses.replace(cfg, model_path=resolve_model_path(cfg.model_path),
                                  depth_path=resolve_model_path(cfg.depth_path))
        meta = read_metadata(cfg.model_path)
        mc = meta.get("config") or {}
        mc = {k: tuple(v) if isinstance(v, list) else v for k, v in mc.items()}
        net = load_module(GlocDiffNet(ModelConfig(**mc)), cfg.model_path)
        depth = DepthNet.load(cfg.depth_path)
        trained_on = meta.get("depth_input", "rgb")     # what the depth cue read when the policy was trained
        reads = "depth" if depth.in_channels == 1 else "rgb"
        if trained_on != reads:
            raise GlocDiffError(f"policy: {cfg.model_path} was trained on depth features of {trained_on} "
                                f"frames, but {cfg.depth_path} reads {reads}: give the depth network it was trained "
                                "with (RGB: depth_rgb.safetensors; RGB-D: depth_autoencoder.safetensors)")
        return cls(net, depth, cfg, from_files=True)

    def _load_onnx(self):
        from glocdiff_ros.core.onnx_backend import OnnxNetworks

        cfg, mc = self.config, self.model_config
        expect = {"num_samples": cfg.num_samples, "horizon": mc.horizon, "context": mc.context,
                  "image_size": cfg.image_size, "image_channels": int(getattr(self.depth, "in_channels", 3)),
                  "timesteps": self.schedule()}
        weights = {"model_sha256": cfg.model_path, "depth_sha256": cfg.depth_path}
        providers = [p.strip() for p in cfg.onnx_providers.split(",") if p.strip()]
        self.onnx = OnnxNetworks(resolve_model_path(cfg.onnx_dir), expect, weights, cfg.threads, providers)

    def schedule(self) -> list[int]:
        """The denoising timesteps a step runs, in order: the model's DDPM steps, or the
        strided DDIM schedule of diffusion_steps."""
        sched = self.net.scheduler
        n = self.config.diffusion_steps
        if 0 < n < sched.num_steps:
            return sorted({int(round(v)) for v in np.linspace(0, sched.num_steps - 1, n)}, reverse=True)
        return list(reversed(range(sched.num_steps)))

    def _trace(self):
        """The fast path: the U-Net rewritten for a CPU (core/model/cpu_inference.py), its
        per-step sample path JIT-frozen (the condition part runs once a step)."""
        k, t = self.config.num_samples, self.model_config.horizon
        self._cond_unet = unet = for_cpu_inference(self.net.unet)
        with torch.no_grad():
            film, f2, f1 = unet.condition(torch.zeros(1, dtype=torch.long), torch.zeros(1, self.model_config.cond_dim),
                                          torch.zeros(1, t, 2))
            self._unet = torch.jit.freeze(torch.jit.trace(_SamplePath(unet).eval(), (torch.zeros(k, t, 2), film, f2, f1),
                                                          check_trace=False))

    # -- inputs ----------------------------------------------------------------------------
    def set_floorplan(self, floorplan, key=None):
        """Encode the floor plan once per map (key: anything identifying it)."""
        key = key if key is not None else id(floorplan)
        if key not in self._fp_cache:
            fpi = FloorPlanImage(floorplan, self.model_config.floorplan_size)
            image = torch.from_numpy(fpi.image)[None, None].float()
            with torch.no_grad():
                feat = (torch.from_numpy(self.onnx.floorplan(image.numpy())) if self.onnx
                        else self.net.floorplan(image))
            self._fp_cache[key] = (fpi, feat)
        self._fp_key = key

    def reset(self):
        self.context.clear()
        self.context_stamps.clear()
        self.memory.clear()
        self.last_depth = None
        self._last_input = None

    @property
    def input_encoding(self) -> str:
        """What push_image takes, as a sensor_msgs/Image encoding: rgb8 frames, or for an RGB-D
        model 32FC1 depth (metres)."""
        return "32FC1" if self.reads_depth else "rgb8"

    def push_image(self, image: np.ndarray, pose=None, stamp=None):
        """The frame the model reads (input_encoding): RGB, or the depth image of an RGB-D model."""
        if self.reads_depth:
            return self.push_frame(None, image, pose=pose, stamp=stamp)
        return self.push_frame(image, pose=pose, stamp=stamp)

    def push_frame(self, rgb: np.ndarray | None, depth: np.ndarray | None = None, pose=None, stamp=None):
        """Add a camera frame (H, W, 3) uint8 RGB at the model's size. Its depth feature goes
        into the context queue; its depth (predicted by the decoder when a step chooses by
        clearance: not for frames no step uses; or given, the benchmark's true-depth diagnostic)
        is kept for clearance. An RGB-D model (reads_depth) encodes the depth image instead,
        (H, W) float32 metres as a depth camera gives it (NaN no return, -inf too near, +inf too
        far), which it then needs and rgb it does not; its clearance is the depth it decodes
        (the holes filled).
        pose (x, y, yaw, map frame, at the frame's stamp): with obstacle_memory, the frame's
        obstacles are remembered there, so that clearance still avoids what a turn took out of view.
        stamp: anything naming the frame (policy_node: its header stamp), kept in
        context_stamps beside it, so that a plan can say which frames it was made from."""
        size = self.config.image_size
        if self.reads_depth:
            if depth is None:
                raise GlocDiffError("policy: this RGB-D model reads the depth image: push_frame needs depth")
            depth = np.asarray(depth)
            if depth.shape != (size, size) or depth.dtype != np.float32:
                raise GlocDiffError(f"policy: depth image must be ({size}, {size}) float32 metres, got "
                                    f"{depth.shape} {depth.dtype}")
            x = torch.from_numpy(np.ascontiguousarray(depth))[None, None]
            depth = None                      # clearance from the decoded depth, not the raw one
        else:
            if rgb is None or rgb.shape != (size, size, 3) or rgb.dtype != np.uint8:
                got = "none" if rgb is None else f"{rgb.shape} {rgb.dtype}"
                raise GlocDiffError(f"policy: image must be ({size}, {size}, 3) uint8, got {got}")
            x = torch.from_numpy(np.ascontiguousarray(rgb)).permute(2, 0, 1)[None].float().div(255)
        with torch.no_grad():
            z = torch.from_numpy(self.onnx.encode(x.numpy())) if self.onnx else self.depth.encode(x)
        if not self.context:
            for _ in range(self.model_config.context - 1):
                self.context.append(z)
                self.context_stamps.append(stamp)
        self.context.append(z)
        self.context_stamps.append(stamp)
        self.last_depth = depth
        self._last_input = None if depth is not None else (x, z)
        if pose is not None and self._remembers():   # a frame without a pose is not remembered
            self._remember(self.obstacle_points(), pose, "frame")

    def mark_contact(self, pose, bearing: float = 0.0, arc: float = 0.6):
        """A collision the robot felt (a bumper; the simulator's contact), at pose (map frame),
        bearing (rad, base frame: 0 ahead, +left) where it touched: remembered with the frames'
        obstacles, as an arc just outside the base around that bearing, so that the next
        choices steer away from it. What the robot touches is often below or beside the
        camera's view. Needs obstacle_memory > 0; expires with the frames."""
        if not self._remembers():
            return
        self._remember(contact_points(bearing, self.config.robot_radius, arc), pose, "contact")

    def _remembers(self) -> bool:
        return self.config.obstacle_memory > 0 and self.config.selection != "first"

    def _remember(self, points_agent, pose, what: str):
        if not np.all(np.isfinite(pose)):   # a NaN pose is a bug upstream: say so
            raise GlocDiffError(f"policy: a {what}'s pose must be finite (x, y, yaw), got {tuple(pose)}")
        self.memory.append(agent_to_world(points_agent, np.asarray(pose, float)))

    def _ensure_depth(self):
        if self.last_depth is None and self._last_input is not None and self.config.selection != "first":
            with torch.no_grad():
                x, z = self._last_input
                from_latent = getattr(self.depth, "depth_from_latent", None)   # optional in the depth interface
                if self.onnx:
                    self.last_depth = self.onnx.depth_from_latent(z.numpy())[0, 0]
                else:
                    self.last_depth = (from_latent(z) if from_latent else self.depth.predict_depth(x))[0, 0].numpy()
            self._last_input = None

    # -- the policy step -------------------------------------------------------------------
    def step(self, pose, goal, guidance: np.ndarray, seed: int | None = None,
             map_obstacles: np.ndarray | None = None) -> PolicyOutput:
        """pose (x, y, yaw) map frame, goal (x, y) map frame, guidance (m, 2) agent frame.
        seed: reseed the sampler first, so that this step's samples depend on its inputs only
        (policy_node passes one derived from the image stamp: a replayed bag reproduces them).
        map_obstacles: (N, 2) map-frame obstacle points near the robot (with map_clearance).
        Python's garbage collector waits until the step is done (a collection would add its
        time to this step; the step makes no reference cycles worth collecting early)."""
        enabled = gc.isenabled()
        gc.disable()
        try:
            return self._step(pose, goal, guidance, seed, map_obstacles)
        finally:
            if enabled:
                gc.enable()

    @torch.no_grad()
    def _step(self, pose, goal, guidance: np.ndarray, seed: int | None = None,
              map_obstacles: np.ndarray | None = None) -> PolicyOutput:
        t0 = time.perf_counter()
        if self._fp_key is None:
            raise GlocDiffError("policy: set_floorplan() first")
        if not self.context:
            raise GlocDiffError("policy: no camera frame yet")
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(goal)) and np.all(np.isfinite(guidance))):
            raise GlocDiffError("policy: pose, goal and guidance must be finite")
        guidance = np.asarray(guidance, np.float32)
        if guidance.shape != (self.model_config.horizon, 2):
            raise GlocDiffError(f"policy: path guidance must be ({self.model_config.horizon}, 2) points "
                                f"(planner guidance.horizon), got {guidance.shape}")
        fpi, fp_feat = self._fp_cache[self._fp_key]
        phases = {}
        # depth cue: attention over the context's depth features, floor plan, pose and goal -> C_l
        depth_features = torch.cat(list(self.context), dim=0)[None]               # (1, N, D)
        pose_goal = torch.from_numpy(pose_goal_vector(fpi, pose, goal))[None]
        # ... with the directional cue, the floor-plan path guidance C_g: the U-Net's condition
        # for every timestep of the schedule, in one batch
        steps = self.schedule()
        film, f2, f1 = self._condition(depth_features, fp_feat, pose_goal, torch.from_numpy(guidance)[None], steps)
        phases["condition"] = (t1 := time.perf_counter()) - t0
        # denoise K waypoint sets
        if seed is not None:
            self.generator.manual_seed(int(seed) % (2 ** 63))
        samples = self._denoise(steps, film, f2, f1).numpy()
        phases["denoise"] = (t2 := time.perf_counter()) - t1
        # choose: farthest from what the camera sees, or the first
        self._ensure_depth()
        phases["depth"] = (t3 := time.perf_counter()) - t2
        clearance = self.clearance(samples, pose)
        stray = (np.linalg.norm(samples - guidance[None], axis=2).mean(axis=1)
                 if self.config.selection == "guidance" else None)
        index = self.choose(clearance, self.map_clearance(samples, pose, map_obstacles), stray)
        phases["choice"] = (t4 := time.perf_counter()) - t3
        return PolicyOutput(samples, samples[index], index, clearance, t4 - t0, phases)

    def _condition(self, depth_features, fp_feat, pose_goal, guidance, steps):
        """C_l (depth cue) and C_g (guidance) -> the U-Net's condition at each timestep of steps:
        (film, f2, f1), one row per step; the K samples share it."""
        if self.onnx:
            return tuple(torch.from_numpy(a) for a in self.onnx.condition(
                depth_features.numpy(), fp_feat.numpy(), pose_goal.numpy(), guidance.numpy()))
        c_l = self.net.geometry_guidance(depth_features, fp_feat, pose_goal)
        c_g = self.net.local_condition(guidance)
        m = len(steps)
        return self._cond_unet.condition(torch.tensor(steps, dtype=torch.long), c_l.expand(m, -1),
                                         c_g.expand(m, -1, -1))

    def _noise(self, x, film, f2, f1):
        if self.onnx:
            return torch.from_numpy(self.onnx.noise(x.numpy(), film.numpy(), f2.numpy(), f1.numpy()))
        return self._unet(x, film, f2, f1)

    def _denoise(self, steps, film, f2, f1):
        """The sampler, in Python for both backends (same noise from the same generator):
        DDPM over the model's steps, or DDIM over a strided schedule."""
        k = self.config.num_samples
        sched = self.net.scheduler
        x = torch.randn((k, self.model_config.horizon, 2), generator=self.generator)
        n = self.config.diffusion_steps
        for i, s in enumerate(steps):
            eps = self._noise(x, film[i:i + 1], f2[i:i + 1], f1[i:i + 1])
            if self.config.ddim or n:
                nxt = steps[i + 1] if i + 1 < len(steps) else -1
                x = _ddim_to(sched, eps, s, nxt, x)
            else:
                x = sched.step(eps, s, x, self.generator)
        return self.net.actions_to_waypoints(x)

    def choose(self, clearance: np.ndarray, on_map: np.ndarray | None = None,
               stray: np.ndarray | None = None) -> int:
        """'first': sample 0. 'clearance': the first sample that keeps robot_radius +
        safety_margin from every obstacle seen in the current depth; if none does, the one
        that keeps farthest. (Always taking the farthest sample, as the prototype did with
        exact depth, follows the noise of predicted depth: measured worse here.) 'guidance':
        of the samples that keep that, the one nearest the path guidance (stray (K,): mean
        metres from it), so the robot wanders off the floor plan's route no more than the
        depth asks. on_map (K,) bool, from map_clearance: the choice is made among these
        samples when any is one."""
        if self.config.selection == "first":
            return 0
        allowed = np.arange(len(clearance))
        if on_map is not None and on_map.any():
            allowed = np.nonzero(on_map)[0]
        c = clearance[allowed]
        safe = np.nonzero(c >= self.config.robot_radius + self.config.safety_margin)[0]
        if not len(safe):
            return int(allowed[np.argmax(c)])
        if self.config.selection == "guidance" and stray is not None:
            return int(allowed[safe[np.argmin(stray[allowed[safe]])]])
        return int(allowed[safe[0]])

    def map_clearance(self, samples: np.ndarray, pose, map_obstacles) -> np.ndarray | None:
        """Per sample, whether it keeps off the map's obstacles (map_clearance): none of its
        waypoints nearer to them than robot_radius + map_margin, or than the robot is now
        (less 2 cm) when it is nearer already (a robot in a doorway may leave it). None: not
        asked for, or nothing within reach."""
        if not self.config.map_clearance or map_obstacles is None or len(map_obstacles) == 0:
            return None
        if not np.all(np.isfinite(pose)):
            raise GlocDiffError(f"policy: map clearance needs a finite pose, got {tuple(pose)}")
        cfg = self.config
        need = cfg.robot_radius + cfg.map_margin
        obs = world_to_agent(np.asarray(map_obstacles, float).reshape(-1, 2), np.asarray(pose, float))
        reach = max(0.5, 2 * need)
        pts = np.concatenate([np.zeros((1, 2)), samples.reshape(-1, 2)])
        d = nearest_obstacle_distance(pts, obs, cfg.clearance_cell, reach)
        need = min(need, d[0] - 0.02)
        return d[1:].reshape(len(samples), -1).min(axis=1) >= need

    def obstacle_points(self) -> np.ndarray:
        """Obstacles seen in the last depth image, (N, 2) metres in the agent frame."""
        self._ensure_depth()
        if self.last_depth is None:
            return np.zeros((0, 2))
        cfg = self.config
        return depth_obstacle_points(self.last_depth, cfg.camera_fov_deg, cfg.camera_height_m, cfg.camera_forward_m,
                                     cfg.obstacle_min_height, 1.6, cfg.obstacle_max_range)

    def clearance(self, samples: np.ndarray, pose=None) -> np.ndarray:
        """Per sample, the smallest distance of its waypoints to a seen obstacle, exact to
        clearance_cell, inf if none is within 0.5 m (the choice only asks for
        robot_radius + safety_margin): the current depth's obstacles, and with obstacle_memory
        (and the step's pose) the recent frames'."""
        if self.config.obstacle_memory > 0 and pose is not None and len(self.memory):
            obs = world_to_agent(np.concatenate(list(self.memory)), np.asarray(pose, float))
        else:
            obs = self.obstacle_points()
        if len(obs) == 0:
            return np.full(len(samples), np.inf)
        reach = max(0.5, 2 * (self.config.robot_radius + self.config.safety_margin))
        d = nearest_obstacle_distance(samples.reshape(-1, 2), obs, self.config.clearance_cell, reach)
        return d.reshape(len(samples), -1).min(axis=1)


def stamp_seed(seed: int, sec: int, nanosec: int) -> int:
    """The sampler seed of the plan made on the image stamped (sec, nanosec): a replay of the
    same inputs draws the same noise."""
    return (int(seed) * 1_000_003 + int(sec) * 1_000_000_000 + int(nanosec)) % (2 ** 63)


class _SamplePath(torch.nn.Module):
    """The U-Net's per-denoising-step part as a module of its own, so that it can be traced."""

    def __init__(self, unet):
        super().__init__()
        self.unet = unet

    def forward(self, sample, film, f2, f1):
        return self.unet.forward_conditioned(sample, film, f2, f1)


def resolve_model_path(path: str) -> str:
    """A relative weights path is tried against the working directory, then $GLOCDIFF_ROOT."""
    import os

    p = Path(path)
    if p.is_absolute() or p.exists():
        return str(p)
    root = os.environ.get("GLOCDIFF_ROOT")
    if root and (Path(root) / p).exists():
        return str(Path(root) / p)
    return str(p)


def _ddim_to(sched, eps, k, k_next, xk):
    """Deterministic DDIM from step k to k_next (-1 = clean)."""
    ab = sched.alphas_cumprod[k]
    ab_next = sched.alphas_cumprod[k_next] if k_next >= 0 else torch.tensor(1.0)
    x0 = (xk - (1 - ab).sqrt() * eps) / ab.sqrt()
    if sched.clip_sample:
        x0 = x0.clamp(-sched.clip_sample, sched.clip_sample)
    eps = (xk - ab.sqrt() * x0) / (1 - ab).sqrt()
    return ab_next.sqrt() * x0 + (1 - ab_next).sqrt() * eps
