"""`glocdiff bench localizer`: the floor-plan localizer's step (odometry prediction + one
360-beam scan matched to the plan's walls) on a drive through a furnished procedural
apartment in the simulator (its LiDAR sees the furniture the plan lacks; its wheel odometry
drifts), one thread. The scans are taken before the timing. Prints p50 / p95 of the step and
the pose error against the simulator's truth, next to raw odometry's. Last line: JSON."""
from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench localizer", description=__doc__)
    ap.add_argument("--scans", type=int, default=300)
    ap.add_argument("--seed", type=int, default=900001)
    args = ap.parse_args(argv)
    from glocdiff_ros.core.floorplan_localizer import FloorPlanLocalizer, scan_points
    from glocdiff_ros.core.geometry import compose, inverse
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    world = generate_world(args.seed, WorldConfig(size=(10.0, 14.0)))
    sim = AgvSim(world, SimConfig(odom_angular_bias=0.01))
    ep = world.episodes[0]
    sim.reset(ep.start)
    rng = np.random.default_rng(args.seed)
    drive, v, w = [], 0.3, 0.0
    for k in range(args.scans):                       # wander: straight, turn away when close
        ranges = sim.scan()
        front = np.concatenate([ranges[-20:], ranges[:20]])
        if np.min(front) < 0.6:
            v, w = 0.0, 0.8 if rng.random() < 0.5 or w > 0 else -0.8
        elif rng.random() < 0.05:
            v, w = 0.3, float(rng.uniform(-0.4, 0.4))
        else:
            v = 0.3
        drive.append((ranges, sim.odom, sim.pose))
        sim.run(v, w, 0.1)                            # 10 Hz scans
    sim.close()
    loc = FloorPlanLocalizer(world.floorplan)
    loc.set_pose(drive[0][2], odom=drive[0][1])
    anchor = compose(drive[0][2], inverse(drive[0][1]))     # raw odometry, placed at the start
    times, err, raw = [], [], []
    for ranges, odom, truth in drive:
        t0 = time.perf_counter()
        loc.predict(odom)
        loc.correct(scan_points(ranges))
        times.append(time.perf_counter() - t0)
        err.append(math.hypot(loc.pose[0] - truth[0], loc.pose[1] - truth[1]))
        o = compose(anchor, odom)
        raw.append(math.hypot(o[0] - truth[0], o[1] - truth[1]))
    ms = np.array(times[5:]) * 1e3
    out = {"step_p50_ms": round(float(np.percentile(ms, 50)), 3), "step_p95_ms": round(float(np.percentile(ms, 95)), 3),
           "beams": int(len(drive[0][0])), "scans": len(drive),
           "error_p95_m": round(float(np.percentile(err, 95)), 3), "error_max_m": round(float(np.max(err)), 3),
           "odometry_error_final_m": round(raw[-1], 3), "lost": bool(loc.lost), "world": world.name}
    print(f"step (predict + match one {out['beams']}-beam scan): p50 {out['step_p50_ms']:.2f} ms, "
          f"p95 {out['step_p95_ms']:.2f} ms (target <= 10 ms)")
    print(f"pose error over {len(drive)} scans ({len(drive) / 10:.0f} s): p95 {out['error_p95_m']:.3f} m, "
          f"max {out['error_max_m']:.3f} m; raw odometry ends {out['odometry_error_final_m']:.3f} m off")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
