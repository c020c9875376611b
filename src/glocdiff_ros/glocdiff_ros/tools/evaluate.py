"""`glocdiff eval`: closed-loop navigation in the fast evaluator, the paper's protocol.

    glocdiff eval                                      # procedural-test, 50 scenes x 10 episodes, every method
    glocdiff eval --quick                              # 3 scenes x 1 episode (CI size)
    glocdiff eval --split validation --scenes 25 --episodes 2   # where settings are tuned
    glocdiff eval --map my_map.yaml --scenes 5         # any Nav2 map, furnished with seeds 0..4
    glocdiff eval --methods loc_astar,glocdiff         # a subset

    glocdiff eval --out docs/results/procedural-test --compare glocdiff,map_astar   # pair two logged rows

Held-out worlds (generator seeds from 900000), one worker per core, resumable: every episode
is a JSON line in <out>/<method>.jsonl (its pose trace in <method>.traces.jsonl, which only
the plots read); the table (Markdown + CSV) is rebuilt from those. The benchmark's own record,
committed so that a fresh checkout holds it and resumes it, is docs/results/procedural-test.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np

from glocdiff_ros.core.controller import ControllerConfig
from glocdiff_ros.tools.dataset import TEST_FIRST_SEED

# procedural-test: scenes 900000-900099 (the paper's size is the first 50); validation (what
# settings are tuned on, never reported as the benchmark): 900100-900199
VALIDATION_FIRST_SEED = TEST_FIRST_SEED + 100


@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """One row of the table: which navigator, on which pose, with which weights."""
    kind: str                       # loc_astar | map_astar | costmap_astar | glocdiff
    label: str
    pose: str = "gt"                # sim.pose_sources: gt | lidar | noise:<a> | axis:<a> | drift:<s>
    model: str = "glocdiff.safetensors"
    depth: str = "depth_rgb.safetensors"
    ablation: bool = False          # weights from --ablations (glocdiff train --ablation ...)
    selection: str = "clearance"
    use_path: bool = True
    obstacle_memory: int = 0        # PolicyConfig.obstacle_memory (frames)
    diffusion_steps: int = 0        # PolicyConfig.diffusion_steps (0: the model's 10 DDPM steps)
    contacts: bool = False          # collisions remembered as obstacles (Policy.mark_contact)
    contact_map: bool = True        # collisions marked on the floor plan the guidance is planned on (MarkedPlanner;
    contact_depth: float = 0.5      # this deep beyond the touched arc): planner_node's contact_marks, contact_depth
    oracle_depth: bool = False      # diagnostic: the choice by clearance uses the simulator's true depth


METHODS = {
    "loc_astar": MethodSpec("loc_astar", "Loc-A* (GT)"),
    "map_astar": MethodSpec("map_astar", "Map-A* (GT)"),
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
    "glocdiff_oracle_depth": MethodSpec("glocdiff", "diagnostic: choice by true depth (GT)", oracle_depth=True),
    "glocdiff_ddim5": MethodSpec("glocdiff", "GlocDiff, 5 DDIM steps (GT)", diffusion_steps=5),
    "glocdiff_first": MethodSpec("glocdiff", "GlocDiff, first sample (GT)", selection="first"),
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
}
# the paper's pipeline (no contact marks) for the ablations too: the marks narrow their gaps
for _name in ("glocdiff_nodepth", "glocdiff_noperturb", "glocdiff_noise05", "glocdiff_noperturb_noise05"):
    METHODS[f"{_name}_nocontacts"] = dataclasses.replace(METHODS[_name], contact_map=False,
                                                         label=METHODS[_name].label + ", w/o contact marks")
TRAIN_HINT = {"glocdiff_rgb.safetensors": "rgb-encoder", "rgb_encoder.safetensors": "rgb-encoder",
              "glocdiff_nopath.safetensors": "no-path", "glocdiff_noperturb.safetensors": "no-perturbation",
              "glocdiff_locnoise.safetensors": "localization-noise"}


# rows written before --recovery existed: random turns, and episodes stopped at 60 collisions
SESSION3_PROTOCOL = "random (sessions 1-3: episodes stopped at 60 collisions)"
# rows written before session 6 turned for pi/4 s at 1 rad/s (the AGV's acceleration limit made
# that 38 degrees; since, until 45 degrees as navigator_node turns) and drove kp_linear 1.2
TIMED_TURN = "timed pi/4 s (38 degrees)"
RECOVERY_TURN = "until 45 degrees"
# rows written before session 8 ended an episode at the first plan refused from the pose told
# (under pose noise: a reading in a wall); since, the last guidance / holding still, as the nodes
ENDS_EPISODE = "ends the episode"
HOLDS = "last guidance, else hold"


def planning_rule(row) -> str:
    """The refused-plan rule a logged episode ran under. One logged before the rule was recorded
    ran under ENDS_EPISODE; if it succeeded or ran to the time limit it never met a refused plan
    (the first would have ended it at once), so it is the same episode under HOLDS."""
    if "planning_failure" in row:
        return row["planning_failure"]
    from glocdiff_ros.sim.evaluate import EvalConfig

    ran_out = row.get("time", 0.0) >= EvalConfig().max_time - 0.005   # times are logged to 0.01 s
    return HOLDS if row.get("success") or ran_out else ENDS_EPISODE


def contact_marks(spec: MethodSpec):
    """How a row marks collisions on its plan, as its episode logs record it: the depth (m),
    or None (no marks: the baselines, and every row logged before the marks existed)."""
    return spec.contact_depth if spec.kind == "glocdiff" and spec.contact_map else None


def weights_for(spec: MethodSpec, models, ablations):
    """(policy weights, depth/RGB encoder weights) of a method; a missing file says how to make it."""
    model = Path(ablations if spec.ablation else models) / spec.model
    depth = Path(ablations if spec.ablation and spec.depth != "depth_rgb.safetensors" else models) / spec.depth
    for f in (model, depth):
        if not f.exists():
            hint = (f"glocdiff train --ablation {TRAIN_HINT[f.name]} --ablation-dir {ablations}"
                    if f.name in TRAIN_HINT else "glocdiff train")
            raise SystemExit(f"eval: {f} is missing (make it with: {hint})")
    return str(model), str(depth)


def _make_method(name, world, cfg, models, ablations):
    from glocdiff_ros.sim.evaluate import GlocDiffMethod, LocAStar

    spec = METHODS[name]
    if spec.kind == "loc_astar":
        return LocAStar(world)
    from glocdiff_ros.core.policy import Policy, PolicyConfig

    key = (name, models, ablations)
    if key not in _POLICIES:
        model, depth = weights_for(spec, models, ablations)
        pc = PolicyConfig(model_path=model, depth_path=depth, threads=1, selection=spec.selection,
                          jit=spec.kind == "glocdiff", obstacle_memory=spec.obstacle_memory,
                          diffusion_steps=spec.diffusion_steps)
        _POLICIES[key] = Policy.load(pc)
    policy = _POLICIES[key]
    if spec.kind in ("map_astar", "costmap_astar"):
        import functools

        from glocdiff_ros.core.costmap import depth_obstacle_points
        from glocdiff_ros.sim.baselines import ObservedMapAStar

        c = policy.config
        camera = functools.partial(depth_obstacle_points, fov_deg=c.camera_fov_deg, height_m=c.camera_height_m,
                                   forward_m=c.camera_forward_m, min_height=c.obstacle_min_height,
                                   max_range=c.obstacle_max_range)
        return ObservedMapAStar(world, "depth" if spec.kind == "map_astar" else "lidar", cfg,
                                depth_net=policy.depth, camera=camera)
    return GlocDiffMethod(world, policy, cfg, use_path=spec.use_path, contacts=spec.contacts,
                          contact_map=spec.contact_map, oracle_depth=spec.oracle_depth, contact_depth=spec.contact_depth)


_POLICIES: dict = {}


def scene_world(seed, episodes, map_yaml=None):
    """A held-out procedural world (generator seed), or the --map world furnished with this seed."""
    from glocdiff_ros.sim.world import WorldConfig, generate_world, world_from_map

    if map_yaml:
        return world_from_map(map_yaml, furniture_seed=seed, config=WorldConfig(episodes=episodes))
    style = "office" if seed % 3 == 0 else "apartment"
    return generate_world(seed, WorldConfig(style=style, episodes=episodes))


def run_scene(seed, method, episodes, models, out_file=None, map_yaml=None, ablations="runs/ablations", only=None,
              eval_config=None, world=None):
    """Episodes of one scene (all `episodes`, or the indices in `only`) -> JSON-ready rows.
    A world's first k episodes do not depend on how many it has, so runs of different
    sizes share their episodes."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    torch.set_num_threads(1)
    from glocdiff_ros.sim.agv import AgvSim
    from glocdiff_ros.sim.evaluate import EvalConfig, run_episode
    from glocdiff_ros.sim.pose_sources import pose_source

    world = world or scene_world(seed, episodes, map_yaml)
    cfg = eval_config or EvalConfig()
    sim = AgvSim(world)
    m = _make_method(method, world, cfg, models, ablations)
    rows = []
    for i, ep in enumerate(world.episodes[:episodes]):
        if only is not None and i not in only:
            continue
        t0 = time.perf_counter()
        if hasattr(m, "reseed"):
            m.reseed(seed * 1000 + i)
        r = run_episode(world, ep, m, sim, cfg, rng=np.random.default_rng([seed, i]),
                        pose_source=pose_source(METHODS[method].pose))
        rows.append({"scene": seed, "episode": i, "method": method, "success": r.success,
                     "path_length": round(r.path_length, 4), "collisions": r.collisions, "time": round(r.time, 2),
                     "geodesic": r.geodesic, "final_distance": round(r.final_distance, 3), "blocked": r.blocked,
                     "latency_ms": round(r.latency_ms, 2), "pose_error": round(r.pose_error, 3),
                     "wall_s": round(time.perf_counter() - t0, 2),
                     "recovery": cfg.recovery_direction, "turn": RECOVERY_TURN,
                     "kp_linear": ControllerConfig().kp_linear, "contact_marks": contact_marks(METHODS[method]),
                     "planning_failure": HOLDS,
                     "trace": np.round(r.trace[::5], 3).tolist()})
    sim.close()
    return rows


