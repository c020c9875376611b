"""Runs rows of the benchmark into a results folder: one worker per core, resumable, every
episode a JSON line in <out>/<method>.jsonl (pose trace in <method>.traces.jsonl)."""
from __future__ import annotations

import dataclasses
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np

from glocdiff_ros.benchmark.logs import PROTOCOL, drop_unfinished_line, load_rows, protocol_of, traces_path
from glocdiff_ros.benchmark.methods import METHODS, make_method, settings_digest, weights_for
from glocdiff_ros.benchmark.splits import SPLITS, split_of
from glocdiff_ros.sim.fingerprint import simulator_digest


def scene_world(seed, episodes, map_yaml=None):
    """A held-out procedural world (generator seed; its split says what kind), or the --map
    world furnished with this seed."""
    from glocdiff_ros.sim.world import WorldConfig, generate_world, world_from_map

    if map_yaml:
        return world_from_map(map_yaml, furniture_seed=seed, config=WorldConfig(episodes=episodes))
    split = split_of(seed) or SPLITS["procedural-test"]
    return generate_world(seed, split.world_config(seed, episodes))


def scene_config(cfg, seed, map_yaml=None):
    """The protocol for a scene: its split's time limit (a --map scene keeps the run's: the fixed
    one unless --time-per-metre)."""
    split = None if map_yaml else split_of(seed)
    if split is None or cfg.time_per_metre == split.time_per_metre:
        return cfg
    return dataclasses.replace(cfg, time_per_metre=split.time_per_metre)


def episode_row(seed, i, method, r, wall_s, cfg, loop="fast", look="plain") -> dict:
    """One logged episode (the same fields from the fast evaluator and from the graph)."""
    return {"scene": seed, "episode": i, "method": method, "success": bool(r.success),
            "path_length": round(r.path_length, 4), "collisions": int(r.collisions), "time": round(r.time, 2),
            "geodesic": r.geodesic, "final_distance": round(r.final_distance, 3), "blocked": bool(r.blocked),
            "latency_ms": round(r.latency_ms, 2), "pose_error": round(r.pose_error, 3), "wall_s": round(wall_s, 2),
            "protocol": PROTOCOL, "loop": loop, "recovery": cfg.recovery_direction,
            **({"policy_latency": cfg.policy_latency} if cfg.policy_latency else {}),
            **({"look": look} if look != "plain" else {}),
            **({"time_limit": round(cfg.time_limit(r.geodesic), 1), "time_per_metre": cfg.time_per_metre}
               if cfg.time_per_metre else {}),
            "trace": np.round(np.asarray(r.trace)[::5], 3).tolist()}


def run_scene(seed, method, episodes, models, map_yaml=None, ablations="runs/ablations", only=None,
              eval_config=None, world=None, params_dir=None):
    """Episodes of one scene (all `episodes`, or the indices in `only`) -> JSON-ready rows.
    A world's first k episodes do not depend on how many it has, so runs of different
    sizes share their episodes."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    torch.set_num_threads(1)
    from glocdiff_ros.benchmark.episode import EvalConfig, run_episode
    from glocdiff_ros.core.controller import ControllerConfig
    from glocdiff_ros.core.settings import node_config
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.pose_sources import pose_source

    world = world or scene_world(seed, episodes, map_yaml)
    cfg = scene_config(eval_config or EvalConfig.from_params(params_dir), seed, map_yaml)
    if METHODS[method].backup_distance is not None:
        cfg = dataclasses.replace(cfg, recovery=dataclasses.replace(cfg.recovery,
                                                                    backup_distance=METHODS[method].backup_distance))
    sim_config = node_config("sim_agv_node", SimConfig, params_dir)
    if METHODS[method].look is not None:
        sim_config = dataclasses.replace(sim_config, look=METHODS[method].look)
    sim = AgvSim(world, sim_config)
    controller = node_config("controller_node", ControllerConfig, params_dir)
    m = make_method(method, world, cfg, models, ablations, params_dir)
    digest = weights_digest(method, models, ablations)     # of the files as this worker read them
    simulator = simulator_digest(METHODS[method].look, params_dir)   # of the simulator as this worker runs it
    settings = settings_digest(method, params_dir)                    # of params/ as this worker read it
    rows = []
    for i, ep in enumerate(world.episodes[:episodes]):
        if only is not None and i not in only:
            continue
        t0 = time.perf_counter()
        if hasattr(m, "reseed"):
            m.reseed(seed * 1000 + i)
        sim.randomize_look(i)
        r = run_episode(world, ep, m, sim, cfg, controller, rng=np.random.default_rng([seed, i]),
                        pose_source=pose_source(METHODS[method].pose))
        rows.append(episode_row(seed, i, method, r, time.perf_counter() - t0, cfg, look=sim_config.look))
        rows[-1]["simulator"] = simulator
        rows[-1]["settings"] = settings
        if digest:
            rows[-1]["weights"] = digest
    sim.close()
    return rows


def _run_scene_args(a):
    return run_scene(*a)


class RaySceneRunner:
    """A scene_runner for run_rows: run_scene as Ray tasks (glocdiff_ros.ray_tasks), the fast
    evaluator's rows, yielded in the order of the jobs."""

    loop = "fast"

    def __init__(self, address: str = "local", workers: int | None = None):
        from glocdiff_ros.ray_tasks import start

        start(address, workers)

    def __call__(self, jobs):
        from glocdiff_ros.ray_tasks import ordered_map

        def absolute(job):     # a worker's working directory is not the driver's
            s, m, episodes, models, map_yaml, ablations, left, cfg, world, params_dir = job
            return (s, m, episodes, str(Path(models).absolute()), map_yaml and str(Path(map_yaml).absolute()),
                    str(Path(ablations).absolute()), left, cfg, world, params_dir and str(Path(params_dir).absolute()))

        return ordered_map(run_scene, [absolute(j) for j in jobs])


