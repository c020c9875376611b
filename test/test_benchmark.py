"""The benchmark's methods, pose sources, obstacle maps, logs and tables."""
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from glocdiff_ros.core.costmap import ObstacleGrid, ObstacleGridConfig, depth_obstacle_points, scan_points
from glocdiff_ros.sim import fingerprint
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.fingerprint import simulator_digest
from glocdiff_ros.benchmark import logs, methods, plots, runner, tables
from glocdiff_ros.benchmark.episode import EvalConfig, run_episode
from glocdiff_ros.benchmark.method import LocAStar
from glocdiff_ros.sim.pose_sources import LidarOdometryPose, NoisyPose, pose_source
from glocdiff_ros.sim.world import Episode, Furniture, World, WorldConfig, generate_world
from glocdiff_ros.tools import evaluate as cli
from glocdiff_ros.tools.dataset import TEST_FIRST_SEED
from worlds import three_rooms

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ablations(tmp_path_factory):
    """Untrained weights in the ablations' places: the smoke run checks plumbing, not skill."""
    import torch

    from glocdiff_ros.core.model.depth import DepthNet
    from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
    from glocdiff_ros.core.weights import save_module

    folder = tmp_path_factory.mktemp("ablations")
    torch.manual_seed(0)
    for name in ("glocdiff_rgb", "glocdiff_nopath", "glocdiff_noperturb", "glocdiff_locnoise", "glocdiff_dr"):
        save_module(GlocDiffNet(ModelConfig()), folder / f"{name}.safetensors", ModelConfig())
    # an on-policy round retrains the same network: the same untrained weights as its start
    for name in ("glocdiff_dr_dagger", "glocdiff_dr_longdepth", "glocdiff_dr_plainmix", "glocdiff_dr_r2"):
        shutil.copy(folder / "glocdiff_dr.safetensors", folder / f"{name}.safetensors")
    for name in ("rgb_encoder", "depth_dr"):
        save_module(DepthNet(), folder / f"{name}.safetensors", None, {"in_channels": 3, "feature_dim": 256})
    for name in ("depth_dr_long", "depth_inv"):
        shutil.copy(folder / "depth_dr.safetensors", folder / f"{name}.safetensors")
    save_module(DepthNet(in_channels=1), folder / "depth_autoencoder.safetensors", None,
                {"in_channels": 1, "feature_dim": 256})
    save_module(GlocDiffNet(ModelConfig()), folder / "glocdiff_rgbd.safetensors", ModelConfig(), {"depth_input": "depth"})
    shutil.copy(folder / "glocdiff_rgbd.safetensors", folder / "glocdiff_rgbd_r0.safetensors")
    return folder


def small_world():
    return generate_world(31, WorldConfig(size=(8.0, 9.0), episodes=3, min_distance=4.0))


def drive_floorplan_path(world, sim, ep, src, steps, seed=0):
    """Reset sim and the pose source src at ep's start, then drive Loc-A* on the true pose for
    steps control periods: yields (estimate, true pose) after each."""
    from glocdiff_ros.core.controller import ControllerConfig, PDController

    sim.reset(ep.start)
    src.reset(sim, ep.start, np.random.default_rng(seed))
    method, pd = LocAStar(world), PDController(ControllerConfig())
    method.reset(sim, np.asarray(ep.goal))
    src.update(sim)
    for _ in range(steps):
        sim.run(*pd.command(method.plan(sim.pose, 0.0)[1], 0.1), 0.1)
        yield src.update(sim), sim.pose


@pytest.mark.timeout(600)
def test_every_method_runs_two_episodes(ablations):
    world = small_world()
    cfg = EvalConfig(max_time=1.0)
    for method in methods.METHODS:
        rows = runner.run_scene(world.seed, method, 2, str(ROOT / "models"), ablations=str(ablations),
                                eval_config=cfg, world=world)
        assert [r["episode"] for r in rows] == [0, 1], method
        for r in rows:
            assert r["method"] == method and r["time"] > 1.0 and r["path_length"] >= 0.0
            assert r["protocol"] == logs.PROTOCOL and r["loop"] == "fast"
            assert r["simulator"] == simulator_digest(methods.METHODS[method].look)
            assert r["settings"] == methods.settings_digest(method)
            assert len(r["trace"]) >= 2 and r["geodesic"] > 0
        assert any(r["path_length"] > 0.05 for r in rows), f"{method} never moved"
        if methods.METHODS[method].kind == "glocdiff":
            assert all(r["latency_ms"] > 0 for r in rows)


def test_evaluator_is_deterministic_under_a_fixed_seed():
    world = small_world()
    cfg = EvalConfig(max_time=6.0)
    a, b = (runner.run_scene(world.seed, "glocdiff_noise05", 3, str(ROOT / "models"), eval_config=cfg, world=world,
                            only=[0, 1]) for _ in range(2))
    timing = ("wall_s", "latency_ms")
    assert [{k: v for k, v in r.items() if k not in timing} for r in a] == \
        [{k: v for k, v in r.items() if k not in timing} for r in b]