def load_rows(path):
    if not Path(path).exists():
        return []
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def drop_unfinished_line(path) -> bool:
    """A run killed mid-write can leave a log's last line unfinished: cut it, so that the
    scene runs again and the next episode is not appended onto half a line."""
    path = Path(path)
    if not path.exists() or path.stat().st_size == 0:
        return False
    with open(path, "r+b") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":                  # the usual case: nothing more is read
            return False
        f.seek(0)
        f.truncate(f.read().rfind(b"\n") + 1)
    return True


def traces_path(path) -> Path:
    """<method>.jsonl -> <method>.traces.jsonl: the bulky pose traces apart, so that the
    episodes' log stays small enough to commit (the traces are git-ignored)."""
    path = Path(path)
    return path.with_name(path.stem + ".traces.jsonl")


def load_traces(path, rows) -> dict:
    """(scene, episode) -> pose trace, from the side file of the log at path, or from its
    `rows` logged before the split."""
    traces = {(r["scene"], r["episode"]): r["trace"] for r in rows if "trace" in r}
    traces.update({(r["scene"], r["episode"]): r["trace"] for r in load_rows(traces_path(path))})
    return traces


def episode_result(row):
    """A logged episode as the metrics read it."""
    from glocdiff_ros.sim.evaluate import EpisodeResult

    return EpisodeResult(row["success"], row["path_length"], row["collisions"], row["time"], row["geodesic"],
                         row["final_distance"], row["blocked"], row["latency_ms"])


