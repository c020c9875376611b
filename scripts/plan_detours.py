"""Which failed episodes of a benchmark row were sent the long way round by the marks on the plan:
each failed episode of the row's log is driven again (the same seeds, so the same episode) and
at every prediction the marked plan's length from the robot is set against the floor plan's. An
episode whose marked route stays more than --factor times the floor plan's (and --extra m
longer) for many frames had a passable gap closed by its marks (bumps and seen depth beside a
narrow gap between furniture and a wall); one with a long true shortest path and no such frames
ran out of time. --measured-seen marks the depth camera's own image on the plan instead of the
depth the RGB-D model decodes (RGB-D rows only).
Run: source env.sh && python scripts/plan_detours.py --out docs/results/validation-candidates
--method glocdiff_rgbd_r0 --ablations runs/rgbd  (about a minute an episode on one core)."""
import argparse
import json
import sys
from multiprocessing import Pool
from pathlib import Path


def replay(job):
    seed, episode, method, episodes, models, ablations, factor, extra, measured = job
    import glocdiff_ros.benchmark.runner as runner

    make = runner.make_method
    seen = {"frames": 0, "detour_frames": 0, "max_ratio": 0.0, "first_detour_s": None}

    def traced(*a, **k):
        m = make(*a, **k)
        on_frame = m.on_frame
        if measured:                    # the planner marks what the depth camera gave, not the decoded depth
            push, mark, last = m.policy.push_frame, m.planner.mark_seen, {}

            def push_frame(rgb, depth=None, pose=None):
                last["depth"] = depth
                return push(rgb, depth, pose=pose)

            m.policy.push_frame = push_frame
            m.planner.mark_seen = lambda depth, pose: mark(last["depth"], pose)

        def frame(sim, pose, t):
            on_frame(sim, pose, t)
            try:
                marked = m.planner.plan(pose[:2], m.goal).length
                bare = m.planner.base.plan(pose[:2], m.goal).length
            except Exception:           # no plan this frame: the episode's own handling decides
                return
            seen["frames"] += 1
            seen["max_ratio"] = max(seen["max_ratio"], marked / max(bare, 1e-3))
            if marked > factor * bare and marked - bare > extra:
                seen["detour_frames"] += 1
                if seen["first_detour_s"] is None:
                    seen["first_detour_s"] = round(t, 1)

        m.on_frame = frame
        return m

    runner.make_method = traced
    row = runner.run_scene(seed, method, episodes, models, ablations=ablations, only=[episode])[0]
    return {"scene": seed, "episode": episode, "success": row["success"], "geodesic": row["geodesic"],
            "path_length": row["path_length"], "collisions": row["collisions"], **seen,
            "max_ratio": round(seen["max_ratio"], 2)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="the log folder (<out>/<method>.jsonl)")
    ap.add_argument("--method", required=True)
    ap.add_argument("--models", default="models")
    ap.add_argument("--ablations", default="runs/ablations")
    ap.add_argument("--factor", type=float, default=2.0)
    ap.add_argument("--extra", type=float, default=10.0, help="m")
    ap.add_argument("--detour-frames", type=int, default=50, help="frames that make an episode a detour")
    ap.add_argument("--measured-seen", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    log = Path(args.out) / f"{args.method}.jsonl"
    if not log.exists():
        raise SystemExit(f"plan_detours: {log} does not exist (run the row with glocdiff eval first)")
    rows = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    failed = [r for r in rows if not r["success"]]
    episodes = 1 + max(r["episode"] for r in rows)
    jobs = [(r["scene"], r["episode"], args.method, episodes, args.models, args.ablations, args.factor, args.extra,
             args.measured_seen) for r in failed]
    results = []
    with Pool(args.workers) as pool:
        for r in pool.imap_unordered(replay, jobs):
            results.append(r)
            print(json.dumps(r), flush=True)
    detours = [r for r in results if r["detour_frames"] >= args.detour_frames]
    again = sum(r["success"] for r in results)
    print(f"{args.method}: {len(results)} failed episodes driven again, {again} reached this time; "
          f"{len(detours)} sent the long way (marked route > {args.factor:g}x the floor plan's and "
          f"{args.extra:g} m longer for >= {args.detour_frames} frames)"
          + (f"; true shortest path of the others: {sorted(round(r['geodesic']) for r in results if r not in detours)} m"
             if results else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