def test_missing_ablation_weights_say_how_to_make_them(tmp_path):
    with pytest.raises(SystemExit, match=r"glocdiff_nopath.safetensors is missing.*--ablation no-path"):
        methods.weights_for(methods.METHODS["glocdiff_nopath"], str(ROOT / "models"), str(tmp_path))
    with pytest.raises(SystemExit, match=r"glocdiff_dr_dagger.safetensors is missing.*--dagger-rounds 1"):
        methods.weights_for(methods.METHODS["glocdiff_dr_dagger"], str(ROOT / "models"), str(tmp_path))
    with pytest.raises(SystemExit, match=r"glocdiff_dr_r2.safetensors is missing.*--dagger-rounds 2"):
        methods.weights_for(methods.METHODS["glocdiff_dr_r2"], str(ROOT / "models"), str(tmp_path))
    with pytest.raises(SystemExit, match=r"glocdiff_dr_longdepth.safetensors is missing.*--depth-iters 3600"):
        methods.weights_for(methods.METHODS["glocdiff_dr_longdepth"], str(ROOT / "models"), str(tmp_path))
    with pytest.raises(SystemExit, match=r"glocdiff_dr_plainmix.safetensors is missing.*cp models/glocdiff.safetensors"):
        methods.weights_for(methods.METHODS["glocdiff_dr_plainmix"], str(ROOT / "models"), str(tmp_path))
    (tmp_path / "glocdiff_dr_plainmix.safetensors").write_bytes(b"")      # its depth network is depth_dr's
    with pytest.raises(SystemExit, match=r"depth_dr.safetensors is missing.*git show 052b4a7:models/depth_rgb.safetensors"):
        methods.weights_for(methods.METHODS["glocdiff_dr_plainmix"], str(ROOT / "models"), str(tmp_path))


def _blocked_corridor():
    """A 10 m x 3 m corridor; a cabinet the floor plan does not show sits on its centre line."""
    w, h, t = 10.0, 3.0, 0.1
    walls = [(0, 0, w, t), (0, h - t, w, h), (0, 0, t, h), (w - t, 0, w, h)]
    block = Furniture("cabinet", "box", 5.0, 1.5, 0.0, (0.4, 0.6), 1.0, (0.5, 0.5, 0.5, 1.0))
    world = World.from_walls(walls, w, h, furniture=[block])
    ep = Episode(start=(1.0, 1.5, 0.0), goal=(9.0, 1.5), geodesic=8.2, euclidean=8.0, floorplan_length=8.0,
                 blocked=True)
    return world, ep


def test_costmap_astar_goes_around_what_the_lidar_sees_and_loc_astar_does_not():
    world, ep = _blocked_corridor()
    cfg = EvalConfig(max_time=40.0, max_collisions=8)
    sim = AgvSim(world)
    loc = run_episode(world, ep, LocAStar(world), sim, cfg)
    from glocdiff_ros.benchmark.baselines import ObservedMapAStar

    costmap = run_episode(world, ep, ObservedMapAStar(world, "lidar", cfg), sim, cfg)
    assert costmap.success and costmap.collisions <= 1
    assert loc.collisions > costmap.collisions


def test_map_astar_on_true_depth_goes_around_what_the_camera_sees():
    import functools

    from glocdiff_ros.benchmark.baselines import ObservedMapAStar
    from glocdiff_ros.core.costmap import depth_obstacle_points

    world, ep = _blocked_corridor()
    cfg = EvalConfig(max_time=40.0, max_collisions=8)
    camera = functools.partial(depth_obstacle_points, fov_deg=90.0, height_m=0.45, forward_m=0.108)
    seen = run_episode(world, ep, ObservedMapAStar(world, "true_depth", cfg, camera=camera), AgvSim(world), cfg)
    blind = run_episode(world, ep, LocAStar(world), AgvSim(world), cfg)
    assert seen.success and seen.collisions <= 1 and blind.collisions > seen.collisions
    with pytest.raises(ValueError, match="camera model"):
        ObservedMapAStar(world, "true_depth", cfg)


def test_obstacle_grid_marks_after_enough_hits_and_merges_with_the_plan():
    plan = three_rooms()
    grid = ObstacleGrid(plan, ObstacleGridConfig(min_hits=2, max_range=3.0))
    v0 = grid.version
    pose = (0.5, 0.0, math.pi / 2)                       # facing +y
    assert grid.add_points(np.array([[1.0, 0.0]]), pose) == 0   # one hit: not yet
    assert grid.add_points(np.array([[1.0, 0.0], [5.0, 0.0]]), pose) == 1   # two: marked; 5 m is out of range
    assert grid.version > v0
    merged = grid.floorplan()
    cell = plan.world_to_cell(np.array([0.5, 1.0]))    # 1 m ahead of a robot facing +y
    assert merged.grid[cell[1], cell[0]] == 100 and plan.grid[cell[1], cell[0]] == 0
    grid.reset()
    assert (grid.floorplan().grid == plan.grid).all()


def test_scan_and_depth_points_land_where_the_obstacle_is():
    ranges = np.full(360, np.inf)
    ranges[0], ranges[90] = 2.0, 1.0                   # ahead and to the left
    pts = scan_points(ranges, 4.0)
    assert np.allclose(pts, [[2.0, 0.0], [0.0, 1.0]], atol=1e-9)
    depth = np.full((96, 96), 1.5, np.float32)         # a wall 1.5 m in front of the camera
    pts = depth_obstacle_points(depth, 90.0, 0.45, 0.108, min_height=0.2)
    assert len(pts) > 0 and np.allclose(pts[:, 0], 1.608)
    assert np.abs(pts[:, 1]).max() <= 1.5 + 1e-6       # within the 90-degree field of view


