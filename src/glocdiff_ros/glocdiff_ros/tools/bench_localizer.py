"""`glocdiff bench localizer`: the floor-plan localizer's step (odometry prediction + one
360-beam scan matched to the plan's walls) on a drive through a furnished procedural
apartment in the simulator (its LiDAR sees the furniture the plan lacks; its wheel odometry
drifts), one thread. The scans are taken before the timing. Prints p50 / p95 of the step and
the pose error against the simulator's truth, next to raw odometry's. Last line: JSON.

With --minutes: the long run instead. Back-to-back episodes in one world for that long, the
pose never reset: the expert (A* on the true map) drives from goal to goal, so that the run
tests the localizer, not the policy; the error of the localizer and of raw odometry over
time, per minute, and as a PNG (--plot)."""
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
    ap.add_argument("--minutes", type=float, default=0.0, help="the long run: this many minutes of sim time")
    ap.add_argument("--plot", default="", help="the long run's PNG (error over time)")
    args = ap.parse_args(argv)
    if args.minutes > 0:
        return long_run(args.seed, args.minutes, args.plot)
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


def long_run(seed: int, minutes: float, plot: str = "") -> int:
    from glocdiff_ros.core.controller import ControllerConfig, PDController
    from glocdiff_ros.core.errors import PlanningError
    from glocdiff_ros.core.floorplan_localizer import FloorPlanLocalizer, scan_points
    from glocdiff_ros.core.geometry import compose, inverse, world_to_agent
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.expert import ExpertConfig, expert_planner_for, expert_waypoints
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    world = generate_world(seed, WorldConfig(size=(10.0, 14.0), episodes=40))
    sim = AgvSim(world, SimConfig(odom_angular_bias=0.01, seed=seed))
    cfg = ExpertConfig()
    planners = expert_planner_for(world, cfg)
    controller = PDController(ControllerConfig(lookahead=cfg.expert_lookahead, kp_linear=cfg.expert_kp_linear))
    sim.reset(world.episodes[0].start)
    loc = FloorPlanLocalizer(world.floorplan)
    loc.set_pose(sim.pose, odom=sim.odom)
    anchor = compose(sim.pose, inverse(sim.odom))           # raw odometry, placed at the start
    period, steps = 0.1, max(1, round(0.1 / sim.config.dt))
    t, goal_index, goal_t0, reached, wp, times, backoff, turn = 0.0, 0, 0.0, 0, None, [], 0.0, 0.0
    series = []                                             # (t, localizer error, odometry error)
    goal = world.episodes[0].goal
    t0_wall = time.perf_counter()
    while t < minutes * 60.0:
        k = int(round(t / period))
        pose = sim.pose
        if math.dist(pose[:2], goal) < cfg.goal_tolerance or t - goal_t0 > 120.0:
            reached += math.dist(pose[:2], goal) < cfg.goal_tolerance
            goal_index += 1
            goal, goal_t0, wp = world.episodes[goal_index % len(world.episodes)].goal, t, None
        if wp is None or k % 5 == 0:                        # the expert replans at 2 Hz
            try:
                wp = expert_waypoints(planners, pose, goal, cfg.horizon, cfg.spacing, cfg.label_smoothing)
            except PlanningError:
                goal_t0 = -1e9                              # no way there from here: the next goal
                continue
        if backoff > 0:                                     # after a touch: back off turning away, replan
            v, w, backoff = -0.15, turn, backoff - period
        else:
            v, w = controller.command(world_to_agent(wp, pose), period)
        for _ in range(steps):
            step = sim.step(v, w)
            if step.collided:
                controller.reset()
                backoff, wp = (0.6 if v > 0 else 0.0), None
                turn = -math.copysign(0.8, step.bearing) if math.isfinite(step.bearing) else 0.8
                break
        t += period
        ranges = sim.scan()
        w0 = time.perf_counter()
        loc.predict(sim.odom)
        loc.correct(scan_points(ranges))
        times.append(time.perf_counter() - w0)
        truth, o = sim.pose, compose(anchor, sim.odom)
        series.append((t, math.hypot(loc.pose[0] - truth[0], loc.pose[1] - truth[1]),
                       math.hypot(o[0] - truth[0], o[1] - truth[1])))
    sim.close()
    arr = np.array(series)
    for m in range(1, int(math.ceil(minutes)) + 1):
        window = arr[(arr[:, 0] > (m - 1) * 60) & (arr[:, 0] <= m * 60)]
        if len(window):
            print(f"minute {m:3d}: localizer error p95 {np.percentile(window[:, 1], 95):.3f} m, "
                  f"raw odometry {window[-1, 2]:.2f} m")
    ms = np.array(times) * 1e3
    out = {"minutes": round(float(arr[-1, 0]) / 60.0, 2), "scans": len(arr), "goals_reached": int(reached),
           "goals_tried": goal_index, "error_p95_m": round(float(np.percentile(arr[:, 1], 95)), 3),
           "error_max_m": round(float(arr[:, 1].max()), 3), "odometry_error_final_m": round(float(arr[-1, 2]), 2),
           "odometry_error_max_m": round(float(arr[:, 2].max()), 2), "lost": bool(loc.lost),
           "step_p95_ms": round(float(np.percentile(ms, 95)), 3),
           "wall_s": round(time.perf_counter() - t0_wall, 1), "world": world.name}
    print(f"{out['minutes']:.1f} min, {out['goals_tried']} goals ({out['goals_reached']} reached), no pose reset: "
          f"localizer error p95 {out['error_p95_m']:.3f} m (target < 0.25 m), max {out['error_max_m']:.3f} m; "
          f"raw odometry ends {out['odometry_error_final_m']:.2f} m off")
    if plot:
        _plot_long_run(arr, plot, out)
        print(f"wrote {plot}")
    print(json.dumps(out))
    return 0