def weights_digest(method, models, ablations) -> str | None:
    """The first 12 hex digits of the sha256 of what a row learned: a policy's weights and its
    depth or RGB encoder's, a predicted-depth costmap's depth network; None for a row that
    learned nothing. Logged with each episode: a log holds the episodes of one model."""
    import hashlib

    spec = METHODS[method]
    if spec.kind == "glocdiff":
        files = weights_for(spec, models, ablations)
    elif spec.kind == "map_astar" and not spec.oracle_depth:
        files = weights_for(spec, models, ablations)[1:]
    else:
        return None
    h = hashlib.sha256()
    for f in files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()[:12]


def check_digest(path, old, field: str, value: str | None, what: str):
    """A log's rows (`old`) carry this run's `field` digest (rows logged before that digest was: any);
    `what` says what changed when they do not."""
    if value is None:
        return
    others = {r[field] for r in old if r.get(field)} - {value}
    if others:
        raise SystemExit(f"eval: {path} holds episodes of other {field} (digest {others.pop()}; this run's: "
                         f"{value}): {what}, and its episodes would not pair with this run's. Use another --out, "
                         "or move that log aside")


def check_weights(path, old, weights: str | None):
    """A log's rows are of this run's weights_digest."""
    check_digest(path, old, "weights", weights, "the model files changed since")


def check_simulator(path, old, simulator: str | None):
    """A log's rows ran on this run's simulator (simulator_digest): one grey level on a few
    pixels moves single episodes."""
    check_digest(path, old, "simulator", simulator, "what the simulator renders or does changed since "
                 "(code, params/sim_agv.yaml, or a --set of sim_agv_node)")


def check_settings(path, old, settings: str | None):
    """A log's rows ran with this run's settings (settings_digest): a default changed in params/
    starts a new log rather than mixing into the old one."""
    check_digest(path, old, "settings", settings, "the row's parameters in params/ (or its --set) changed since")


def check_log(path, recovery: str, loop: str = "fast", policy_latency: float = 0.0, seeds=None,
              time_per_metre: float | None = None, weights: str | None = None, simulator: str | None = None,
              settings: str | None = None):
    """A log may be appended to only by the loop, settings and weights its episodes ran with,
    and only with scenes of the split its episodes are of (a split has its own worlds and time
    limit). time_per_metre: a --map run's time limit (a split's is its own), which its log's
    rows share. weights, simulator, settings: this run's weights_digest, simulator_digest and
    settings_digest (rows logged before digests were: any)."""
    old = load_rows(path)
    check_weights(path, old, weights)
    check_simulator(path, old, simulator)
    check_settings(path, old, settings)
    if time_per_metre is not None:
        rates = {float(r.get("time_per_metre", 0.0)) for r in old} - {float(time_per_metre)}
        if rates:
            raise SystemExit(f"eval: {path} holds episodes run with --time-per-metre {rates.pop():g} (this run: "
                             f"{time_per_metre:g}); use another --out")
    if seeds is not None:
        def split(seed):
            return getattr(split_of(seed), "name", "no split")

        mixed = {split(r["scene"]) for r in old} - {split(s) for s in seeds}
        if mixed:
            raise SystemExit(f"eval: {path} holds episodes of the {mixed.pop()} split (this run: "
                             f"{', '.join(sorted({split(s) for s in seeds}))}); use another --out")
    latencies = {r.get("policy_latency", 0.0) for r in old} - {policy_latency}
    if latencies:
        raise SystemExit(f"eval: {path} holds episodes run with --policy-latency {latencies.pop()} (this run: "
                         f"{policy_latency}); use another --out")
    drivers = {r.get("loop", "fast") for r in old} - {loop}
    if drivers:
        raise SystemExit(f"eval: {path} holds episodes driven by the {drivers.pop()} loop (this run: {loop}); "
                         "use another --out")
    versions = {protocol_of(r) for r in old} - {PROTOCOL}
    if versions:
        raise SystemExit(f"eval: {path} holds episodes of loop v{versions.pop()} (this one is v{PROTOCOL}); "
                         "use another --out, or move that log aside")
    seen = {r.get("recovery") for r in old} - {recovery}
    if seen:
        raise SystemExit(f"eval: {path} holds episodes run with --recovery {seen.pop()}; use another --out "
                         f"(this run: {recovery})")
    return old


