"""`glocdiff bench eval`: how the fast evaluator scales. The same scenes run with 1 and with 2
(or --workers) pool workers, and as tasks on a local Ray cluster of as many CPUs; prints the
wall time, the episodes per minute and the speed-up, and what that predicts for N cores.
Last line: JSON."""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path


def _run(out, method, seeds, episodes, models, workers, scene_runner=None) -> float:
    from glocdiff_ros.benchmark.runner import run_rows

    t0 = time.perf_counter()
    run_rows(out, [method], seeds, episodes, models, "runs/ablations", workers, scene_runner=scene_runner)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench eval", description=__doc__)
    ap.add_argument("--method", default="loc_astar", help="a row of glocdiff eval (loc_astar: seconds)")
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--models", default="models")
    ap.add_argument("--no-ray", action="store_true", help="pool workers only")
    args = ap.parse_args(argv)
    from glocdiff_ros.tools.dataset import TEST_FIRST_SEED

    seeds = [TEST_FIRST_SEED + i for i in range(args.scenes)]
    n = args.scenes * args.episodes
    out = {"method": args.method, "episodes": n, "workers": args.workers}
    with tempfile.TemporaryDirectory() as tmp:
        out["one_worker_s"] = round(_run(Path(tmp) / "one", args.method, seeds, args.episodes, args.models, 1), 1)
        out["pool_s"] = round(_run(Path(tmp) / "pool", args.method, seeds, args.episodes, args.models, args.workers), 1)
        if not args.no_ray:
            from glocdiff_ros.benchmark.runner import RaySceneRunner

            t0 = time.perf_counter()
            runner = RaySceneRunner("local", args.workers)
            out["ray_start_s"] = round(time.perf_counter() - t0, 1)
            out["ray_s"] = round(_run(Path(tmp) / "ray", args.method, seeds, args.episodes, args.models,
                                      args.workers, runner), 1)
            from glocdiff_ros.ray_tasks import stop

            stop()
    out["speedup_pool"] = round(out["one_worker_s"] / out["pool_s"], 2)
    out["s_per_episode_one_worker"] = round(out["one_worker_s"] / n, 2)
    print(f"{n} episodes of {args.method}: 1 worker {out['one_worker_s']} s, {args.workers} workers "
          f"{out['pool_s']} s (x{out['speedup_pool']})"
          + (f", Ray {out['ray_s']} s after a {out['ray_start_s']} s start" if "ray_s" in out else ""))
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
