"""Industrial worlds (warehouses, depots) and their split: the layouts, the seeds, the time limit."""
import dataclasses

import numpy as np
import pytest

from glocdiff_ros.benchmark.episode import EvalConfig, run_episode
from glocdiff_ros.benchmark.method import LocAStar
from glocdiff_ros.benchmark.runner import episode_row, scene_config, scene_world
from glocdiff_ros.benchmark.splits import SPLITS, split_of
from glocdiff_ros.core.errors import GlocDiffError
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.world import World, WorldConfig, generate_world


@pytest.mark.parametrize("style", ["warehouse", "depot"])
def test_an_industrial_world_has_its_structures_on_the_floor_plan_and_reachable_episodes(style):
    cfg = WorldConfig(style=style, size=(22.0, 26.0), episodes=3, min_distance=8.0, on_path_furniture=4)
    world = generate_world(7, cfg)
    inner = world.walls[4:]                                      # past the four outer walls
    assert len(inner) >= (3 if style == "warehouse" else 4)
    w, h = world.floorplan.size_m
    assert min(w, h) >= 22.0 - 0.1 and max(w, h) <= 26.0 + 0.1
    sides = inner[:, 2:] - inner[:, :2]
    if style == "warehouse":                                     # racks: long, 1.0-2.2 m deep
        assert (sides.max(axis=1) > 2.0).all() and ((sides.min(axis=1) >= 1.0) & (sides.min(axis=1) <= 2.2)).sum() >= 3
    else:                                                        # pillars: 0.4-0.7 m squares
        assert (np.isclose(sides[:, 0], sides[:, 1]) & (sides[:, 0] >= 0.4) & (sides[:, 0] <= 0.7)).sum() >= 4
    for x0, y0, x1, y1 in inner:                                 # each is occupied on the floor plan
        cell = world.floorplan.world_to_cell(np.array([[(x0 + x1) / 2, (y0 + y1) / 2]]))[0]
        assert world.floorplan.grid[cell[1], cell[0]] == 100
    assert len(world.episodes) == 3 and all(e.geodesic >= e.euclidean - 1e-6 >= 8.0 - 1e-6 for e in world.episodes)
    again = generate_world(7, cfg)
    assert np.array_equal(again.walls, world.walls) and again.episodes == world.episodes


def test_an_industrial_world_too_small_for_its_racks_is_refused_by_name():
    for size in ((8.0, 12.0), (15.0, 25.0)):                        # 15-25 m: some seeds would draw 16 x 17
        with pytest.raises(GlocDiffError, match=r"warehouse worlds need sides of at least 20 m.*got \(8.0, 12.0\)"
                           if size[0] == 8.0 else "warehouse worlds need sides of at least 20 m"):
            generate_world(3, WorldConfig(style="warehouse", size=size))
    with pytest.raises(GlocDiffError, match="unknown world style 'barn'"):
        generate_world(3, WorldConfig(style="barn"))


def test_the_industrial_split_has_its_own_seeds_worlds_and_time_limit():
    ind = SPLITS["industrial"]
    assert split_of(ind.first_seed) is ind and split_of(SPLITS["procedural-test"].first_seed).name == "procedural-test"
    assert all(split_of(s) is None for s in (1000, ind.first_seed + ind.scenes))
    seeds = set()
    for s in SPLITS.values():                                    # no seed in two splits
        assert not seeds & set(range(s.first_seed, s.first_seed + s.scenes))
        seeds |= set(range(s.first_seed, s.first_seed + s.scenes))
    assert ind.world_config(ind.first_seed, 2).style == "warehouse"
    assert ind.world_config(ind.first_seed + 1, 2).style == "depot"
    assert SPLITS["validation"].world_config(SPLITS["validation"].first_seed, 2).style in ("apartment", "office")
    cfg = EvalConfig()
    assert scene_config(cfg, ind.first_seed).time_per_metre == 4.0
    assert scene_config(cfg, SPLITS["procedural-test"].first_seed) is cfg
    assert scene_config(cfg, ind.first_seed, map_yaml="site.yaml") is cfg     # a --map scene: the fixed limit
    limited = scene_config(cfg, ind.first_seed)
    assert limited.time_limit(10.0) == 120.0 and limited.time_limit(50.0) == 200.0 and cfg.time_limit(50.0) == 120.0


