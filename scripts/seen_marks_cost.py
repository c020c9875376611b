"""What one seen-marks update costs (core.costmap.SeenObstacles.update: a 96 x 96 depth image
cast as rays onto a 20 x 20 m plan at 5 cm cells) for each number of image columns cast, one
after the other in one run, so that their ratio holds on a machine whose speed drifts.
Run: source env.sh && python scripts/seen_marks_cost.py --columns 24,96"""
import argparse
import sys
import time

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--columns", default="24,96")
    ap.add_argument("--frames", type=int, default=500)
    args = ap.parse_args()
    from glocdiff_ros.core.costmap import SeenObstacleConfig, SeenObstacles
    from glocdiff_ros.core.floorplan import FloorPlan

    plan = FloorPlan(np.zeros((400, 400), np.int8), 0.05)
    depth = np.random.default_rng(0).uniform(0.5, 3.0, (96, 96)).astype(np.float32)
    for columns in (int(c) for c in args.columns.split(",")):
        seen = SeenObstacles(plan, SeenObstacleConfig(columns=columns))
        times = []
        for i in range(args.frames):
            t = time.perf_counter()
            seen.update(depth, (10.0 + 0.01 * i, 10.0, 0.1), 90.0, 0.45, 0.108)
            times.append(time.perf_counter() - t)
        ms = 1000 * np.array(times)
        print(f"columns {columns}: p50 {np.median(ms):.2f} ms, p95 {np.percentile(ms, 95):.2f} ms a frame")
    return 0


if __name__ == "__main__":
    sys.exit(main())