def run_rows(out, methods, seeds, episodes, models, ablations, workers, recovery="escape", map_yaml=None,
             scene_runner=None, policy_latency: float = 0.0, time_per_metre: float = 0.0, params_dir=None):
    """Every method's missing episodes of `seeds` into out/<method>.jsonl, a scene a job.
    scene_runner(jobs) -> iterator of row lists (default: a pool of `workers` processes running
    the fast evaluator); rows are written as each scene completes, so a killed run resumes.
    time_per_metre: a --map run's episodes get max(120 s, time_per_metre x shortest path).
    params_dir: the parameter files the fast evaluator reads (default: params/)."""
    from tqdm import tqdm

    from glocdiff_ros.benchmark.episode import EvalConfig

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = EvalConfig.from_params(params_dir, recovery_direction=recovery, policy_latency=float(policy_latency),
                                 time_per_metre=float(time_per_metre) if map_yaml else 0.0)
    for m in methods:
        path = out / f"{m}.jsonl"
        for log in (path, traces_path(path)):
            if drop_unfinished_line(log):
                print(f"eval: {log}: dropped an unfinished last line (an interrupted run); that episode runs again")
        loop = "fast" if scene_runner is None else getattr(scene_runner, "loop", "graph")
        old = check_log(path, recovery, loop, cfg.policy_latency, None if map_yaml else seeds,
                        cfg.time_per_metre if map_yaml else None)
        done = {(r["scene"], r["episode"]) for r in old}
        todo = {s: [i for i in range(episodes) if (s, i) not in done] for s in seeds}
        todo = {s: left for s, left in todo.items() if left}
        if not todo:
            continue
        digest = weights_digest(m, models, ablations)
        check_weights(path, old, digest)
        simulator = simulator_digest(METHODS[m].look, params_dir)
        check_simulator(path, old, simulator)
        settings = settings_digest(m, params_dir, overrides=getattr(scene_runner, "overrides", None))
        check_settings(path, old, settings)
        jobs = [(s, m, episodes, models, map_yaml, ablations, left, cfg, None, params_dir) for s, left in todo.items()]
        with open(path, "a") as f, open(traces_path(path), "a") as ft, tqdm(total=len(todo), desc=m, unit="scene") as bar:
            if scene_runner is None:
                pool = mp.get_context("spawn").Pool(min(workers, len(todo)))
                results = pool.imap_unordered(_run_scene_args, jobs)
            else:
                pool, results = None, scene_runner(jobs)
            try:
                for rows in results:          # a scene's lines in one write each
                    changed = {r.get("weights") for r in rows} - {digest, None}
                    if changed:
                        raise SystemExit(f"eval: {m}'s weights changed during this run (digest {changed.pop()}, "
                                         f"{digest} at its start); that scene's episodes are not logged")
                    ran_on = {r.get("simulator") for r in rows} - {simulator, None}
                    if ran_on:
                        raise SystemExit(f"eval: {m}'s worker ran simulator {ran_on.pop()} (this run's: {simulator}); "
                                         "that scene's episodes are not logged")
                    moved = {r.get("settings") for r in rows} - {settings, None}
                    if moved:
                        raise SystemExit(f"eval: {m}'s parameters changed during this run (digest {moved.pop()}, "
                                         f"{settings} at its start); that scene's episodes are not logged")
                    traces = [{"scene": r["scene"], "episode": r["episode"], "trace": r.pop("trace")} for r in rows]
                    for r in rows:
                        r.setdefault("simulator", simulator)   # the graph's rows: the simulator of this tree
                        r.setdefault("settings", settings)     # and its parameters, with its --set
                        if digest:
                            r.setdefault("weights", digest)    # the graph's rows: the files it was given
                    ft.write("".join(json.dumps(t) + "\n" for t in traces))
                    ft.flush()
                    f.write("".join(json.dumps(r) + "\n" for r in rows))
                    f.flush()
                    bar.update(1)
            finally:
                if pool is not None:
                    pool.terminate()
                    pool.join()