def test_noisy_pose_is_off_by_at_most_a():
    world = small_world()
    sim = AgvSim(world)
    sim.reset(world.episodes[0].start)
    src = NoisyPose(0.5)
    src.reset(sim, world.episodes[0].start, np.random.default_rng(3))
    errs = [math.dist(src.update(sim)[:2], sim.pose[:2]) for _ in range(200)]
    assert max(errs) <= 0.5 and np.mean(errs) > 0.15
    assert pose_source("noise:1.0").a == 1.0 and pose_source("gt").name == "GT"
    with pytest.raises(ValueError, match="unknown pose source"):
        pose_source("gps")


def test_noise_on_each_axis_is_positive_and_part_of_it_persists():
    """U(0, a) on x and on y: every reading up and to the right of the truth by at most a, the
    mean error about (a/2, a/2); a bad a is refused with its value."""
    world = small_world()
    sim = AgvSim(world)
    sim.reset(world.episodes[0].start)
    src = pose_source("axis:1.0")
    src.reset(sim, world.episodes[0].start, np.random.default_rng(3))
    err = np.array([np.subtract(src.update(sim), sim.pose) for _ in range(400)])
    assert (err[:, :2] >= 0).all() and (err[:, :2] <= 1.0).all() and (err[:, 2] == 0).all()
    assert np.allclose(err[:, :2].mean(0), 0.5, atol=0.05)
    with pytest.raises(ValueError, match="got -1"):
        pose_source("axis:-1")


def test_drifting_odometry_keeps_its_error_and_it_grows_with_the_drive():
    """Unlike U(0, a), one reading's error is nearly the next one's, and it grows with the
    distance driven; s = 0 is exact odometry; a bad s is refused with its value."""
    world = small_world()
    sim = AgvSim(world)
    ep = world.episodes[0]
    thirds, finals, steps = [], [], []
    for seed in range(8):
        errs, off = [], np.zeros(2)
        for est, true in drive_floorplan_path(world, sim, ep, pose_source("drift:0.2"), 60, seed):   # 6 s
            prev, off = off, np.subtract(est[:2], true[:2])
            errs.append(float(np.hypot(*off)))
            steps.append(float(np.hypot(*(off - prev))))   # how much the error moved since the last reading
        assert errs[0] < 0.01                        # starts where the robot is
        thirds.append(errs[19])
        finals.append(errs[-1])
    assert sim.distance > 1.5
    assert np.mean(finals) > 0.05 and np.mean(finals) > 2 * np.mean(thirds)   # grows with the drive
    assert max(steps) < 0.1                          # and does not jump between readings (U(0, 0.3): 0.5)
    exact = pose_source("drift:0")
    sim.reset(ep.start)
    exact.reset(sim, ep.start, np.random.default_rng(0))
    sim.run(0.4, 0.3, 2.0)
    assert math.dist(exact.update(sim)[:2], sim.pose[:2]) < 1e-6
    with pytest.raises(ValueError, match="drift must be a finite s >= 0.*-1"):
        pose_source("drift:-1")


def test_episodes_log_how_far_the_pose_told_was_from_the_truth():
    world = small_world()
    sim = AgvSim(world)
    ep = world.episodes[0]
    cfg = EvalConfig(max_time=5.0)
    gt = run_episode(world, ep, LocAStar(world), sim, cfg)
    noisy = run_episode(world, ep, LocAStar(world), sim, cfg, pose_source=NoisyPose(0.4))
    assert gt.pose_error == 0.0 and 0.1 < noisy.pose_error <= 0.4


@pytest.mark.parametrize("wheel_prior", [False, True])
def test_lidar_odometry_tracks_a_drive_with_turns(wheel_prior):
    world = small_world()
    sim = AgvSim(world)
    ep = world.episodes[0]
    source = LidarOdometryPose(wheel_prior=wheel_prior)
    worst = max(math.dist(est[:2], true[:2])                # 10 s along the floor-plan path
                for est, true in drive_floorplan_path(world, sim, ep, source, 100))
    assert sim.distance > 1.0 and worst < 0.1
    assert (source.wheel is not None and source.wheel.at_last_scan is not None) == wheel_prior


