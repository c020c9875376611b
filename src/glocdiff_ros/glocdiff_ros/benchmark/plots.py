"""Trajectory PNGs: every row's driven path over the world, per episode."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from glocdiff_ros.benchmark.logs import load_rows, load_traces
from glocdiff_ros.benchmark.methods import METHODS

# BGR, told apart on white at a glance (none blue or green): the first rows of a PNG get these
DISTINCT_COLOURS = ((0, 0, 230), (0, 140, 255), (0, 170, 220), (200, 0, 200), (160, 40, 110), (30, 70, 140),
                    (20, 20, 20), (150, 150, 150), (180, 120, 255), (0, 128, 128), (40, 0, 120), (90, 20, 220))


def method_colours(n):
    """n BGR colours, one per method, none alike and none near the plots' own blue (floor-plan
    path) and green (true path): a hand-picked dozen, then hues spread over the rest of the
    wheel (bright, dark, pale, muted), each kept only if it is unlike every colour before it;
    then the hues halfway between those (the colours of the first rows stay as they were)."""
    import cv2

    shades = [(255, 255), (255, 140), (120, 255), (190, 200), (255, 200), (160, 110), (255, 90), (80, 200),
              (200, 170), (120, 160), (255, 60), (60, 140), (90, 255), (200, 90), (150, 230)]   # (s, v)
    colours = list(DISTINCT_COLOURS)
    for hues in ([h for h in range(0, 180, 10) if not (40 <= h <= 80 or 90 <= h <= 135)],
                 [h for h in range(5, 180, 10) if not 35 <= h <= 145]):
        hsv = [(hues[(k * 3) % len(hues)], *shades[k // len(hues)]) for k in range(len(hues) * len(shades))]
        wheel = cv2.cvtColor(np.uint8(hsv).reshape(1, -1, 3), cv2.COLOR_HSV2BGR).reshape(-1, 3)
        for c in wheel:
            if all(math.dist(c, d) >= 40 for d in colours):
                colours.append(tuple(int(v) for v in c))
    if n > len(colours):
        raise ValueError(f"method_colours: {n} methods on one PNG; {len(colours)} colours are told apart")
    return colours[:n]


def plot_episodes(out_dir, methods, seeds, episodes, map_yaml=None, count=3, plot_dir=None):
    """One PNG per episode for the first `count` episodes: every method's driven path over
    the world, the floor-plan path and the true shortest path."""
    from glocdiff_ros.benchmark.runner import scene_world
    from glocdiff_ros.sim.topdown import draw_world

    colours = method_colours(len(methods))
    logs = {m: load_rows(Path(out_dir) / f"{m}.jsonl") for m in methods}
    rows = {m: {(r["scene"], r["episode"]): r for r in logs[m]} for m in methods}
    traces = {m: load_traces(Path(out_dir) / f"{m}.jsonl", logs[m]) for m in methods}
    rows = {m: {k: r for k, r in rows[m].items() if k in traces[m]} for m in methods}   # plotted: what was traced
    written = []
    plots = Path(plot_dir) if plot_dir else Path(out_dir) / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    for seed in seeds:
        world = None
        for i in range(episodes):
            if len(written) >= count:
                return written
            if not any((seed, i) in rows[m] for m in methods):
                continue
            world = world or scene_world(seed, episodes, map_yaml)
            td = draw_world(world, i)
            legend, keys = [], []                    # under draw_world's lines: world, episode, blue and green
            for k, m in enumerate(methods):
                r = rows[m].get((seed, i))
                if r is None:
                    continue
                col = colours[k % len(colours)]
                td.path(np.asarray(traces[m][(seed, i)]), col, 2)
                legend.append(f"{METHODS[m].label if m in METHODS else m}: "
                              f"{'success' if r['success'] else 'fail'}, {r['collisions']} coll, "
                              f"{r['path_length']:.1f} m")
                keys.append(col)
            td.text(legend, keys)
            written.append(td.save(plots / f"scene{seed}_ep{i}.png"))
    return written

