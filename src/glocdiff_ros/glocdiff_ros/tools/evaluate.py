"""`glocdiff eval`: closed-loop navigation in the fast evaluator, the paper's protocol.

    glocdiff eval --split procedural-test --methods loc_astar,glocdiff      # 50 scenes x 10 episodes
    glocdiff eval --quick                                                   # 3 scenes x 2 episodes

Held-out worlds (generator seeds from 900000), one worker per core, resumable: every episode
is a JSON line in <out>/<method>.jsonl; the table (Markdown + CSV) is rebuilt from those.
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np

from glocdiff_ros.tools.dataset import TEST_FIRST_SEED

METHODS = ("loc_astar", "glocdiff", "glocdiff_first", "glocdiff_nopath")


def _make_method(name, world, cfg, models):
    from glocdiff_ros.sim.evaluate import GlocDiffMethod, LocAStar

    if name == "loc_astar":
        return LocAStar(world)
    from glocdiff_ros.core.policy import Policy, PolicyConfig

    key = (name, models)
    if key not in _POLICIES:
        pc = PolicyConfig(model_path=str(Path(models) / "glocdiff.safetensors"),
                          depth_path=str(Path(models) / "depth_rgb.safetensors"), threads=1,
                          selection="first" if name == "glocdiff_first" else "clearance")
        _POLICIES[key] = Policy.load(pc)
    return GlocDiffMethod(world, _POLICIES[key], cfg, use_path=name != "glocdiff_nopath")


_POLICIES: dict = {}


def run_scene(seed, method, episodes, models, out_file):
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    torch.set_num_threads(1)
    from glocdiff_ros.sim.agv import AgvSim
    from glocdiff_ros.sim.evaluate import EvalConfig, run_episode
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    style = "office" if seed % 3 == 0 else "apartment"
    world = generate_world(seed, WorldConfig(style=style, episodes=episodes))
    cfg = EvalConfig()
    sim = AgvSim(world)
    m = _make_method(method, world, cfg, models)
    rows = []
    for i, ep in enumerate(world.episodes[:episodes]):
        r = run_episode(world, ep, m, sim, cfg, rng=np.random.default_rng([seed, i]))
        rows.append({"scene": seed, "episode": i, "method": method, "success": r.success,
                     "path_length": round(r.path_length, 4), "collisions": r.collisions, "time": round(r.time, 2),
                     "geodesic": r.geodesic, "final_distance": round(r.final_distance, 3), "blocked": r.blocked,
                     "latency_ms": round(r.latency_ms, 2), "trace": np.round(r.trace[::5], 3).tolist()})
    sim.close()
    return rows


def load_rows(path):
    if not Path(path).exists():
        return []
    return [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]


def table(out_dir, methods):
    from glocdiff_ros.sim.evaluate import EpisodeResult, summarise

    lines = ["| method | episodes | blocked % | SR@10 | SR@30 | SR@50 | SR@inf | SPL@10 | SPL@inf | collisions | "
             "path m | latency ms |", "|" + "---|" * 12]
    csv = ["method,episodes,blocked_share,SR@10,SR@30,SR@50,SR@inf,SPL@10,SPL@30,SPL@50,SPL@inf,collisions,"
           "path_length,latency_ms"]
    summaries = {}
    for m in methods:
        rows = load_rows(Path(out_dir) / f"{m}.jsonl")
        if not rows:
            continue
        res = [EpisodeResult(r["success"], r["path_length"], r["collisions"], r["time"], r["geodesic"],
                             r["final_distance"], r["blocked"], r["latency_ms"]) for r in rows]
        s = summarise(res)
        summaries[m] = s
        lines.append(f"| {m} | {s['episodes']} | {100 * s['blocked_share']:.0f} | {s['SR@10']:.1f} | {s['SR@30']:.1f} | "
                     f"{s['SR@50']:.1f} | {s['SR@inf']:.1f} | {s['SPL@10']:.1f} | {s['SPL@inf']:.1f} | "
                     f"{s['collisions']:.1f} | {s['path_length']:.1f} | {s['latency_ms']:.1f} |")
        csv.append(",".join(str(round(v, 4)) if isinstance(v, float) else str(v) for v in
                            [m, s["episodes"], s["blocked_share"], s["SR@10"], s["SR@30"], s["SR@50"], s["SR@inf"],
                             s["SPL@10"], s["SPL@30"], s["SPL@50"], s["SPL@inf"], s["collisions"], s["path_length"],
                             s["latency_ms"]]))
    (Path(out_dir) / "table.md").write_text("\n".join(lines) + "\n")
    (Path(out_dir) / "table.csv").write_text("\n".join(csv) + "\n")
    return "\n".join(lines), summaries


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff eval", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="procedural-test", choices=["procedural-test"])
    ap.add_argument("--quick", action="store_true", help="3 scenes x 2 episodes (CI size)")
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--methods", default="loc_astar,glocdiff")
    ap.add_argument("--models", default="models")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--out", default="results/eval")
    args = ap.parse_args(argv)
    if args.quick:
        args.scenes, args.episodes = 3, 2
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    for m in methods:
        if m not in METHODS:
            ap.error(f"unknown method {m!r}; choose from {', '.join(METHODS)}")
    from tqdm import tqdm

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = [TEST_FIRST_SEED + i for i in range(args.scenes)]
    t0 = time.time()
    for m in methods:
        path = out / f"{m}.jsonl"
        done = {r["scene"] for r in load_rows(path)}
        todo = [s for s in seeds if s not in done]
        with mp.get_context("spawn").Pool(args.workers) as pool, open(path, "a") as f, \
                tqdm(total=len(todo), desc=m, unit="scene") as bar:
            for rows in pool.imap_unordered(_run_scene_args, [(s, m, args.episodes, args.models) for s in todo]):
                for r in rows:
                    f.write(json.dumps(r) + "\n")
                f.flush()
                bar.update(1)
    text, _ = table(out, methods)
    print(text)
    print(f"eval: {time.time() - t0:.0f} s on {args.workers} workers -> {out}/table.md")
    return 0


def _run_scene_args(a):
    return run_scene(*a, None)


if __name__ == "__main__":
    raise SystemExit(main())
