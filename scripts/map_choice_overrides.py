"""How often the map clearance overrides the choice among the samples, and where it sends the robot.

Drives episodes of a map_clearance row again and records every policy step: whether keeping off
the map's walls and marks changed the chosen sample (against the choice by the current depth
alone), how many samples it allowed, and how far each candidate strays from the path guidance
(mean distance over the first 16 waypoints, agent frame). Prints one line per episode and the
totals:

    python scripts/map_choice_overrides.py --split validation --episodes 5 --method glocdiff_mapclear \
        --only 900111:3,900115:2,900116:0,900116:3
"""
from __future__ import annotations

import argparse
import os

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

STRAY_WAYPOINTS = 16


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="glocdiff_mapclear")
    ap.add_argument("--split", default="validation")
    ap.add_argument("--episodes", type=int, default=5, help="episodes a world has (as the run that logged them)")
    ap.add_argument("--only", required=True, help="scene:episode,... to drive again")
    ap.add_argument("--models", default="models")
    ap.add_argument("--ablations", default="runs/ablations")
    args = ap.parse_args(argv)

    from glocdiff_ros.benchmark import runner
    from glocdiff_ros.core.policy import Policy

    steps = []
    inner = Policy._step

    def recording(self, pose, goal, guidance, seed=None, map_obstacles=None):
        out = inner(self, pose, goal, guidance, seed, map_obstacles)
        on_map = self.map_clearance(out.samples, pose, map_obstacles)
        depth_only = self.choose(out.clearance)
        stray = np.linalg.norm(out.samples[:, :STRAY_WAYPOINTS] - np.asarray(guidance)[None, :STRAY_WAYPOINTS],
                               axis=2).mean(axis=1)
        steps.append({"overridden": out.index != depth_only, "allowed": -1 if on_map is None else int(on_map.sum()),
                      "stray_chosen": float(stray[out.index]), "stray_depth_only": float(stray[depth_only]),
                      "stray_best": float(stray.min())})
        return out

    Policy._step = recording
    pairs = [tuple(int(v) for v in p.split(":")) for p in args.only.split(",")]
    total = []
    for seed, episode in pairs:
        steps.clear()
        row = runner.run_scene(seed, args.method, args.episodes, args.models, ablations=args.ablations,
                               only=[episode])[0]
        s = steps
        over = [x for x in s if x["overridden"]]
        none_allowed = sum(x["allowed"] == 0 for x in s)
        print(f"{seed}:{episode} {'reached' if row['success'] else 'missed'} {row['collisions']} collisions, "
              f"{len(s)} steps: overridden {len(over)} ({100 * len(over) / max(1, len(s)):.0f}%), none allowed "
              f"{none_allowed}; stray from the guidance where overridden: chosen "
              f"{np.mean([x['stray_chosen'] for x in over]) if over else float('nan'):.2f} m, by depth alone "
              f"{np.mean([x['stray_depth_only'] for x in over]) if over else float('nan'):.2f} m; over all steps "
              f"{np.mean([x['stray_chosen'] for x in s]):.2f} m (the nearest sample {np.mean([x['stray_best'] for x in s]):.2f})")
        total += s
    over = [x for x in total if x["overridden"]]
    print(f"all: {len(total)} steps, overridden {100 * len(over) / max(1, len(total)):.0f}%")


if __name__ == "__main__":
    main()
