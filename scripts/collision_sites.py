"""Where a benchmark row's collisions happen: its episodes are driven again (the same seeds, so the
same episodes) and every counted collision is sorted by what was touched (a wall of the floor plan,
which the guidance knows, or furniture, which only the camera shows), by the side of the robot
that touched (ahead, within the camera's view, or beside and behind, which no camera frame shows),
by what the robot was doing (driving ahead, turning on the spot, backing out), and by whether it
came within 0.1 m of the last one (the same spot again: wedged). A lever aimed at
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
    from glocdiff_ros.benchmark import method as methods
    from glocdiff_ros.benchmark import runner

    sites = []
    step = agv.AgvSim.step
    touched = []                          # the last collision's contact points, for on_collision
    on_collision = methods.GlocDiffMethod.on_collision

    def known(self, pose, bearing):
        """Whether what was touched was on the plan the method knew then (a wall or a mark
        within 0.1 m of the contact point), before this collision marks it."""
        if sites and touched:
            pts = self.planner.obstacles_near(pose[:2], 1.0, True)
            near = (np.linalg.norm(pts[:, None, :] - np.asarray(touched)[None, :, :], axis=2).min()
                    if len(pts) else np.inf)
            sites[-1]["known"] = bool(near < 0.1)
        return on_collision(self, pose, bearing)

    def traced(self, v_cmd, w_cmd):
        speed = self.v
        res = step(self, v_cmd, w_cmd)
        if res.new_collision:
            pts = np.array([self.data.contact[i].pos[:2] for i in range(self.data.ncon)])
            touched[:] = list(pts)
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
            motion = ("ahead" if v_cmd > 0.05 else "backing" if v_cmd < -0.05
                      else "turning" if abs(w_cmd) > 0.05 else "still")
            sites.append({"scene": seed, "xy": (x, y), "wall": near > 0, "speed": round(speed, 3),
                          "ahead": abs(res.bearing) <= 0.5 * hfov, "again": again, "motion": motion,
                          "bearing": math.degrees(res.bearing)})
        return res

    agv.AgvSim.step = traced
    methods.GlocDiffMethod.on_collision = known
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
    motions = Counter(s["motion"] for s in sites)
    print("driving: " + ", ".join(f"{m} {100 * k / n:.0f}%" for m, k in motions.most_common()))
    sides = Counter("front" if abs(s["bearing"]) <= 45 else "side" if abs(s["bearing"]) <= 135 else "rear"
                    for s in sites if math.isfinite(s["bearing"]))
    print("touched at (bearing): " + ", ".join(f"{m} {100 * k / n:.0f}%" for m, k in sides.most_common()))
    marked = [s["known"] for s in sites if "known" in s]
    if marked:
        furniture = [s["known"] for s in sites if "known" in s and not s["wall"]]
        print(f"on the plan the method knew (a wall or a mark within 0.1 m): {100 * sum(marked) / len(marked):.0f}% "
              f"of {len(marked)}; furniture alone: {100 * sum(furniture) / max(1, len(furniture)):.0f}%")
    print(f"speed at contact (median): {sorted(s['speed'] for s in sites)[n // 2]:.2f} m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