def _plot_long_run(arr, path, out):
    """Error over time, log scale: the localizer's and raw odometry's."""
    import cv2

    w, h, left, bottom, top = 900, 420, 70, 50, 40
    img = np.full((h, w, 3), 255, np.uint8)
    t_max = float(arr[-1, 0])
    lo, hi = -3.0, max(1.0, math.ceil(math.log10(max(arr[:, 2].max(), arr[:, 1].max(), 1e-3))))

    def xy(t, e):
        y = (math.log10(max(e, 10 ** lo)) - lo) / (hi - lo)
        return int(left + (w - left - 20) * t / t_max), int(h - bottom - (h - bottom - top) * y)

    for d in range(int(lo), int(hi) + 1):                    # decades
        _, y = xy(0, 10.0 ** d)
        cv2.line(img, (left, y), (w - 20, y), (225, 225, 225), 1)
        cv2.putText(img, f"{10.0 ** d:g} m", (5, y + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    _, y = xy(0, 0.25)
    cv2.line(img, (left, y), (w - 20, y), (0, 0, 200), 1)
    cv2.putText(img, "0.25 m", (w - 80, y - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 200), 1, cv2.LINE_AA)
    for m in range(0, int(t_max // 60) + 1, 5):
        x, _ = xy(m * 60.0, 1.0)
        cv2.putText(img, f"{m}", (x - 5, h - bottom + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    cv2.putText(img, "minutes", (w // 2 - 30, h - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (60, 60, 60), 1, cv2.LINE_AA)
    for col, colour in ((2, (0, 140, 255)), (1, (160, 40, 110))):
        pts = np.array([xy(t, e) for t, e in arr[::5, [0, col]]], np.int32)
        cv2.polylines(img, [pts], False, colour, 1, cv2.LINE_AA)
    cv2.putText(img, f"raw odometry (ends {out['odometry_error_final_m']:.1f} m off)", (left + 10, top - 22),
                cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 140, 255), 1, cv2.LINE_AA)
    cv2.putText(img, f"floor-plan localizer (p95 {out['error_p95_m']:.3f} m)", (left + 10, top - 6),
                cv2.FONT_HERSHEY_SIMPLEX, 0.45, (160, 40, 110), 1, cv2.LINE_AA)
    cv2.putText(img, f"position error, {out['goals_tried']} goals back to back, no pose reset", (w - 400, top - 22),
                cv2.FONT_HERSHEY_SIMPLEX, 0.45, (30, 30, 30), 1, cv2.LINE_AA)
    cv2.imwrite(str(path), img)


if __name__ == "__main__":
    raise SystemExit(main())