def comparison(out_dir, a, b):
    """`--compare a,b`: a minus b, paired on the episodes both rows of out_dir hold -> Markdown."""
    from glocdiff_ros.sim.evaluate import paired_comparison

    rows = {m: {(r["scene"], r["episode"]): episode_result(r) for r in load_rows(Path(out_dir) / f"{m}.jsonl")}
            for m in (a, b)}
    for m in (a, b):
        if not rows[m]:
            raise SystemExit(f"eval: --compare: {Path(out_dir) / f'{m}.jsonl'} holds no episodes")
    try:
        diffs = paired_comparison(rows[a], rows[b])
    except ValueError:
        raise SystemExit(f"eval: --compare: {a} and {b} share no episode in {out_dir}") from None
    la, lb = (METHODS[m].label if m in METHODS else m for m in (a, b))
    lines = [f"a = {la}, b = {lb}: a minus b on {diffs[0]['episodes']} shared episodes in {diffs[0]['scenes']} "
             "scenes; 95% intervals from resampling scenes", "",
             "| tau_c | SR a-b | SR 95% | SPL a-b | SPL 95% | reached by a only | by b only |", "|" + "---|" * 7]
    for d in diffs:
        lines.append(f"| {d['tau_c']} | {d['SR']:+.1f} | [{d['SR_low']:+.1f}, {d['SR_high']:+.1f}] | "
                     f"{d['SPL']:+.1f} | [{d['SPL_low']:+.1f}, {d['SPL_high']:+.1f}] | {d['a_only']} | {d['b_only']} |")
    text = "\n".join(lines) + "\n"
    (Path(out_dir) / f"compare_{a}_vs_{b}.md").write_text(text)
    return text


