"""`glocdiff bench sim`: simulator throughput on one core. RGB+depth FPS (one render pass)
at 96x96 and 128x128, LiDAR scan time, physics steps per second. Last line: JSON."""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench sim", description=__doc__)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--seed", type=int, default=3)
    args = ap.parse_args(argv)
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core, as the target says
    except (AttributeError, OSError):
        pass
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    world = generate_world(args.seed, WorldConfig(size=(15.0, 20.0)))
    out = {"world": world.name, "furniture": len(world.furniture), "walls": len(world.walls)}
    for size in (96, 128):
        sim = AgvSim(world, SimConfig(camera_width=size, camera_height=size))
        sim.render()
        t0 = time.perf_counter()
        for k in range(args.frames):
            sim.step(0.3, 0.4 * np.sin(k / 20))
            sim.render()
        dt = time.perf_counter() - t0
        out[f"rgbd_fps_{size}"] = round(args.frames / dt, 1)
        if size == 96:
            t0 = time.perf_counter()
            for _ in range(args.frames):
                sim.scan()
            out["scan_ms"] = round((time.perf_counter() - t0) / args.frames * 1e3, 4)
            n = 20 * args.frames
            t0 = time.perf_counter()
            for k in range(n):
                sim.step(0.3, 0.4 * np.sin(k / 100))
            out["physics_steps_per_s"] = round(n / (time.perf_counter() - t0))
        sim.close()
    print(f"RGB+depth {out['rgbd_fps_96']} FPS at 96x96, {out['rgbd_fps_128']} FPS at 128x128; "
          f"360-beam scan {out['scan_ms']} ms; {out['physics_steps_per_s']} physics steps/s "
          f"(one core, {out['walls']} walls + {out['furniture']} furniture)")
    print(json.dumps(out))
    return 0
