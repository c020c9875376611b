"""Where a benchmark row's collisions happen: its episodes are driven again (the same seeds, so the
same episodes) and every counted collision is sorted by what was touched (a wall of the floor plan,
which the guidance knows, or furniture, which only the camera shows), by the side of the robot
that touched (ahead, within the camera's view, or beside and behind, which no camera frame shows),
and by whether it came within 0.1 m of the last one (the same spot again: wedged). A lever aimed at
the collisions is worth what its share of them is.
Run: source env.sh && python scripts/collision_sites.py --split validation --scenes 4 --episodes 5
--method glocdiff  (about 25 s an episode on one core)."""
import argparse
import json
import math
import sys
from collections import Counter
from multiprocessing import Pool


def replay(job):
    seed, episodes, method, models, ablations, hfov = job
    import numpy as np

    import glocdiff_ros.sim.agv as agv
    from glocdiff_ros.benchmark import runner

    sites = []
    step = agv.AgvSim.step

    def traced(self, v_cmd, w_cmd):
        speed = self.v
        res = step(self, v_cmd, w_cmd)
        if res.new_collision:
            pts = np.array([self.data.contact[i].pos[:2] for i in range(self.data.ncon)])
            plan = self.world.floorplan
            near = 0
            for p in pts:                 # a floor-plan wall within 0.1 m of the contact point
                c, r = (int(v) for v in plan.world_to_cell(p))     # (column, row)
                k = max(1, int(round(0.1 / plan.resolution)))
                win = plan.grid[max(0, r - k):r + k + 1, max(0, c - k):c + k + 1]
                near += int(win.size > 0 and (win >= 65).any())
            x, y, _ = self.pose
            last = sites[-1] if sites and sites[-1]["scene"] == seed else None
            again = last is not None and math.dist(last["xy"], (x, y)) < 0.1
            sites.append({"scene": seed, "xy": (x, y), "wall": near > 0, "speed": round(speed, 3),
                          "ahead": abs(res.bearing) <= 0.5 * hfov, "again": again})
        return res

    agv.AgvSim.step = traced
    rows = runner.run_scene(seed, method, episodes, models, ablations=ablations)
    return rows, sites


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="validation", choices=("procedural-test", "validation", "industrial"))
    ap.add_argument("--scenes", type=int, default=4)
    ap.add_argument("--first-scene", type=int, default=0)
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--method", default="glocdiff")
    ap.add_argument("--models", default="models")
    ap.add_argument("--ablations", default="runs/ablations")
    ap.add_argument("--workers", type=int, default=1)
    args = ap.parse_args()
    from glocdiff_ros.benchmark.splits import SPLITS
    from glocdiff_ros.core.settings import node_config
    from glocdiff_ros.sim.agv import SimConfig

    hfov = math.radians(node_config("sim_agv_node", SimConfig).camera.fov_deg)
    first = SPLITS[args.split].first_seed + args.first_scene
    jobs = [(s, args.episodes, args.method, args.models, args.ablations, hfov)
            for s in range(first, first + args.scenes)]
    rows, sites = [], []
    with Pool(args.workers) as pool:
        for r, s in pool.imap_unordered(replay, jobs):
            rows += r
            sites += s
            print(json.dumps({"scene": s[0]["scene"] if s else None, "collisions": len(s)}), flush=True)
    n = len(sites)
    print(f"{args.method}: {len(rows)} episodes, {sum(r['success'] for r in rows)} reached, {n} collisions "
          f"({n / max(len(rows), 1):.1f} an episode)")
    if not n:
        return 0
    kinds = Counter((("wall" if s["wall"] else "furniture"), ("ahead" if s["ahead"] else "beside"),
                     ("again" if s["again"] else "first")) for s in sites)
    print("| touched | side | spot | collisions | share |\n|---|---|---|---|---|")
    for (what, side, spot), k in sorted(kinds.items(), key=lambda kv: -kv[1]):
        print(f"| {what} | {side} | {spot} | {k} | {100 * k / n:.0f}% |")
    for key in ("wall", "ahead", "again"):
        print(f"{key}: {100 * sum(s[key] for s in sites) / n:.0f}%")
    print(f"speed at contact (median): {sorted(s['speed'] for s in sites)[n // 2]:.2f} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
