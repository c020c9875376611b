"""`glocdiff bench sim`: simulator throughput on one core. RGB+depth FPS (one render pass)
at 96x96 and 128x128 in the plain look, at 96x96 in the randomised look (every part on: textures,
lights, camera faults, shadows in a quarter of the episodes; and without shadows) and in the
held-out look (shadows always), and the time to draw an episode's look (textures made and
uploaded: once an episode, about 290 frames of training data), LiDAR scan time, physics steps per
second. Last line: JSON."""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff bench sim", description=__doc__)
    ap.add_argument("--frames", type=int, default=1000)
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
    per_episode = max(1, args.frames // 40)
    for key, look, off in (("randomized", "randomized", ""), ("randomized_no_shadows", "randomized", "shadows"),
                           ("held_out", "held_out", "")):
        sim = AgvSim(world, SimConfig(look=look, look_off=off))
        sim.render()
        frame_s = draw_s = 0.0
        for k in range(args.frames):
            if k % per_episode == 0:       # 40 episodes' looks, shadows or not; the draw is timed apart
                t0 = time.perf_counter()
                sim.randomize_look(k // per_episode)
                sim.render()               # the first frame uploads the new textures
                draw_s += time.perf_counter() - t0
            t0 = time.perf_counter()
            sim.step(0.3, 0.4 * np.sin(k / 20))
            sim.render()
            frame_s += time.perf_counter() - t0
        out[f"rgbd_fps_96_{key}"] = round(args.frames / frame_s, 1)
        out[f"look_draw_ms_{key}"] = round(draw_s / (args.frames // per_episode) * 1e3, 1)
        sim.close()
    print(f"RGB+depth {out['rgbd_fps_96']} FPS at 96x96 ({out['rgbd_fps_96_randomized']} randomised, "
          f"{out['rgbd_fps_96_randomized_no_shadows']} without shadows, {out['rgbd_fps_96_held_out']} held-out "
          f"look; drawing an episode's look {out['look_draw_ms_randomized']} ms), {out['rgbd_fps_128']} FPS at "
          f"128x128; "
          f"360-beam scan {out['scan_ms']} ms; {out['physics_steps_per_s']} physics steps/s "
          f"(one core, {out['walls']} walls + {out['furniture']} furniture)")
    print(json.dumps(out))
    return 0