def test_an_episode_ends_at_its_time_limit_and_the_row_says_which():
    w, h, t = 8.0, 3.0, 0.1
    world = World.from_walls([(0, 0, w, t), (0, h - t, w, h), (0, 0, t, h), (w - t, 0, w, h)], w, h)
    from glocdiff_ros.sim.world import Episode

    ep = Episode(start=(1.0, 1.5, 0.0), goal=(7.0, 1.5), geodesic=2.0, euclidean=6.0, floorplan_length=6.0,
                 blocked=False)

    class Still(LocAStar):
        def plan(self, pose, t):
            return super().plan(pose, 0.0) if t < 0 else None

    fixed = EvalConfig(max_time=3.0)
    scaled = dataclasses.replace(fixed, time_per_metre=2.5)                  # 2 m: max(3 s, 5 s)
    times = {}
    for name, cfg in (("fixed", fixed), ("scaled", scaled)):
        r = run_episode(world, ep, Still(world), AgvSim(world), cfg)
        assert not r.success
        times[name] = r.time
        row = episode_row(0, 0, "loc_astar", r, 0.0, cfg)
        assert row.get("time_limit") == (None if name == "fixed" else 5.0)
    assert abs(times["fixed"] - 3.0) < 0.11 and abs(times["scaled"] - 5.0) < 0.11


def test_the_benchmark_builds_industrial_scenes_from_their_seeds():
    world = scene_world(SPLITS["industrial"].first_seed + 1, 1)
    assert world.name.startswith("depot-") and min(world.floorplan.size_m) >= 30.0 - 0.1


def test_a_log_of_one_split_is_not_appended_to_with_another(tmp_path):
    import json

    from glocdiff_ros.benchmark.runner import check_log

    log = tmp_path / "glocdiff.jsonl"
    test_seed, ind_seed = SPLITS["procedural-test"].first_seed, SPLITS["industrial"].first_seed
    log.write_text(json.dumps({"scene": test_seed, "episode": 0, "protocol": 2, "loop": "fast",
                               "recovery": "escape"}) + "\n")
    assert len(check_log(log, "escape", seeds=[test_seed + 1])) == 1
    with pytest.raises(SystemExit, match="holds episodes of the procedural-test split .this run: industrial"):
        check_log(log, "escape", seeds=[ind_seed])


def test_a_map_log_holds_one_time_per_metre(tmp_path):
    import json

    from glocdiff_ros.benchmark.runner import check_log

    cfg = dataclasses.replace(EvalConfig(), time_per_metre=4.0)
    assert scene_config(cfg, 3, map_yaml="site.yaml") is cfg                  # a --map scene keeps the run's
    log = tmp_path / "glocdiff.jsonl"
    log.write_text(json.dumps({"scene": 0, "episode": 0, "protocol": 2, "loop": "fast", "recovery": "escape",
                               "time_limit": 200.0, "time_per_metre": 4.0}) + "\n")
    assert len(check_log(log, "escape", time_per_metre=4.0)) == 1
    with pytest.raises(SystemExit, match="run with --time-per-metre 4 .this run: 0."):
        check_log(log, "escape", time_per_metre=0.0)


def test_time_per_metre_is_refused_without_a_map(capsys):
    from glocdiff_ros.tools.evaluate import main

    with pytest.raises(SystemExit):
        main(["--time-per-metre", "4", "--methods", "loc_astar", "--out", "unused"])
    assert "--time-per-metre is for --map" in capsys.readouterr().err


def test_the_world_command_and_the_benchmark_make_the_same_industrial_world(tmp_path):
    from glocdiff_ros.tools.world_cli import main

    seed = SPLITS["industrial"].first_seed
    assert main(["generate", str(tmp_path / "w"), "--seed", str(seed), "--style", "warehouse", "--episodes", "2"]) == 0
    made = World.load(tmp_path / "w")
    bench = scene_world(seed, 2)
    assert np.allclose(made.walls, bench.walls, atol=1e-3) and len(made.furniture) == len(bench.furniture)
    assert np.allclose([e.goal for e in made.episodes], [e.goal for e in bench.episodes], atol=1e-3)