def logged_methods(out_dir) -> list[str]:
    """Every row a results folder holds, in the table's order: a run of one row rewrites the
    folder's table with the others still in it."""
    return [m for m in METHODS if (Path(out_dir) / f"{m}.jsonl").exists()]


def table(out_dir, methods):
    """Table I from the per-episode logs: Markdown and CSV in out_dir."""
    from glocdiff_ros.sim.evaluate import summarise

    lines = ["| method | episodes | blocked % | SR@10 | SR@30 | SR@50 | SR@inf | SPL@10 | SPL@30 | SPL@50 | SPL@inf | "
             "collisions | path m | pose error m | latency ms | wall s/episode |", "|" + "---|" * 16]
    csv = ["method,label,episodes,blocked_share,SR@10,SR@30,SR@50,SR@inf,SPL@10,SPL@30,SPL@50,SPL@inf,collisions,"
           "path_length,pose_error_m,latency_ms,wall_s_per_episode"]
    summaries = {}
    worker_s = 0.0
    for m in methods:
        rows = load_rows(Path(out_dir) / f"{m}.jsonl")
        if not rows:
            continue
        worker_s += sum(r.get("wall_s", 0.0) for r in rows)
        s = summarise([episode_result(r) for r in rows])
        s["wall_s"] = float(np.mean([r.get("wall_s", float("nan")) for r in rows]))
        s["pose_error"] = float(np.mean([r.get("pose_error", float("nan")) for r in rows]))   # none before session 9
        summaries[m] = s
        label = METHODS[m].label if m in METHODS else m
        lines.append(f"| {label} | {s['episodes']} | {100 * s['blocked_share']:.0f} | {s['SR@10']:.1f} | "
                     f"{s['SR@30']:.1f} | {s['SR@50']:.1f} | {s['SR@inf']:.1f} | {s['SPL@10']:.1f} | "
                     f"{s['SPL@30']:.1f} | {s['SPL@50']:.1f} | {s['SPL@inf']:.1f} | {s['collisions']:.1f} | "
                     f"{s['path_length']:.1f} | {_cell(s['pose_error'], 2)} | {_cell(s['latency_ms'])} | "
                     f"{_cell(s['wall_s'])} |")
        csv.append(",".join(str(round(v, 4)) if isinstance(v, float) else str(v) for v in
                            [m, f'"{label}"', s["episodes"], s["blocked_share"], s["SR@10"], s["SR@30"], s["SR@50"],
                             s["SR@inf"], s["SPL@10"], s["SPL@30"], s["SPL@50"], s["SPL@inf"], s["collisions"],
                             s["path_length"], s["pose_error"], s["latency_ms"], s["wall_s"]]))
    lines += ["", runtime_line(worker_s)]
    (Path(out_dir) / "table.md").write_text("\n".join(lines) + "\n")
    (Path(out_dir) / "table.csv").write_text("\n".join(csv) + "\n")
    return "\n".join(lines), summaries


def runtime_line(worker_s, workers=2):
    """What the table's episodes cost, from their logged wall times: the benchmark's runtime on
    `workers` cores is this over the workers (world building and model loading not counted)."""
    return (f"Episode time in these logs: {worker_s:.0f} s = {worker_s / 3600:.2f} h on one core, "
            f"{worker_s / 3600 / workers:.2f} h on {workers} workers.")


def _cell(v, digits=1):
    """A figure for the table; '-' where a method has none (no policy, the ground-truth pose, or
    logs from before the figure was logged)."""
    return "-" if not math.isfinite(v) or v == 0 else f"{v:.{digits}f}"


# BGR, told apart on white at a glance (none blue or green): the first rows of a PNG get these
DISTINCT_COLOURS = ((0, 0, 230), (0, 140, 255), (0, 170, 220), (200, 0, 200), (160, 40, 110), (30, 70, 140),
                    (20, 20, 20), (150, 150, 150), (180, 120, 255), (0, 128, 128), (40, 0, 120), (90, 20, 220))