def test_table_and_trajectory_pngs_from_episode_logs(tmp_path):
    world = small_world()
    folder = world.save(tmp_path / "world")
    code = cli.main(["--map", str(folder / "floorplan.yaml"), "--scenes", "1", "--episodes", "1",
                       "--methods", "loc_astar,costmap_astar", "--out", str(tmp_path / "out"), "--plots", "1",
                       "--workers", "1"])
    assert code == 0
    table = (tmp_path / "out" / "table.md").read_text()
    assert "Loc-A* (GT)" in table and "LiDAR costmap A*" in table
    csv = (tmp_path / "out" / "table.csv").read_text().splitlines()
    assert len(csv) == 3 and csv[0].startswith("method,label,episodes")
    rows = [json.loads(line) for line in (tmp_path / "out" / "loc_astar.jsonl").read_text().splitlines()]
    assert len(rows) == 1 and rows[0]["scene"] == 0
    assert "trace" not in rows[0]                  # the log stays small; its trace is in the side file
    traces = [json.loads(line) for line in (tmp_path / "out" / "loc_astar.traces.jsonl").read_text().splitlines()]
    assert [(t["scene"], t["episode"]) for t in traces] == [(0, 0)] and len(traces[0]["trace"]) >= 2
    costmap = [json.loads(line) for line in (tmp_path / "out" / "costmap_astar.jsonl").read_text().splitlines()]
    assert tables.runtime_line(rows[0]["wall_s"] + costmap[0]["wall_s"]) in table   # the runtime, from the logs
    assert tables.runtime_line(7200) == "Episode time in these logs: 7200 s = 2.00 h on one core, 1.00 h on 2 workers."
    pngs = list((tmp_path / "out" / "plots").glob("*.png"))
    assert len(pngs) == 1
    import cv2

    img = cv2.imread(str(pngs[0]))
    assert img is not None and img.shape[0] > 100
    # resumable: a second run finds everything done and runs nothing
    assert cli.main(["--map", str(folder / "floorplan.yaml"), "--scenes", "1", "--episodes", "1",
                       "--methods", "loc_astar", "--out", str(tmp_path / "out"), "--plots", "0"]) == 0
    assert len((tmp_path / "out" / "loc_astar.jsonl").read_text().splitlines()) == 1
    assert "LiDAR costmap A*" in (tmp_path / "out" / "table.md").read_text()   # the folder's other row stays
    # --compare alone runs nothing, even where the split is bigger than the logs: it pairs what is there
    assert cli.main(["--map", str(folder / "floorplan.yaml"), "--scenes", "2", "--episodes", "2", "--plots", "0",
                       "--out", str(tmp_path / "out"), "--compare", "costmap_astar,loc_astar"]) == 0
    compared = (tmp_path / "out" / "compare_costmap_astar_vs_loc_astar.md").read_text()
    assert "1 shared episodes in 1 scenes" in compared and "| inf |" in compared
    assert len((tmp_path / "out" / "loc_astar.jsonl").read_text().splitlines()) == 1
    assert len((tmp_path / "out" / "costmap_astar.jsonl").read_text().splitlines()) == 1
    with pytest.raises(SystemExit):
        cli.main(["--out", str(tmp_path / "out"), "--compare", "loc_astar"])
    assert rows[0]["recovery"] == "escape" and rows[0]["protocol"] == logs.PROTOCOL
    # episodes of another recovery protocol never mix into one table
    with pytest.raises(SystemExit, match="--recovery escape; use another --out"):
        cli.main(["--map", str(folder / "floorplan.yaml"), "--scenes", "1", "--episodes", "1",
                    "--methods", "loc_astar", "--out", str(tmp_path / "out"), "--plots", "0", "--recovery", "random"])


def test_every_row_of_the_full_table_gets_its_own_trajectory_colour():
    """Every row on one PNG: no two alike, none mistaken for the floor-plan (blue) or true (green) path."""
    from glocdiff_ros.sim.topdown import FLOORPLAN_PATH, TRUE_PATH

    colours = plots.method_colours(len(methods.METHODS))
    assert len(colours) == len(methods.METHODS) == len(set(colours))
    assert min(math.dist(a, b) for k, a in enumerate(colours) for b in colours[k + 1:]) >= 40
    import cv2

    def hue(bgr):
        return int(cv2.cvtColor(np.uint8([[bgr]]), cv2.COLOR_BGR2HSV)[0, 0, 0])

    for c in colours:                       # OpenCV hue: 0-180 around the wheel
        for ref in (FLOORPLAN_PATH, TRUE_PATH):
            gap = abs(hue(c) - hue(ref))
            assert min(gap, 180 - gap) >= 30, (c, ref)


def test_trajectory_captions_sit_above_the_map_and_never_cover_a_path():
    """Twelve rows of legend used to be drawn over the world and hid the paths under them."""
    from glocdiff_ros.core.floorplan import FloorPlan
    from glocdiff_ros.sim.topdown import TopDown

    grid = np.zeros((20, 10), np.int8)
    grid[:, 0] = 100
    td = TopDown(FloorPlan(grid, 0.1, (0.0, 0.0, 0.0)), scale=4)
    td.path([(0.1, 0.1), (0.9, 1.9)], (0, 0, 230), 2)
    drawn = td.img.copy()
    long_line = "w/o perturbation (GT + U(0, 1.0) m): success, 10 coll, 36.1 m"
    td.text(["world"], None)
    td.text([long_line, "GlocDiff (GT): fail"], [(0, 0, 230), (200, 0, 200)])
    out = td.image()
    band = out.shape[0] - drawn.shape[0]
    assert band == 3 * TopDown.LINE_PX + 8
    assert np.array_equal(out[band:, :drawn.shape[1]], drawn)          # the map, untouched
    assert out.shape[1] > drawn.shape[1]                               # widened for the long line
    assert (out[band:, drawn.shape[1]:] == 255).all()
    assert (out[:band] != 255).any(axis=2).sum() > 100                 # the caption is there
    key_row = 18 + TopDown.LINE_PX * 2 - 4                            # the third line's colour key
    assert tuple(out[key_row, 16]) == (200, 0, 200)
    with pytest.raises(ValueError, match="2 lines but 1 colour keys"):
        td.text(["a", "b"], [(0, 0, 0)])


def test_episodes_of_an_older_loop_never_mix_into_a_row_but_stay_readable(tmp_path):
    """A log of loop v1 (the evaluator's own loop, before it ran the nodes') is refused before
    any work, and its table row says which loop it ran on."""
    out = tmp_path / "out"
    out.mkdir()
    old = {"scene": 900000, "episode": 0, "method": "loc_astar", "success": True, "recovery": "escape",
           "path_length": 3.0, "collisions": 0, "time": 10.0, "geodesic": 3.0, "final_distance": 0.2,
           "blocked": True, "latency_ms": 0.0}
    (out / "loc_astar.jsonl").write_text(json.dumps(old) + "\n")      # no "protocol": v1
    with pytest.raises(SystemExit, match="loop v1"):
        cli.main(["--scenes", "1", "--episodes", "1", "--methods", "loc_astar", "--out", str(out), "--plots", "0"])
    text, summaries = tables.table(out, ["loc_astar"])
    assert summaries["loc_astar"]["protocol"] == 1 and "| v1 |" in text and "Loop v1:" in text


