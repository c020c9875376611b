"""The benchmark's rows: which navigator, told which pose, with which weights (the paper's
Table I and its ablations), and how each is built from the same params/ the nodes read."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path


@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """One row of the table: which navigator, on which pose, with which weights."""
    kind: str                       # loc_astar | map_astar | costmap_astar | glocdiff
    label: str
    pose: str = "gt"                # sim.pose_sources: gt | lidar | noise:<a> | axis:<a> | drift:<s> | <odometry>+floorplan
    model: str = "glocdiff.safetensors"
    depth: str = "depth_rgb.safetensors"
    ablation: bool = False          # weights from --ablations (glocdiff train --ablation ...)
    selection: str | None = None    # PolicyConfig.selection (None: policy_node's)
    use_path: bool = True
    obstacle_memory: int = 0        # PolicyConfig.obstacle_memory (frames)
    diffusion_steps: int = 0        # PolicyConfig.diffusion_steps (0: the model's 10 DDPM steps)
    contacts: bool = False          # collisions remembered as obstacles (Policy.mark_contact)
    contact_map: bool = True        # collisions marked on the floor plan the guidance is planned on (MarkedPlanner),
    contact_depth: float | None = None   # this deep beyond the touched arc (None: planner_node's contact_depth)
    oracle_depth: bool = False      # the simulator's true depth: GlocDiff's choice by clearance (a diagnostic), Map-A*'s obstacles
    backup_distance: float | None = None   # m a wedged robot backs out before its turn (None: navigator_node's)
    seen_marks: bool | None = None  # the predicted depth marked on the plan too (None: planner_node's seen_marks)
    look: str | None = None         # what the camera sees (sim.looks; None: sim_agv_node's look)
    detour_factor: float | None = None   # PlannerConfig.detour_factor (None: planner_node's)
    safety_margin: float | None = None   # PolicyConfig.safety_margin (None: policy_node's)
    num_samples: int | None = None       # PolicyConfig.num_samples, K (None: policy_node's)
    mark_inflation: float | None = None  # PlannerConfig.mark_inflation (None: planner_node's)
    seen_clear_after: int | None = None  # SeenObstacleConfig.clear_after (None: planner_node's seen.clear_after)
    seen_columns: int | None = None      # SeenObstacleConfig.columns (None: planner_node's seen.columns)
    seen_min_hits: int | None = None     # SeenObstacleConfig.min_hits (None: planner_node's seen.min_hits)
    map_clearance: bool | None = None    # PolicyConfig.map_clearance (None: policy_node's)
    obstacle_radius: float | None = None  # m, planner_node obstacle_radius: the window map_clearance reads (None: its)
    obstacles_seen: bool | None = None    # planner_node obstacles_seen: that window holds the seen marks (None: its)
    map_margin: float | None = None       # PolicyConfig.map_margin (None: policy_node's)


# the choice shipped until 2026-12-24: the first sample clear of what the depth shows, the walls
# and marks near the robot not read (policy_node selection: clearance, map_clearance: false;
# planner_node obstacle_radius: 0). Rows logged to compare settings name theirs, so that their
# logs keep their meaning whatever params/ ship
DEPTH_CHOICE = {"selection": "clearance", "map_clearance": False, "obstacle_radius": 0.0}

METHODS = {
    "loc_astar": MethodSpec("loc_astar", "Loc-A* (GT)"),
    "map_astar": MethodSpec("map_astar", "Map-A* (GT)"),
    # the same planner fed the simulator's true depth image: what a depth camera gives it
    "map_astar_true_depth": MethodSpec("map_astar", "Map-A*, true depth (GT)", oracle_depth=True),
    "costmap_astar": MethodSpec("costmap_astar", "Floor plan + LiDAR costmap A* (GT)"),
    "glocdiff": MethodSpec("glocdiff", "GlocDiff (GT)"),
    "glocdiff_nocontacts": MethodSpec("glocdiff", "GlocDiff w/o contact marks: the paper's pipeline (GT)",
                                      contact_map=False),
    "glocdiff_lidar": MethodSpec("glocdiff", "GlocDiff (LiDAR odometry)", pose="lidar"),
    "glocdiff_noise05": MethodSpec("glocdiff", "GlocDiff (GT + U(0, 0.5) m)", pose="noise:0.5"),
    "glocdiff_noise10": MethodSpec("glocdiff", "GlocDiff (GT + U(0, 1.0) m)", pose="noise:1.0"),
    "glocdiff_memory": MethodSpec("glocdiff", "GlocDiff, clearance over 5 frames (GT)", obstacle_memory=5),
    "glocdiff_contact": MethodSpec("glocdiff", "GlocDiff, clearance over 5 frames + contacts (GT)", obstacle_memory=5,
                                   contacts=True),
    # a marked route over twice the floor plan's (and 10 m longer) drops the least certain marks
    # (planner_node detour_factor: 2.0): marks on both sides of a narrow gap can close it
    "glocdiff_detour": MethodSpec("glocdiff", "GlocDiff, marks dropped on a long detour (GT)", detour_factor=2.0),
    # the shipped RGB-D model: its depth cue reads the depth camera (holes, range limits, noise),
    # not RGB (glocdiff train --input depth)
    "glocdiff_rgbd": MethodSpec("glocdiff", "GlocDiff RGB-D (GT)", model="glocdiff_rgbd.safetensors",
                                depth="depth_autoencoder.safetensors"),
    "glocdiff_rgbd_lidar": MethodSpec("glocdiff", "GlocDiff RGB-D (LiDAR odometry)", pose="lidar",
                                      model="glocdiff_rgbd.safetensors", depth="depth_autoencoder.safetensors"),
    # the same with the choice shipped until 2026-12-24 (the first sample clear of the depth)
    "glocdiff_rgbd_depth_choice": MethodSpec("glocdiff", "GlocDiff RGB-D, the first sample clear of the depth (GT)",
                                             model="glocdiff_rgbd.safetensors", depth="depth_autoencoder.safetensors",
                                             **DEPTH_CHOICE),
    "glocdiff_rgbd_lidar_depth_choice": MethodSpec("glocdiff", "GlocDiff RGB-D, the first sample clear of the depth "
                                                   "(LiDAR odometry)", pose="lidar", model="glocdiff_rgbd.safetensors",
                                                   depth="depth_autoencoder.safetensors", **DEPTH_CHOICE),
    # the same before its on-policy round (glocdiff train --input depth --dagger-rounds 0)
    "glocdiff_rgbd_r0": MethodSpec("glocdiff", "GlocDiff RGB-D, no on-policy round (GT)",
                                   model="glocdiff_rgbd_r0.safetensors", depth="depth_autoencoder.safetensors",
                                   ablation=True),
    # the shipped setting again, for rows run on the simulator since its floor render grid changed
    # (1 grey level on 0.35% of the plain look's pixels, and the episodes' outcomes with it)
    "glocdiff_rerun": MethodSpec("glocdiff", "GlocDiff, the first sample clear of the depth, on the current simulator (GT)",
                                 **DEPTH_CHOICE),
    # the choice among the samples also keeps off the floor plan's walls and the planner's marks
    # near the robot (policy_node map_clearance), not only what the current depth shows
    "glocdiff_mapclear": MethodSpec("glocdiff", "GlocDiff, samples kept off walls and marks (GT)", map_clearance=True,
                                    obstacle_radius=2.0, selection="clearance"),
    # the same, kept off the walls and the bumps only (planner_node obstacles_seen: false)
    "glocdiff_mapclear_bumps": MethodSpec("glocdiff", "GlocDiff, samples kept off walls and bumps (GT)",
                                          map_clearance=True, obstacle_radius=2.0, obstacles_seen=False,
                                          selection="clearance"),
    # the shipped setting choosing, of its safe samples, the one nearest the path guidance
    # (policy_node selection: guidance), not the first
    "glocdiff_guided": MethodSpec("glocdiff", "GlocDiff, the safe sample nearest the guidance (GT)", selection="guidance",
                                  map_clearance=False, obstacle_radius=0.0),
    # the same as glocdiff_mapclear, of the safe samples the one nearest the path guidance
    # (policy_node selection: guidance), not the first
    "glocdiff_mapclear_guided": MethodSpec("glocdiff", "GlocDiff, samples kept off walls and marks, nearest the guidance (GT)",
                                           selection="guidance", map_clearance=True, obstacle_radius=2.0),
    # the same as glocdiff_mapclear, kept off them by the planner's inflation alone (map_margin 0)
    # the shipped choice, backing out 0.3 m when wedged before the turn (navigator_node recovery_backup_distance)
    "glocdiff_guided_backup": MethodSpec("glocdiff", "GlocDiff, backing out when wedged, the shipped choice (GT)",
                                         selection="guidance", map_clearance=True, obstacle_radius=2.0,
                                         backup_distance=0.3),
    # the shipped choice, what the depth shows marked from every image column (planner_node seen.columns:
    # 96 of the predicted depth's 96, not 24): fewer bumps on the validation split, none on the
    # record's 500 (docs/results/record-candidates); not adopted
    "glocdiff_seen96": MethodSpec("glocdiff", "GlocDiff, seen marks from every image column (GT)",
                                  selection="guidance", map_clearance=True, obstacle_radius=2.0, seen_columns=96),
    "glocdiff_mapclear_m0": MethodSpec("glocdiff", "GlocDiff, samples kept off walls and marks by the robot's radius (GT)",
                                       map_clearance=True, obstacle_radius=2.0, map_margin=0.0, selection="clearance"),
    "glocdiff_oracle_depth": MethodSpec("glocdiff", "diagnostic: choice by true depth (GT)", oracle_depth=True),
    "glocdiff_ddim5": MethodSpec("glocdiff", "GlocDiff, 5 DDIM steps (GT)", diffusion_steps=5),
    "glocdiff_first": MethodSpec("glocdiff", "GlocDiff, first sample (GT)", selection="first"),
    # wedged, back out 0.3 m before the turn (navigator_node recovery_backup_distance: 0.3)
    "glocdiff_backup": MethodSpec("glocdiff", "GlocDiff, backing out when wedged (GT)", backup_distance=0.3),
    # what the predicted depth shows ahead marked on the plan the guidance comes from (planner_node seen_marks)
    "glocdiff_seen": MethodSpec("glocdiff", "GlocDiff, seen obstacles on the plan (GT)", seen_marks=True),
    # the same episodes in another look (sim.looks): the training data's randomised looks, and
    # the held-out look no training world has (parquet, brick, warm light and shadows, its own camera)
    "glocdiff_look_randomized": MethodSpec("glocdiff", "GlocDiff, randomised looks (GT)", look="randomized"),
    "glocdiff_look_held_out": MethodSpec("glocdiff", "GlocDiff, held-out look (GT)", look="held_out"),
    "glocdiff_nodepth": MethodSpec("glocdiff", "w/o depth: RGB encoder (GT)", model="glocdiff_rgb.safetensors",
                                   depth="rgb_encoder.safetensors", ablation=True, selection="first"),
    "glocdiff_nopath": MethodSpec("glocdiff", "w/o path: goal only (GT)", model="glocdiff_nopath.safetensors",
                                  ablation=True, use_path=False),
    "glocdiff_noperturb": MethodSpec("glocdiff", "w/o perturbation (GT)", model="glocdiff_noperturb.safetensors",
                                     ablation=True),
    "glocdiff_noperturb_noise05": MethodSpec("glocdiff", "w/o perturbation (GT + U(0, 0.5) m)", pose="noise:0.5",
                                             model="glocdiff_noperturb.safetensors", ablation=True),
    "glocdiff_noperturb_noise10": MethodSpec("glocdiff", "w/o perturbation (GT + U(0, 1.0) m)", pose="noise:1.0",
                                             model="glocdiff_noperturb.safetensors", ablation=True),
    # the paper's case for the perturbation: a localization whose error persists, like its VO robot's
    # (sim.pose_sources.DriftingOdometryPose; 0.05 rad/sqrt(m): 0.9 m mean error on the test episodes)
    "glocdiff_drift": MethodSpec("glocdiff", "GlocDiff (drifting odometry)", pose="drift:0.05"),
    "glocdiff_noperturb_drift": MethodSpec("glocdiff", "w/o perturbation (drifting odometry)", pose="drift:0.05",
                                           model="glocdiff_noperturb.safetensors", ablation=True),
    # odometry corrected against the floor plan's walls (localization_node mode floorplan)
    "glocdiff_drift_floorplan": MethodSpec("glocdiff", "GlocDiff (drifting odometry + floor-plan localizer)",
                                           pose="drift:0.05+floorplan"),
    "glocdiff_lidar_floorplan": MethodSpec("glocdiff", "GlocDiff (LiDAR odometry + floor-plan localizer)",
                                           pose="lidar+floorplan"),
    # KISS-ICP started from the wheel odometry's increment (odometry_node motion_prior wheel)
    "glocdiff_lidar_wheel": MethodSpec("glocdiff", "GlocDiff (LiDAR odometry, wheel prior)", pose="lidar_wheel"),
    "glocdiff_lidar_wheel_floorplan": MethodSpec("glocdiff", "GlocDiff (LiDAR odometry, wheel prior + floor-plan "
                                                 "localizer)", pose="lidar_wheel+floorplan"),
    # the paper's robustness noise read as U(0, 1.0) m on each axis: 0.71 m of it persists (AxisNoisePose)
    "glocdiff_axis10": MethodSpec("glocdiff", "GlocDiff (GT + U(0, 1.0) m per axis)", pose="axis:1.0"),
    "glocdiff_noperturb_axis10": MethodSpec("glocdiff", "w/o perturbation (GT + U(0, 1.0) m per axis)",
                                            pose="axis:1.0", model="glocdiff_noperturb.safetensors", ablation=True),
    # a candidate, not an ablation: the shipped recipe trained on the localization's own error
    # (glocdiff train --ablation localization-noise)
    "glocdiff_locnoise": MethodSpec("glocdiff", "GlocDiff trained on localization error (GT)",
                                    model="glocdiff_locnoise.safetensors", ablation=True),
    "glocdiff_locnoise_noise05": MethodSpec("glocdiff", "GlocDiff trained on localization error (GT + U(0, 0.5) m)",
                                            pose="noise:0.5", model="glocdiff_locnoise.safetensors", ablation=True),
    "glocdiff_locnoise_noise10": MethodSpec("glocdiff", "GlocDiff trained on localization error (GT + U(0, 1.0) m)",
                                            pose="noise:1.0", model="glocdiff_locnoise.safetensors", ablation=True),
    # a candidate: the shipped recipe on randomised looks (glocdiff train --look randomized), its
    # weights copied into the ablations folder as glocdiff_dr / depth_dr
    "glocdiff_dr": MethodSpec("glocdiff", "GlocDiff trained on randomised looks (GT)", model="glocdiff_dr.safetensors",
                              depth="depth_dr.safetensors", ablation=True),
    "glocdiff_dr_held_out": MethodSpec("glocdiff", "GlocDiff trained on randomised looks, held-out look (GT)",
                                       model="glocdiff_dr.safetensors", depth="depth_dr.safetensors", ablation=True,
                                       look="held_out"),
    # a candidate: the same, then one round of on-policy data (glocdiff train --dagger-rounds 1), copied
    # into the ablations folder as glocdiff_dr_dagger (its depth network is depth_dr's)
    "glocdiff_dr_dagger": MethodSpec("glocdiff", "GlocDiff, randomised looks + on-policy round (GT)",
                                     model="glocdiff_dr_dagger.safetensors", depth="depth_dr.safetensors",
                                     ablation=True),
    "glocdiff_dr_dagger_held_out": MethodSpec("glocdiff", "GlocDiff, randomised looks + on-policy round, "
                                              "held-out look (GT)", model="glocdiff_dr_dagger.safetensors",
                                              depth="depth_dr.safetensors", ablation=True, look="held_out"),
    # a candidate: the same data (randomised looks and the on-policy round's states), the depth
    # network pre-trained 3x longer (3600 iterations), its features and the policy redone
    "glocdiff_dr_longdepth": MethodSpec("glocdiff", "GlocDiff, randomised looks + on-policy round, 3x depth "
                                        "pre-training (GT)", model="glocdiff_dr_longdepth.safetensors",
                                        depth="depth_dr_long.safetensors", ablation=True),
    # a candidate: the on-policy model's data plus plain-look frames of 40 training worlds (the
    # plain look as one more variation), the policy retrained on depth_dr's features of all
    "glocdiff_dr_plainmix": MethodSpec("glocdiff", "GlocDiff, randomised + plain looks + on-policy round (GT)",
                                       model="glocdiff_dr_plainmix.safetensors", depth="depth_dr.safetensors",
                                       ablation=True),
    "glocdiff_dr_plainmix_seen": MethodSpec("glocdiff", "GlocDiff, randomised + plain looks + on-policy round, "
                                            "seen obstacles on the plan (GT)", model="glocdiff_dr_plainmix.safetensors",
                                            depth="depth_dr.safetensors", ablation=True, seen_marks=True),
    "glocdiff_dr_plainmix_held_out": MethodSpec("glocdiff", "GlocDiff, randomised + plain looks + on-policy round, "
                                                "held-out look (GT)", model="glocdiff_dr_plainmix.safetensors",
                                                depth="depth_dr.safetensors", ablation=True, look="held_out"),
    # a candidate: the shipped model's data plus a second on-policy round driven by the shipped
    # model (glocdiff train --dagger-rounds 2 on the shipped model's data)
    "glocdiff_dr_r2": MethodSpec("glocdiff", "GlocDiff, randomised + plain looks + two on-policy rounds (GT)",
                                 model="glocdiff_dr_r2.safetensors", depth="depth_dr.safetensors", ablation=True),
    # the policy of 2026-12-21 with its depth encoder made look-invariant (glocdiff train --stages
    # invariance): shipped since 2026-12-22, its weights read from the ablations folder, in the
    # plain and the held-out look
    "glocdiff_inv": MethodSpec("glocdiff", "GlocDiff, look-invariant depth encoder (GT)",
                               model="glocdiff_dr_plainmix.safetensors", depth="depth_inv.safetensors", ablation=True,
                               **DEPTH_CHOICE),
    "glocdiff_inv_held_out": MethodSpec("glocdiff", "GlocDiff, look-invariant depth encoder, held-out look (GT)",
                                        model="glocdiff_dr_plainmix.safetensors", depth="depth_inv.safetensors",
                                        ablation=True, look="held_out", **DEPTH_CHOICE),
    # the same choosing among its samples with more room (0.10 m beyond the radius), or among 16
    "glocdiff_inv_margin10": MethodSpec("glocdiff", "GlocDiff, look-invariant depth encoder, 0.10 m margin (GT)",
                                        model="glocdiff_dr_plainmix.safetensors", depth="depth_inv.safetensors",
                                        ablation=True, safety_margin=0.10, **DEPTH_CHOICE),
    "glocdiff_inv_k16": MethodSpec("glocdiff", "GlocDiff, look-invariant depth encoder, K = 16 (GT)",
                                   model="glocdiff_dr_plainmix.safetensors", depth="depth_inv.safetensors",
                                   ablation=True, num_samples=16, **DEPTH_CHOICE),
    # the shipped model with its marks (bumps, seen depth) inflated: a gap beside furniture
    # is planned through only when it is 0.10 m wider than the robot
    "glocdiff_inflate10": MethodSpec("glocdiff", "GlocDiff, marks inflated 0.10 m (GT)", mark_inflation=0.10),
    # ... with its seen marks cleared only by 3 frames that show them free
    "glocdiff_clear3": MethodSpec("glocdiff", "GlocDiff, seen marks cleared after 3 free frames (GT)",
                                  seen_clear_after=3),
}
# the paper's pipeline (no contact marks) for the ablations too: the marks narrow their gaps
for _name in ("glocdiff_nodepth", "glocdiff_noperturb", "glocdiff_noise05", "glocdiff_noperturb_noise05"):
    METHODS[f"{_name}_nocontacts"] = dataclasses.replace(METHODS[_name], contact_map=False,
                                                         label=METHODS[_name].label + ", w/o contact marks")
_DR = ("glocdiff train --look randomized --data data/train_randomized --models runs/randomized --dagger-rounds 0, "
       "then copy its glocdiff.safetensors to glocdiff_dr.safetensors in {ablations} (the file made so: git show "
       "052b4a7:models/randomized/glocdiff.safetensors)")
_LONGDEPTH = ("glocdiff train --data D --models runs/randomized_depth3600 --stages depth,features,policy "
              "--depth-iters 3600, D a folder of data/train_randomized's chunk_*.npz without its feat_*.npy; "
              "then copy its glocdiff.safetensors and depth_rgb.safetensors to glocdiff_dr_longdepth.safetensors "
              "and depth_dr_long.safetensors in {ablations}")
# a missing weights file -> how to make it ({ablations}: the ablations folder)
HINTS = {
    **{f"{name}.safetensors": f"glocdiff train --ablation {ablation} --ablation-dir {{ablations}}"
       for name, ablation in (("glocdiff_rgb", "rgb-encoder"), ("rgb_encoder", "rgb-encoder"),
                              ("glocdiff_nopath", "no-path"), ("glocdiff_noperturb", "no-perturbation"),
                              ("glocdiff_locnoise", "localization-noise"))},
    "glocdiff_rgbd.safetensors": "glocdiff train --input depth",
    "depth_autoencoder.safetensors": "glocdiff train --input depth (--models {ablations} for the ablations folder)",
    "glocdiff_rgbd_r0.safetensors": ("glocdiff train --input depth --dagger-rounds 0 --models D, then copy "
                                     "D/glocdiff_rgbd.safetensors to glocdiff_rgbd_r0.safetensors in {ablations}"),
    "glocdiff_dr.safetensors": _DR,
    "depth_dr.safetensors": ("git show 052b4a7:models/depth_rgb.safetensors > {ablations}/depth_dr.safetensors (the "
                             "depth network shipped until 2026-12-22, before its look-invariant fine-tune)"),
    "glocdiff_dr_dagger.safetensors": ("git show 052b4a7:models/randomized/glocdiff_dagger.safetensors > "
                                       "{ablations}/glocdiff_dr_dagger.safetensors (made by glocdiff train --data "
                                       "data/train_randomized --models runs/randomized --dagger-rounds 1 --plain-worlds 0)"),
    "glocdiff_dr_longdepth.safetensors": _LONGDEPTH,
    "depth_dr_long.safetensors": _LONGDEPTH,
    "glocdiff_dr_plainmix.safetensors": (
        "cp models/glocdiff.safetensors (the shipped policy) to glocdiff_dr_plainmix.safetensors in {ablations}; "
        "it was made so: glocdiff dataset --out data/plain40 --worlds 40 --look plain; a folder D of links to "
        "data/train_randomized's chunk_*.npz and feat_*.npy and to data/plain40's chunks as chunk_plain_*.npz; "
        "glocdiff train --data D --models M --stages features,policy --seed 1, M holding depth_dr.safetensors "
        "as depth_rgb.safetensors; then copy M's glocdiff.safetensors to glocdiff_dr_plainmix.safetensors in "
        "{ablations}"),
    "depth_inv.safetensors": (
        "cp models/depth_rgb.safetensors (the shipped, look-invariant encoder) to depth_inv.safetensors in {ablations}; "
        "it was made so: "
        "a folder M holding models/glocdiff.safetensors and depth_dr.safetensors as depth_rgb.safetensors; glocdiff "
        "train --models M --stages invariance; then M's depth_rgb.safetensors"),
    "glocdiff_dr_r2.safetensors": (
        "a folder D of links to the shipped model's data (glocdiff_dr_plainmix.safetensors' hint) with "
        "data/train_randomized's dagger_round_1.json plus \"plain_worlds\": 40; M holding models/glocdiff.safetensors "
        "and models/depth_rgb.safetensors; glocdiff train --data D --models M --stages dagger --dagger-rounds 2 "
        "--plain-worlds 40; then copy M's glocdiff.safetensors to glocdiff_dr_r2.safetensors in {ablations}"),
}


def weights_for(spec: MethodSpec, models, ablations):
    """(policy weights, depth/RGB encoder weights) of a method; a missing file says how to make it."""
    model = Path(ablations if spec.ablation else models) / spec.model
    depth = Path(ablations if spec.ablation and spec.depth != "depth_rgb.safetensors" else models) / spec.depth
    for f in (model, depth):
        if not f.exists():
            hint = HINTS.get(f.name, "glocdiff train").format(ablations=ablations)
            raise SystemExit(f"eval: {f} is missing (make it with: {hint})")
    return str(model), str(depth)


# the nodes whose parameters the evaluator's loop reads (EvalConfig, the simulator, the controller,
# the planner, the policy: every row reads all five)
EVALUATOR_NODES = ("navigator_node", "controller_node", "sim_agv_node", "planner_node", "policy_node")


# parameters added after rows were logged, at the value that drives as before them: left out of
# settings_digest at that value, so those logs stay resumable; hashed when set otherwise
ADDED_OFF = {"sim_agv_node": {"odom_contact_slip": 0.0}}
# MethodSpec fields added (together) after rows were logged: left out while all are at their
# default, as the rows before them were hashed; rows that set one were hashed with all of them
SPEC_ADDED_OFF = {"seen_columns": None, "seen_min_hits": None}


def settings_digest(method, params_dir=None, overrides=None) -> str:
    """The first 12 hex digits of the sha256 of what a row was set to: its MethodSpec (less its
    label) and every parameter its loop reads (params/, with the graph's --set `overrides`).
    Logged with each episode: a log holds the episodes of one setting, so a default changed in
    params/ starts a new log rather than mixing into an old one."""
    import hashlib
    import json

    from glocdiff_ros.core.settings import read_params

    spec = {k: v for k, v in dataclasses.asdict(METHODS[method]).items() if k != "label"}
    if all(spec[k] == v for k, v in SPEC_ADDED_OFF.items()):
        spec = {k: v for k, v in spec.items() if k not in SPEC_ADDED_OFF}
    params = {n: {**read_params(n, params_dir), **((overrides or {}).get(n) or {})} for n in EVALUATOR_NODES}
    params = {n: {k: v for k, v in values.items() if (k, v) not in ADDED_OFF.get(n, {}).items()}
              for n, values in params.items()}
    text = json.dumps({"method": spec, "params": params}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


_POLICIES: dict = {}


def make_method(name, world, cfg, models, ablations, params_dir=None):
    """The row's navigator on `world`, built with the planner's and the policy's settings from
    params/ (planner.yaml, policy.yaml), as the nodes are; a policy is loaded once per process."""
    from glocdiff_ros.benchmark.method import GlocDiffMethod, LocAStar
    from glocdiff_ros.core.guidance import GuidanceConfig
    from glocdiff_ros.core.planner import PlannerConfig
    from glocdiff_ros.core.settings import PlannerNodeConfig, config_from, read_params

    spec = METHODS[name]
    planner_params = read_params("planner_node", params_dir)
    planner = config_from(PlannerConfig, planner_params)
    if spec.detour_factor is not None:
        planner = dataclasses.replace(planner, detour_factor=spec.detour_factor)
    if spec.mark_inflation is not None:
        planner = dataclasses.replace(planner, mark_inflation=spec.mark_inflation)
    guidance = config_from(GuidanceConfig, planner_params, "guidance.")
    if spec.kind == "loc_astar":
        return LocAStar(world, guidance, planner)
    from glocdiff_ros.core.policy import Policy, PolicyConfig

    model, depth = weights_for(spec, models, ablations)
    base = config_from(PolicyConfig, read_params("policy_node", params_dir))
    # torch: the rows' weights include ablations that have no ONNX export; the two backends
    # give the same waypoints to 1e-5 m (test_onnx.py)
    pc = dataclasses.replace(base, model_path=model, depth_path=depth, threads=1, backend="torch",
                             selection=base.selection if spec.selection is None else spec.selection,
                             jit=spec.kind == "glocdiff", obstacle_memory=spec.obstacle_memory,
                             diffusion_steps=spec.diffusion_steps,
                             safety_margin=base.safety_margin if spec.safety_margin is None else spec.safety_margin,
                             num_samples=base.num_samples if spec.num_samples is None else spec.num_samples,
                             map_clearance=base.map_clearance if spec.map_clearance is None else spec.map_clearance,
                             map_margin=base.map_margin if spec.map_margin is None else spec.map_margin)
    # rows on the same weights and settings share one; weights rewritten in place (a training
    # round) are loaded again
    key = tuple(sorted(dataclasses.asdict(pc).items())) + tuple(os.stat(f).st_mtime_ns for f in (model, depth))
    if key not in _POLICIES:
        _POLICIES[key] = Policy.load(pc)
    policy = _POLICIES[key]
    if spec.kind in ("map_astar", "costmap_astar"):
        import functools

        from glocdiff_ros.benchmark.baselines import ObservedMapAStar
        from glocdiff_ros.core.costmap import depth_obstacle_points

        c = policy.config
        camera = functools.partial(depth_obstacle_points, fov_deg=c.camera_fov_deg, height_m=c.camera_height_m,
                                   forward_m=c.camera_forward_m, min_height=c.obstacle_min_height,
                                   max_range=c.obstacle_max_range)
        sensor = "lidar" if spec.kind == "costmap_astar" else ("true_depth" if spec.oracle_depth else "depth")
        return ObservedMapAStar(world, sensor, cfg, depth_net=policy.depth, camera=camera, guidance=guidance)
    node = config_from(PlannerNodeConfig, planner_params)
    depth_m = node.contact_depth if spec.contact_depth is None else spec.contact_depth
    seen = None
    if (node.seen_marks if spec.seen_marks is None else spec.seen_marks):
        from glocdiff_ros.core.costmap import SeenObstacleConfig

        seen = config_from(SeenObstacleConfig, planner_params, "seen.")
        for field in ("clear_after", "columns", "min_hits"):
            if getattr(spec, f"seen_{field}") is not None:
                seen = dataclasses.replace(seen, **{field: getattr(spec, f"seen_{field}")})
    return GlocDiffMethod(world, policy, cfg, guidance, planner, use_path=spec.use_path, contacts=spec.contacts,
                          contact_map=spec.contact_map and node.contact_marks, oracle_depth=spec.oracle_depth,
                          contact_depth=depth_m, seen=seen,
                          obstacle_radius=node.obstacle_radius if spec.obstacle_radius is None else spec.obstacle_radius,
                          obstacles_seen=node.obstacles_seen if spec.obstacles_seen is None else spec.obstacles_seen,
                          params_dir=params_dir)
