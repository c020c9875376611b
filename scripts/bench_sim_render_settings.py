"""What the renderer's floor grid and shadow map cost: `glocdiff bench sim` run in turns with
the settings before (a 0.1 m floor grid in every look, a 512-texel shadow map) and the ones in
sim/mjcf.py now, in one process, so that the machine's own speed cancels out of the ratio.
Prints each run's FPS and, per figure, the median ratio now / before.
Run: source env.sh && python scripts/bench_sim_render_settings.py  (about 2 minutes a round)."""
import argparse
import contextlib
import io
import json
import statistics

from glocdiff_ros.sim import mjcf
from glocdiff_ros.tools import bench_sim

FIGURES = ("rgbd_fps_96", "rgbd_fps_128", "rgbd_fps_96_randomized", "rgbd_fps_96_randomized_no_shadows",
           "rgbd_fps_96_held_out")
SETTINGS = {"before": ({"plain": 0.1, "textured": 0.1}, 512), "now": (dict(mjcf.FLOOR_GRID), mjcf.SHADOW_MAP)}

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--rounds", type=int, default=3)
ap.add_argument("--frames", type=int, default=600)
args = ap.parse_args()
runs = {name: [] for name in SETTINGS}
for r in range(args.rounds):
    for name, (grid, shadow_map) in SETTINGS.items():
        mjcf.FLOOR_GRID, mjcf.SHADOW_MAP = grid, shadow_map
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            bench_sim.main(["--frames", str(args.frames)])
        figures = json.loads(out.getvalue().strip().splitlines()[-1])
        runs[name].append(figures)
        print(f"round {r + 1} {name:6s} " + " ".join(f"{k}={figures[k]}" for k in FIGURES), flush=True)
print("median now / before: " + " ".join(
    f"{k}={statistics.median(n[k] / b[k] for n, b in zip(runs['now'], runs['before'])):.2f}" for k in FIGURES))
print(json.dumps({name: {k: statistics.median(f[k] for f in fs) for k in FIGURES} for name, fs in runs.items()}))