def test_the_validation_split_is_its_own_worlds(tmp_path):
    assert cli.main(["--split", "validation", "--scenes", "1", "--episodes", "1", "--methods", "loc_astar",
                       "--out", str(tmp_path / "val"), "--plots", "0"]) == 0
    (row,) = logs.load_rows(tmp_path / "val" / "loc_astar.jsonl")
    assert row["scene"] == cli.VALIDATION_FIRST_SEED
    with pytest.raises(SystemExit):                   # procedural-test never reaches into validation
        cli.main(["--first-scene", "90", "--scenes", "20", "--methods", "loc_astar", "--out", str(tmp_path / "t")])


def test_an_interrupted_log_is_cut_at_its_last_whole_line_and_resumed(tmp_path):
    out = tmp_path / "out"
    args = ["--scenes", "1", "--episodes", "1", "--methods", "loc_astar", "--out", str(out), "--plots", "0",
            "--workers", "1"]
    assert cli.main(args) == 0
    assert len((out / "loc_astar.jsonl").read_text().splitlines()) == 1
    assert cli.main(args) == 0                   # done: nothing runs
    assert len((out / "loc_astar.jsonl").read_text().splitlines()) == 1
    # a run killed mid-write left half a line: cut, and that episode runs again after the whole one
    with open(out / "loc_astar.jsonl", "a") as f:
        f.write('{"scene": 900000, "episode": 1, "meth')
    assert cli.main(args[:3] + ["2"] + args[4:]) == 0          # --episodes 2
    rows = logs.load_rows(out / "loc_astar.jsonl")
    assert [(r["scene"], r["episode"]) for r in rows] == [(900000, 0), (900000, 1)]


def test_the_committed_record_is_what_its_table_and_benchmarks_say(tmp_path):
    """docs/results/procedural-test holds the log_files behind docs/BENCHMARKS.md: its table must be
    the one those log_files give (never edited by hand), every episode once, on the split's seeds, with
    no pose traces (those stay local), and each log of one loop version."""
    import shutil

    record = ROOT / "docs" / "results" / "procedural-test"
    log_files = sorted(p for p in record.glob("*.jsonl") if not p.name.endswith(".traces.jsonl"))   # local, ignored
    assert log_files, f"{record}: no episode log_files"
    ignored = (ROOT / ".gitignore").read_text().splitlines()
    assert "*.traces.jsonl" in ignored and "/docs/results/**/plots/" in ignored
    for log in log_files:
        method = log.stem
        assert method in methods.METHODS, f"{log.name}: no such method"
        rows = logs.load_rows(log)
        keys = [(r["scene"], r["episode"]) for r in rows]
        assert len(keys) == len(set(keys)), f"{log.name}: an episode logged twice"
        assert all(TEST_FIRST_SEED <= s < cli.VALIDATION_FIRST_SEED and 0 <= e < 10 for s, e in keys)
        assert all("trace" not in r and r["method"] == method for r in rows)
        assert {r["recovery"] for r in rows} == {"escape"}
        assert len({logs.protocol_of(r) for r in rows}) == 1, f"{log.name}: episodes of two loops"
        shutil.copy(log, tmp_path / log.name)
    text, _ = tables.table(tmp_path, tables.logged_methods(tmp_path))
    assert (record / "table.md").read_text() == text + "\n"
    assert (record / "table.csv").read_text() == (tmp_path / "table.csv").read_text()
    import cv2

    pngs = sorted(p.name for p in (record / "trajectories").glob("*.png"))   # for people to look at
    assert pngs == [f"scene{TEST_FIRST_SEED}_ep{i}.png" for i in range(4)], pngs
    from glocdiff_ros.sim.topdown import TopDown
    band = (2 + len(log_files)) * TopDown.LINE_PX + 8     # draw_world's 2 lines, then one per row of the record
    world = runner.scene_world(TEST_FIRST_SEED, 10, None)
    for name in pngs:
        img = cv2.imread(str(record / "trajectories" / name))
        assert img is not None and img.shape[0] == band + 4 * world.floorplan.height, \
            f"{name}: its caption is not one line for every row of the record"
    published = (ROOT / "docs" / "BENCHMARKS.md").read_text()
    for line in text.splitlines():                   # BENCHMARKS quotes the record's table as it is
        if line.startswith("| ") or line.startswith("Episode time"):
            assert line in published, f"docs/BENCHMARKS.md lacks the record's line: {line}"


def test_every_committed_results_folder_is_what_its_logs_give_and_benchmarks_quotes_it(tmp_path):
    """docs/results/<folder>: each table rebuilt from its episode log_files, never edited by hand,
    and every row of it in docs/BENCHMARKS.md as it is."""
    import shutil

    published = (ROOT / "docs" / "BENCHMARKS.md").read_text()
    folders = sorted(p for p in (ROOT / "docs" / "results").iterdir() if p.is_dir())
    assert {"procedural-test", "axis-noise"} <= {f.name for f in folders}
    for folder in folders:
        copy = tmp_path / folder.name
        copy.mkdir()
        log_files = [p for p in folder.glob("*.jsonl") if not p.name.endswith(".traces.jsonl")]
        assert log_files and all(p.stem in methods.METHODS for p in log_files), folder
        for log in log_files:
            shutil.copy(log, copy / log.name)
        text, _ = tables.table(copy, tables.logged_methods(copy))
        assert (folder / "table.md").read_text() == text + "\n", f"{folder.name}/table.md is not its log_files' table"
        for line in text.splitlines():
            if line.startswith("| ") and not line.startswith("| method") and not line.startswith("|---"):
                assert line in published, f"docs/BENCHMARKS.md lacks {folder.name}'s line: {line}"


