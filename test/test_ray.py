"""Ray: the same evaluation rows and the same training chunks as without it (a local cluster)."""
import json

import numpy as np
import pytest


@pytest.fixture(scope="module")
def cluster():
    from glocdiff_ros.ray_tasks import start, stop

    start("local", 1)
    yield
    stop()


def _rows(path):
    keep = ("scene", "episode", "method", "success", "path_length", "collisions", "time", "final_distance", "trace")
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    return sorted(({k: r[k] for k in keep if k in r} for r in rows), key=lambda r: (r["scene"], r["episode"]))


@pytest.mark.timeout(900)
def test_ray_tasks_give_the_evaluators_rows_episode_for_episode(cluster, tmp_path):
    from glocdiff_ros.benchmark import runner
    from glocdiff_ros.benchmark.runner import RaySceneRunner, run_rows
    from glocdiff_ros.core.settings import project_root

    models = project_root() / "models"
    methods, seeds = ["loc_astar", "glocdiff"], [900000, 900001]
    run_rows(tmp_path / "pool", methods, seeds, 1, models, "runs/ablations", workers=1)
    run_rows(tmp_path / "ray", methods, seeds, 1, models, "runs/ablations", workers=1,
             scene_runner=RaySceneRunner("local", 1))
    for m in methods:
        pool, ray = _rows(tmp_path / "pool" / f"{m}.jsonl"), _rows(tmp_path / "ray" / f"{m}.jsonl")
        assert len(pool) == len(seeds)
        assert pool == ray, m
        loops = {json.loads(line)["loop"] for line in (tmp_path / "ray" / f"{m}.jsonl").read_text().splitlines()}
        assert loops == {"fast"}                        # the fast evaluator's rows, not the graph's
    digests = {json.loads(line).get("weights") for line in (tmp_path / "ray" / "glocdiff.jsonl").read_text().splitlines()}
    assert digests == {runner.weights_digest("glocdiff", models, "runs/ablations")}


@pytest.mark.timeout(900)
def test_ray_tasks_make_the_same_training_chunks_array_for_array(cluster, tmp_path):
    from glocdiff_ros.tools.dataset import main

    args = ["--worlds", "1", "--first-seed", "1003", "--episodes", "1", "--workers", "1"]
    assert main(["--out", str(tmp_path / "pool"), *args]) == 0
    assert main(["--out", str(tmp_path / "ray"), *args, "--ray"]) == 0
    (a,) = sorted((tmp_path / "pool").glob("chunk_*.npz"))
    (b,) = sorted((tmp_path / "ray").glob("chunk_*.npz"))
    assert a.name == b.name == "chunk_0001003.npz"
    with np.load(a) as x, np.load(b) as y:
        assert sorted(x.files) == sorted(y.files)
        assert len(x["pose"]) > 10
        for k in x.files:
            np.testing.assert_array_equal(x[k], y[k], err_msg=k)