def method_colours(n):
    """n BGR colours, one per method, none alike and none near the plots' own blue (floor-plan
    path) and green (true path): a hand-picked dozen, then hues spread over the rest of the
    wheel (bright, dark, pale, muted), each kept only if it is unlike every colour before it."""
    import cv2

    hues = [h for h in range(0, 180, 10) if not (40 <= h <= 80 or 90 <= h <= 135)]
    shades = [(255, 255), (255, 140), (120, 255), (190, 200), (255, 200), (160, 110)]   # (saturation, value)
    hsv = [(hues[(k * 3) % len(hues)], *shades[k // len(hues)]) for k in range(len(hues) * len(shades))]
    wheel = cv2.cvtColor(np.uint8(hsv).reshape(1, -1, 3), cv2.COLOR_HSV2BGR).reshape(-1, 3)
    colours = list(DISTINCT_COLOURS)
    for c in wheel:
        if all(math.dist(c, d) >= 40 for d in colours):
            colours.append(tuple(int(v) for v in c))
    if n > len(colours):
        raise ValueError(f"method_colours: {n} methods on one PNG; {len(colours)} colours are told apart")
    return colours[:n]


def plot_episodes(out_dir, methods, seeds, episodes, map_yaml=None, count=3, plot_dir=None):
    """One PNG per episode for the first `count` episodes: every method's driven path over
    the world, the floor-plan path and the true shortest path."""
    from glocdiff_ros.sim.topdown import draw_world

    colours = method_colours(len(methods))
    logs = {m: load_rows(Path(out_dir) / f"{m}.jsonl") for m in methods}
    rows = {m: {(r["scene"], r["episode"]): r for r in logs[m]} for m in methods}
    traces = {m: load_traces(Path(out_dir) / f"{m}.jsonl", logs[m]) for m in methods}
    rows = {m: {k: r for k, r in rows[m].items() if k in traces[m]} for m in methods}   # plotted: what was traced
    written = []
    plots = Path(plot_dir) if plot_dir else Path(out_dir) / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    for seed in seeds:
        world = None
        for i in range(episodes):
            if len(written) >= count:
                return written
            if not any((seed, i) in rows[m] for m in methods):
                continue
            world = world or scene_world(seed, episodes, map_yaml)
            td = draw_world(world, i)
            legend, keys = [], []                    # under draw_world's lines: world, episode, blue and green
            for k, m in enumerate(methods):
                r = rows[m].get((seed, i))
                if r is None:
                    continue
                col = colours[k % len(colours)]
                td.path(np.asarray(traces[m][(seed, i)]), col, 2)
                legend.append(f"{METHODS[m].label if m in METHODS else m}: "
                              f"{'success' if r['success'] else 'fail'}, {r['collisions']} coll, "
                              f"{r['path_length']:.1f} m")
                keys.append(col)
            td.text(legend, keys)
            written.append(td.save(plots / f"scene{seed}_ep{i}.png"))
    return written


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff eval", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="procedural-test", choices=["procedural-test", "validation"],
                    help="held-out worlds: procedural-test (generator seeds 900000-900099) or validation "
                         "(900100-900199: tune settings here, report procedural-test)")
    ap.add_argument("--map", help="a Nav2 map YAML: furnished with seeds 0..scenes-1 (out of distribution)")
    ap.add_argument("--quick", action="store_true", help="3 scenes x 1 episode (CI size)")
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--first-scene", type=int, default=0, help="skip this many scenes of the split")
    ap.add_argument("--methods", help="comma-separated; default: all (with --compare: none, nothing is run)")
    ap.add_argument("--compare", metavar="A,B", help="A minus B paired on the episodes both rows of --out hold, "
                    "with 95%% intervals (compare_A_vs_B.md); runs nothing unless --methods names rows to run first")
    ap.add_argument("--models", default="models")
    ap.add_argument("--ablations", default="runs/ablations", help="weights of the ablations")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--plots", type=int, default=3, help="trajectory PNGs for this many episodes")
    ap.add_argument("--plot-dir", help="where the PNGs go (default: <out>/plots); drawn from the pose traces "
                    "in --out, so episodes already run are drawn without running them again")
    ap.add_argument("--recovery", default="escape", choices=["escape", "away", "clockwise", "random", "guided"],
                    help="direction of the 45 degree turn after a collision: away from the side that touched "
                         "and the same way again while the robot is wedged, as navigator_node turns (escape, "
                         "default); always away (away: session 4); always clockwise (clockwise: the paper's "
                         "words); random (sessions 1-3, which also stopped episodes at 60 collisions); guided: toward "
                         "where the plan (contact marked) leads, the evaluator only (the nodes do not yet)")
    ap.add_argument("--out", default="results/eval")
    args = ap.parse_args(argv)
    if args.quick:
        args.scenes, args.episodes = 3, 1
    compare = [m.strip() for m in args.compare.split(",") if m.strip()] if args.compare else []
    if args.compare and len(compare) != 2:
        ap.error(f"--compare takes two methods, A,B; got {args.compare!r}")
    chosen = args.methods if args.methods is not None else "" if compare else ",".join(METHODS)
    methods = [m.strip() for m in chosen.split(",") if m.strip()]
    for m in methods + compare:
        if m not in METHODS:
            ap.error(f"unknown method {m!r}; choose from {', '.join(METHODS)}")
    if not args.map and args.first_scene + args.scenes > VALIDATION_FIRST_SEED - TEST_FIRST_SEED:
        ap.error(f"--split {args.split} has {VALIDATION_FIRST_SEED - TEST_FIRST_SEED} scenes; "
                 f"--first-scene {args.first_scene} --scenes {args.scenes} goes past them")
    if args.map and not Path(args.map).is_file():
        ap.error(f"--map {args.map}: no such file")
    for m in methods:                   # fail before any work when weights are missing
        if METHODS[m].kind != "loc_astar":
            weights_for(METHODS[m], args.models, args.ablations)
    if compare and not methods:                  # runs nothing: pairs what --out already holds
        print(comparison(args.out, *compare))
        return 0
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    first = 0 if args.map else TEST_FIRST_SEED if args.split == "procedural-test" else VALIDATION_FIRST_SEED
    seeds = [first + args.first_scene + i for i in range(args.scenes)]
    t0 = time.time()
    for m in methods:
        path = out / f"{m}.jsonl"
        for log in (path, traces_path(path)):
            if drop_unfinished_line(log):
                print(f"eval: {log}: dropped an unfinished last line (an interrupted run); that episode runs again")
        old = load_rows(path)
        # what a row's episodes were run with, as logged (the value of rows logged before it was): never mixed
        protocol = (("recovery", SESSION3_PROTOCOL, args.recovery, "run with --recovery {}"),
                    ("turn", TIMED_TURN, RECOVERY_TURN, "whose recovery turned {}"),
                    ("kp_linear", 1.2, ControllerConfig().kp_linear, "driven with kp_linear {}"),
                    ("contact_marks", None, contact_marks(METHODS[m]), "run with contact marks {}"),
                    ("planning_failure", planning_rule, HOLDS, "where a refused plan {}"))
        for key, before, now, what in protocol:
            seen = {before(r) if callable(before) else r.get(key, before) for r in old} - {now}
            if seen:
                raise SystemExit(f"eval: {path} holds episodes {what.format(seen.pop())}; use another --out "
                                 f"(this row now: {now})")
        done = {(r["scene"], r["episode"]) for r in old}
        todo = {s: [i for i in range(args.episodes) if (s, i) not in done] for s in seeds}
        todo = {s: left for s, left in todo.items() if left}
        if not todo:
            continue
        with mp.get_context("spawn").Pool(min(args.workers, len(todo))) as pool, open(path, "a") as f, \
                open(traces_path(path), "a") as ft, tqdm(total=len(todo), desc=m, unit="scene") as bar:
            from glocdiff_ros.sim.evaluate import EvalConfig

            cfg = EvalConfig(recovery_direction=args.recovery)
            jobs = [(s, m, args.episodes, args.models, None, args.map, args.ablations, left, cfg)
                    for s, left in todo.items()]
            for rows in pool.imap_unordered(_run_scene_args, jobs):      # a scene's lines in one write each
                traces = [{"scene": r["scene"], "episode": r["episode"], "trace": r.pop("trace")} for r in rows]
                ft.write("".join(json.dumps(t) + "\n" for t in traces))
                ft.flush()
                f.write("".join(json.dumps(r) + "\n" for r in rows))
                f.flush()
                bar.update(1)
    elapsed = time.time() - t0
    text, _ = table(out, logged_methods(out))
    pngs = plot_episodes(out, methods, seeds, args.episodes, args.map, args.plots, args.plot_dir) if args.plots else []
    print(text)
    for png in pngs:
        print(f"eval: trajectories -> {png}")
    if args.plots and not pngs:
        print(f"eval: no trajectory PNGs: {out} holds no pose traces of these episodes (<method>.traces.jsonl "
              "stays where the episodes ran; it is not committed)")
    if compare:
        print(comparison(out, *compare))
    print(f"eval: {elapsed:.0f} s on {args.workers} workers -> {out}/table.md")
    return 0


def _run_scene_args(a):
    return run_scene(*a)


if __name__ == "__main__":
    raise SystemExit(main())