def test_agreement_pairs_one_row_across_two_folders_episode_by_episode(tmp_path):
    """--agreement: the graph's episodes against the fast evaluator's, outcome by outcome."""
    def rows(successes, loop):
        return "".join(json.dumps({"scene": 900000, "episode": i, "method": "glocdiff", "success": s,
                                   "path_length": 5.0, "collisions": 1, "time": 30.0, "geodesic": 5.0,
                                   "final_distance": 0.2 if s else 3.0, "blocked": True, "latency_ms": 400.0,
                                   "loop": loop, "outcome": "NONE" if s else "TIMEOUT"}) + "\n"
                       for i, s in enumerate(successes))

    (tmp_path / "graph").mkdir()
    (tmp_path / "fast").mkdir()
    (tmp_path / "graph" / "glocdiff.jsonl").write_text(rows([True, True, False, True], "graph"))
    (tmp_path / "fast" / "glocdiff.jsonl").write_text(rows([True, False, False, True, True], "fast"))
    text = tables.agreement(tmp_path / "graph", tmp_path / "fast", "glocdiff")
    assert "on 4 shared episodes" in text
    assert "SR@inf 75.0 (graph) vs 50.0 (fast): +25.0 points; outcome agrees in 3 of 4 (75%)" in text
    assert "| 900000 | 1 | reached | not reached |" in text and text.count("| 900000 |") == 1
    assert (tmp_path / "graph" / "agreement_glocdiff.md").read_text() == text
    with pytest.raises(SystemExit, match="share no episode"):
        tables.agreement(tmp_path / "graph", tmp_path, "glocdiff")


def test_the_floor_plan_localizer_holds_drifting_odometry_to_the_truth():
    """drift:<s>+floorplan: the same drift, corrected by the scan against the plan's walls,
    stays within centimetres where the drift alone wanders off."""
    world = small_world()
    sim = AgvSim(world)
    ep = world.episodes[0]
    drifting, corrected = [], []
    for seed in range(3):
        for est, true in drive_floorplan_path(world, sim, ep, pose_source("drift:0.1"), 150, seed):
            drifting.append(math.dist(est[:2], true[:2]))
        for est, true in drive_floorplan_path(world, sim, ep, pose_source("drift:0.1+floorplan"), 150, seed):
            corrected.append(math.dist(est[:2], true[:2]))
    assert max(drifting) > 0.1                       # 15 s, 2 m driven: measured 0.043 m mean, 0.108 max
    assert max(corrected) < 0.1 and np.mean(corrected) < 0.6 * np.mean(drifting)   # 0.019, 0.069
    assert "floor-plan localizer" in pose_source("lidar+floorplan").name
    with pytest.raises(ValueError, match="corrects odometry"):
        pose_source("gt+floorplan")


def test_failures_are_sorted_by_what_their_traces_show():
    import math

    import numpy as np

    from glocdiff_ros.benchmark.diagnosis import classify

    goal = np.array([10.0, 0.0])
    to_goal = lambda xy: float(np.linalg.norm(np.asarray(xy) - goal))   # noqa: E731 - an open floor
    far = lambda xy: math.inf                                            # noqa: E731
    near = lambda xy: 0.2                                                # noqa: E731
    t = np.linspace(0.0, 1.0, 241)[:, None]                              # 120 s, a pose every 0.5 s
    closing = np.hstack([9.0 * t, 0 * t])                                # 9 m, still going
    assert classify(closing, 120.0, to_goal, far, near) == "too slow"
    stuck = np.vstack([closing[:100], np.repeat(closing[99:100], 141, axis=0)])
    assert classify(stuck, 120.0, to_goal, near, far) == "wedged at furniture"
    assert classify(stuck, 120.0, to_goal, far, near) == "wedged at a wall or door frame"
    rocking = np.vstack([closing[:100], closing[99] + np.c_[0.7 * (-1.0) ** np.arange(141), np.zeros(141)]])
    assert classify(rocking, 120.0, to_goal, far, far) == "oscillating"
    away = np.hstack([-20.0 * t, 0 * t])                                 # steadily the other way
    assert classify(away, 120.0, to_goal, far, far) == "led the wrong way"


