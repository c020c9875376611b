"""On-policy training data (DAgger): the current policy drives, the expert labels.

The policy runs the benchmark's loop (benchmark.episode.run_episode, the nodes' loop) in a
training world; every frame it takes as a context frame is recorded with the true pose, and
labelled with the expert's next waypoints from exactly there (the true map, the expert's
margin and clearance cost, as sim/expert.py labels its own drives). States the expert never
visits (pressed against furniture, wedged in a door, turned away from the path) thereby get
the labels that lead out of them."""
from __future__ import annotations

import numpy as np

from glocdiff_ros.core.errors import PlanningError
from glocdiff_ros.core.guidance import GuidanceConfig, guidance_points
from glocdiff_ros.sim.expert import ExpertConfig, expert_planner_for, expert_waypoints

FIELDS = ("rgb", "depth", "pose", "guidance_w", "waypoints_w")


class RecordingSim:
    """An AgvSim whose renders are recorded: the policy renders exactly the frames it takes
    into its context, so these are the states it visited."""

    def __init__(self, sim):
        self._sim = sim
        self.frames = []             # (rgb, depth, true pose)

    def __getattr__(self, name):
        return getattr(self._sim, name)

    def render(self):
        rgb, depth = self._sim.render()
        self.frames.append((rgb, depth, self._sim.pose))
        return rgb, depth


def label_frames(frames, world, goal, fp_planner, expert_planners, cfg: ExpertConfig,
                 guidance: GuidanceConfig) -> dict:
    """Recorded (rgb, depth, pose) -> per-frame arrays as sim.expert.record_episode gives them;
    a frame from which neither the expert nor the floor plan finds a way is left out."""
    out = {k: [] for k in FIELDS}
    for rgb, depth, pose in frames:
        try:
            label = expert_waypoints(expert_planners, pose, goal, cfg.horizon, cfg.spacing, cfg.label_smoothing)
            fp_path = fp_planner.plan(pose[:2], goal).path
        except PlanningError:
            continue
        out["rgb"].append(rgb)
        out["depth"].append(np.minimum(depth, 20.0).astype(np.float16))
        out["pose"].append(pose)
        out["guidance_w"].append(guidance_points(fp_path, guidance))
        out["waypoints_w"].append(label)
    return {k: np.asarray(v) for k, v in out.items()}


def onpolicy_episodes(world, sim, method, eval_config, controller, seed: int, cfg: ExpertConfig | None = None):
    """Each of the world's episodes driven by `method` (a benchmark Method), labelled ->
    [(arrays, reached)] in episode order."""
    from glocdiff_ros.benchmark.episode import run_episode
    from glocdiff_ros.core.planner import FloorPlanPlanner

    cfg = cfg or ExpertConfig()
    fp_planner = FloorPlanPlanner(world.floorplan)
    experts = expert_planner_for(world, cfg)
    recorder = RecordingSim(sim)
    out = []
    for i, ep in enumerate(world.episodes):
        recorder.frames = []
        sim.randomize_look(i)
        if hasattr(method, "reseed"):
            method.reseed(seed * 1000 + i)
        result = run_episode(world, ep, method, recorder, eval_config, controller,
                             rng=np.random.default_rng([seed, i]))
        arrays = label_frames(recorder.frames, world, np.asarray(ep.goal, float), fp_planner, experts, cfg,
                              GuidanceConfig())
        out.append((arrays, bool(result.success)))
    return out