def test_the_path_length_table_says_why_long_routes_fail(tmp_path):
    """SR by true path length, with how far and how fast the misses drove there: a long route
    missed after a detour at a crawl reads as such; failures without a trace are counted, not
    sorted (and need no world)."""
    import json

    from glocdiff_ros.benchmark.diagnosis import diagnose, report

    def row(episode, geodesic, success, path_length, time, collisions):
        return {"scene": 1, "episode": episode, "method": "m", "success": success, "geodesic": geodesic,
                "path_length": path_length, "time": time, "collisions": collisions}
    rows = [row(0, 5.0, True, 5.5, 12.0, 0), row(1, 30.0, True, 33.0, 75.0, 2),
            row(2, 30.0, False, 45.0, 120.0, 10), row(3, 40.0, False, 48.0, 120.0, 6)]
    (tmp_path / "m.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    result = diagnose(tmp_path, "m")
    assert result["failures"] == 2 and result["untraced"] == 2
    short, middle, long = result["bins"]
    assert short["episodes"] == 1 and short["sr"] == 100.0 and short["missed"][0] != short["missed"][0]  # NaN
    assert middle["episodes"] == 0
    assert long["episodes"] == 3 and abs(long["sr"] - 100.0 / 3) < 1e-9 and long["collisions"] == 6.0
    assert long["reached"] == (1.1, 33.0 / 75.0)
    assert abs(long["missed"][0] - (1.5 + 1.2) / 2) < 1e-9 and abs(long["missed"][1] - (45.0 + 48.0) / 240.0) < 1e-9
    text = report(result)
    assert "2 without a pose trace, not sorted" in text
    assert "| over 25 m | 3 | 33.3 | 6.0 | 1.10 | 1.35 | 0.44 | 0.39 |" in text
    assert "| 10-25 m | 0 | - | - | - | - | - | - |" in text


def test_the_simulator_digest_sees_one_grey_level_and_one_millimetre(monkeypatch):
    """The digest logged with each episode changes with one pixel's grey level or a step's
    motion: a log refuses a simulator that would move its episodes."""
    plain = simulator_digest("plain")
    assert len(plain) == 12 and simulator_digest("plain") == plain
    assert simulator_digest("held_out") != plain
    render = AgvSim.render

    def one_grey_level(self):
        rgb, depth = render(self)
        rgb = rgb.copy()
        rgb[0, 0, 0] ^= 1
        return rgb, depth

    fingerprint._digest.cache_clear()
    monkeypatch.setattr(AgvSim, "render", one_grey_level)
    assert simulator_digest("plain") != plain
    monkeypatch.setattr(AgvSim, "render", render)
    step = AgvSim.step

    def a_millimetre_short(self, v, w):
        return step(self, 0.998 * v, w)

    fingerprint._digest.cache_clear()
    monkeypatch.setattr(AgvSim, "step", a_millimetre_short)
    assert simulator_digest("plain") != plain
    monkeypatch.setattr(AgvSim, "step", step)
    fingerprint._digest.cache_clear()
    assert simulator_digest("plain") == plain


def test_a_log_holds_the_episodes_of_one_simulator(tmp_path):
    """A log refuses episodes of another simulator; a comparison across simulators says so."""
    row = {"scene": TEST_FIRST_SEED, "episode": 0, "protocol": 2, "loop": "fast", "recovery": "escape",
           "success": True, "path_length": 10.0, "geodesic": 9.0, "collisions": 0, "time": 20.0,
           "final_distance": 0.2, "blocked": False, "latency_ms": 5.0}
    log = tmp_path / "glocdiff.jsonl"
    log.write_text(json.dumps({**row, "simulator": "aaaaaaaaaaaa"}) + "\n" + json.dumps({**row, "episode": 1}) + "\n")
    assert len(runner.check_log(log, "escape", simulator="aaaaaaaaaaaa")) == 2    # logged before digests: any
    with pytest.raises(SystemExit, match="other simulator .digest aaaaaaaaaaaa; this run's: bbbbbbbbbbbb"):
        runner.check_log(log, "escape", simulator="bbbbbbbbbbbb")
    other = tmp_path / "map_astar.jsonl"
    other.write_text(json.dumps({**row, "simulator": "aaaaaaaaaaaa"}) + "\n")
    assert "simulator" not in tables.comparison(tmp_path, "glocdiff", "map_astar")
    other.write_text(json.dumps({**row, "simulator": "bbbbbbbbbbbb"}) + "\n")
    assert "a ran on simulator aaaaaaaaaaaa, b on bbbbbbbbbbbb" in tables.comparison(tmp_path, "glocdiff", "map_astar")
    other.write_text(json.dumps({**row, "episode": 1, "simulator": "aaaaaaaaaaaa"}) + "\n")
    assert "a ran on simulator unrecorded, b on aaaaaaaaaaaa" in tables.comparison(tmp_path, "glocdiff", "map_astar")


def test_a_log_holds_the_episodes_of_one_setting(tmp_path):
    """A default changed in params/ (or a graph's --set) changes every row's settings digest
    that reads it, and a log refuses episodes of the old setting."""
    import shutil

    params = tmp_path / "params"
    shutil.copytree(ROOT / "params", params)
    shipped = methods.settings_digest("glocdiff", params)
    assert len(shipped) == 12 and shipped == methods.settings_digest("glocdiff", ROOT / "params")
    assert methods.settings_digest("glocdiff_lidar", params) != shipped        # its spec names another pose
    assert methods.settings_digest("glocdiff_guided", params) != shipped       # its spec names another selection
    policy = params / "policy.yaml"
    text = policy.read_text()
    now = re.search(r"^    selection: (\w+)", text, re.M).group(1)
    other = "first" if now != "first" else "clearance"
    flipped = {"policy_node": {"selection": other}}
    assert methods.settings_digest("glocdiff", params, flipped) != shipped
    policy.write_text(text.replace(f"selection: {now}", f"selection: {other}"))
    edited = methods.settings_digest("glocdiff", params)
    assert edited not in (shipped, methods.settings_digest("glocdiff_guided", ROOT / "params"))
    assert edited == methods.settings_digest("glocdiff", ROOT / "params", flipped)
    log = tmp_path / "glocdiff.jsonl"
    row = {"scene": TEST_FIRST_SEED, "episode": 0, "protocol": 2, "loop": "fast", "recovery": "escape"}
    log.write_text(json.dumps({**row, "settings": shipped}) + "\n" + json.dumps({**row, "episode": 1}) + "\n")
    assert len(runner.check_log(log, "escape", settings=shipped)) == 2      # a row logged before digests: any
    with pytest.raises(SystemExit, match=f"other settings .digest {shipped}; this run's: {edited}.: the row's param"):
        runner.check_log(log, "escape", settings=edited)


def test_a_parameter_added_at_its_off_value_leaves_the_logs_before_it_resumable(tmp_path):
    from glocdiff_ros.core.settings import params_with

    params = tmp_path / "params"
    shutil.copytree(ROOT / "params", params)
    shipped = methods.settings_digest("glocdiff", params)
    sim = params / "sim_agv.yaml"
    sim.write_text("".join(line for line in sim.read_text().splitlines(True) if "odom_contact_slip" not in line))
    assert methods.settings_digest("glocdiff", params) == shipped       # as logged before the parameter was
    slipping = params_with({"sim_agv_node": {"odom_contact_slip": 0.5}}, tmp_path / "slip", ROOT / "params")
    assert methods.settings_digest("glocdiff", slipping) != shipped


def test_a_method_field_added_at_its_default_leaves_the_logs_before_it_resumable(tmp_path):
    """The record's LiDAR row with the wheel prior was logged before MethodSpec had seen_columns
    and seen_min_hits: at their default (None) they leave its digest as logged; a row logged
    with one of them set (glocdiff_seen96) keeps its own. Both on the parameters they ran with
    (seen marks from 24 columns)."""
    from glocdiff_ros.core.settings import params_with

    results = ROOT / "docs" / "results"
    then = params_with({"planner_node": {"seen.columns": 24}}, tmp_path / "then", ROOT / "params")
    for log in (results / "procedural-test" / "glocdiff_lidar_wheel.jsonl",
                results / "record-candidates" / "glocdiff_seen96.jsonl"):
        logged = {r["settings"] for r in logs.load_rows(log)}
        assert logged == {methods.settings_digest(log.stem, then)}, log.name
    assert methods.METHODS["glocdiff_lidar_wheel"].seen_columns is None
    assert methods.settings_digest("glocdiff_seen96", then) != methods.settings_digest("glocdiff", then)


def test_eval_set_runs_the_fast_loop_on_the_parameters_given(tmp_path, capsys):
    """--set without --graph: the workers read the overridden files; the rows log their digest."""
    folder = small_world().save(tmp_path / "world")
    base = ["--map", str(folder / "floorplan.yaml"), "--scenes", "1", "--episodes", "1", "--plots", "0",
            "--workers", "1", "--methods", "costmap_astar"]
    assert cli.main(base + ["--out", str(tmp_path / "as_is")]) == 0
    assert cli.main(base + ["--out", str(tmp_path / "slow"), "--set", "controller_node.max_linear=0.2"]) == 0
    as_is, = logs.load_rows(tmp_path / "as_is" / "costmap_astar.jsonl")
    slow, = logs.load_rows(tmp_path / "slow" / "costmap_astar.jsonl")
    assert slow["settings"] != as_is["settings"]
    assert slow["path_length"] <= 0.2 * slow["time"] + 0.01           # driven at 0.2 m/s at most
    assert as_is["path_length"] > 0.3 * as_is["time"]                  # where params/ drive faster
    with pytest.raises(SystemExit, match="other settings"):              # a log holds one setting
        cli.main(base + ["--out", str(tmp_path / "as_is"), "--episodes", "2", "--set", "controller_node.max_linear=0.2"])
    with pytest.raises(SystemExit):
        cli.main(base + ["--out", str(tmp_path / "bad"), "--set", "controller_node.max_speed=0.2"])
    assert "controller_node has no parameter 'max_speed'" in capsys.readouterr().err
    with pytest.raises(SystemExit):                                      # a node the fast loop does not read
        cli.main(base + ["--out", str(tmp_path / "bad"), "--set", "odometry_node.motion_prior=wheel"])
    assert "does not read that node's parameters" in capsys.readouterr().err


def test_a_log_holds_the_episodes_of_one_model(tmp_path):
    """Episodes carry their weights' digest; a log refuses episodes of other weights (a model
    file replaced since), so a row never mixes two models."""
    (tmp_path / "glocdiff_dr_plainmix.safetensors").write_bytes(b"policy")
    (tmp_path / "depth_dr.safetensors").write_bytes(b"depth")
    a = runner.weights_digest("glocdiff_dr_plainmix", str(ROOT / "models"), str(tmp_path))
    (tmp_path / "glocdiff_dr_plainmix.safetensors").write_bytes(b"policy, retrained")
    b = runner.weights_digest("glocdiff_dr_plainmix", str(ROOT / "models"), str(tmp_path))
    assert len(a) == len(b) == 12 and a != b
    assert runner.weights_digest("loc_astar", str(ROOT / "models"), str(tmp_path)) is None
    log = tmp_path / "glocdiff_dr_plainmix.jsonl"
    row = {"scene": TEST_FIRST_SEED, "episode": 0, "protocol": 2, "loop": "fast", "recovery": "escape"}
    log.write_text(json.dumps({**row, "weights": a}) + "\n" + json.dumps({**row, "episode": 1}) + "\n")
    assert len(runner.check_log(log, "escape", weights=a)) == 2      # a row logged before digests: any
    with pytest.raises(SystemExit, match=f"other weights .digest {a}; this run's: {b}"):
        runner.check_log(log, "escape", weights=b)
