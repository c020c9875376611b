"""`glocdiff eval`: closed-loop navigation in the fast evaluator, the paper's protocol.

    glocdiff eval                                      # procedural-test, 50 scenes x 10 episodes, every method
    glocdiff eval --quick                              # 3 scenes x 1 episode (CI size)
    glocdiff eval --split validation --scenes 25 --episodes 2   # where settings are tuned
    glocdiff eval --split industrial --scenes 10 --episodes 5 --methods glocdiff,loc_astar,costmap_astar --out results/industrial
    glocdiff eval --map my_map.yaml --scenes 5         # any Nav2 map, furnished with seeds 0..4
    glocdiff eval --map site.yaml --time-per-metre 4   # long routes: max(120 s, 4 s a metre)
    glocdiff eval --methods loc_astar,glocdiff         # a subset

    glocdiff eval --out docs/results/procedural-test --compare glocdiff,map_astar   # pair two logged rows
    glocdiff eval --out docs/results/procedural-test --diagnose glocdiff            # why its episodes fail
    glocdiff eval --graph --scenes 2 --episodes 10 --methods glocdiff --out results/graph   # through the node graph
    glocdiff eval --ray 10.0.0.5:6379                  # the scenes as Ray tasks on a cluster

The fast evaluator runs the nodes' loop (core.loop) with the settings in params/, without DDS;
--graph runs the same episodes through the deployed graph of separate processes, so that any
number of the fast evaluator can be checked on the system that ships.
Held-out worlds (generator seeds from 900000; --split), one worker per core, resumable: every episode
is a JSON line in <out>/<method>.jsonl (its pose trace in <method>.traces.jsonl, which only
the plots read); the table (Markdown + CSV) is rebuilt from those. The benchmark's own record,
committed so that a fresh checkout holds it and resumes it, is docs/results/procedural-test.
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from pathlib import Path

from glocdiff_ros.benchmark.methods import METHODS, weights_for
from glocdiff_ros.benchmark.plots import plot_episodes
from glocdiff_ros.benchmark.runner import run_rows
from glocdiff_ros.benchmark.tables import agreement, comparison, logged_methods, table
from glocdiff_ros.benchmark.splits import SPLITS

# procedural-test: scenes 900000-900099 (the paper's size is the first 50); validation (what
# settings are tuned on, never reported as the benchmark): 900100-900199; industrial: 920000-920099
VALIDATION_FIRST_SEED = SPLITS["validation"].first_seed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="glocdiff eval", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="procedural-test", choices=list(SPLITS),
                    help="held-out worlds: procedural-test (generator seeds 900000-900099), validation "
                         "(900100-900199: tune settings here, report procedural-test) or industrial "
                         "(920000-920099: warehouses and depots 30-50 m across; an episode gets "
                         "max(120 s, 4 s a metre of its shortest path))")
    ap.add_argument("--map", help="a Nav2 map YAML: furnished with seeds 0..scenes-1 (out of distribution)")
    ap.add_argument("--time-per-metre", type=float, default=0.0, metavar="S",
                    help="with --map: an episode gets max(120 s, S x its shortest path), for maps whose routes "
                         "cannot be driven in 120 s (the industrial split's S is 4; 0: the fixed 120 s; a log "
                         "holds one S)")
    ap.add_argument("--quick", action="store_true", help="3 scenes x 1 episode (CI size)")
    ap.add_argument("--scenes", type=int, default=50)
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--first-scene", type=int, default=0, help="skip this many scenes of the split")
    ap.add_argument("--methods", help="comma-separated; default: all (with --compare: none, nothing is run)")
    ap.add_argument("--compare", metavar="A,B", help="A minus B paired on the episodes both rows of --out hold, "
                    "with 95%% intervals (compare_A_vs_B.md); runs nothing unless --methods names rows to run first")
    ap.add_argument("--models", default="models")
    ap.add_argument("--ablations", default="runs/ablations", help="weights of the ablations")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--plots", type=int, default=3, help="trajectory PNGs for this many episodes")
    ap.add_argument("--plot-dir", help="where the PNGs go (default: <out>/plots); drawn from the pose traces "
                    "in --out, so episodes already run are drawn without running them again")
    ap.add_argument("--recovery", default="escape", choices=["escape", "away", "clockwise", "random", "guided"],
                    help="direction of the 45 degree turn after a collision: away from the side that touched "
                         "and the same way again while the robot is wedged, as navigator_node turns (escape, "
                         "default); always away (away); always clockwise (clockwise: the paper's words); "
                         "random; toward where the plan (contact marked) leads (guided: the fast evaluator only)")
    ap.add_argument("--policy-latency", type=float, default=0.0, metavar="S",
                    help="the fast evaluator's predictions take S s of sim time to reach the controller, as "
                         "the graph's do on a real CPU (0: none, the record's protocol; rows logged with it "
                         "go to their own --out)")
    ap.add_argument("--graph", action="store_true",
                    help="drive the episodes through the real node graph (params/sim_bringup.yaml, separate "
                         "processes, sim time, ground-truth localization) instead of the fast evaluator: the "
                         "same log rows, marked loop=graph; one episode at a time")
    ap.add_argument("--agreement", metavar="DIR", help="pair each row of --out with the same row in DIR (e.g. "
                    "--graph's logs against the fast evaluator's): SR@inf of each and the share of episodes whose "
                    "outcome agrees (agreement_<method>.md); runs nothing unless --methods names rows to run first")
    ap.add_argument("--diagnose", metavar="A[,B]", help="sort the failed episodes of these logged rows of --out "
                    "by what their pose traces show (wedged at furniture or a door frame, oscillating, led the "
                    "wrong way, too slow) and give SR by path length (diagnosis_<method>.md); runs nothing")
    ap.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE",
                    help="override a node parameter for this run (as glocdiff bringup --set); the rows log "
                    "the settings digest, so a log holds the episodes of one setting: give each its own --out")
    ap.add_argument("--graph-rtf", type=float, default=1.0, help="with --graph: the simulator's real-time "
                    "factor (1: the policy's compute time costs the robot what it would on this CPU)")
    ap.add_argument("--ray", nargs="?", const="local", default=None, metavar="ADDRESS",
                    help="the fast evaluator's scenes as Ray tasks on the cluster at ADDRESS (with no ADDRESS: "
                         "a local one of --workers CPUs, loopback only); the same log rows, written here")
    ap.add_argument("--out", default="results/eval")
    args = ap.parse_args(argv)
    if args.ray and args.graph:
        ap.error("--ray runs the fast evaluator; --graph drives this machine's node graph: one or the other")
    if args.quick:
        args.scenes, args.episodes = 3, 1
    compare = [m.strip() for m in args.compare.split(",") if m.strip()] if args.compare else []
    if args.compare and len(compare) != 2:
        ap.error(f"--compare takes two methods, A,B; got {args.compare!r}")
    diagnosed = [m.strip() for m in args.diagnose.split(",") if m.strip()] if args.diagnose else []
    chosen = (args.methods if args.methods is not None else "" if compare or args.agreement or diagnosed
              else ",".join(METHODS))
    methods = [m.strip() for m in chosen.split(",") if m.strip()]
    for m in methods + compare + diagnosed:
        if m not in METHODS:
            ap.error(f"unknown method {m!r}; choose from {', '.join(METHODS)}")
    split = SPLITS[args.split]
    if not args.map and args.first_scene + args.scenes > split.scenes:
        ap.error(f"--split {args.split} has {split.scenes} scenes; "
                 f"--first-scene {args.first_scene} --scenes {args.scenes} goes past them")
    if args.time_per_metre and not args.map:
        ap.error(f"--time-per-metre is for --map; the {args.split} split's episodes keep its own time limit")
    if not (math.isfinite(args.time_per_metre) and args.time_per_metre >= 0):
        ap.error(f"--time-per-metre must be a number >= 0, got {args.time_per_metre}")
    if args.map and not Path(args.map).is_file():
        ap.error(f"--map {args.map}: no such file")
    for m in methods:                   # fail before any work when weights are missing
        if METHODS[m].kind != "loc_astar":
            weights_for(METHODS[m], args.models, args.ablations)
    if args.graph and args.recovery != "escape":
        ap.error("--graph turns as navigator_node does: --recovery escape only")
    if args.graph and not (args.graph_rtf > 0):
        ap.error(f"--graph-rtf must be > 0, got {args.graph_rtf}")
    if diagnosed:                       # runs nothing: reads the logs and their traces
        from glocdiff_ros.benchmark.diagnosis import diagnose, report

        for m in diagnosed:
            if not (Path(args.out) / f"{m}.jsonl").exists():
                ap.error(f"--diagnose {m}: {args.out}/{m}.jsonl holds no episodes")
            text = report(diagnose(args.out, m))
            (Path(args.out) / f"diagnosis_{m}.md").write_text(text)
            print(text)
        return 0
    if (compare or args.agreement) and not methods:   # runs nothing: pairs what the folders already hold
        if compare:
            print(comparison(args.out, *compare))
        for m in (logged_methods(args.out) if args.agreement else ()):
            if (Path(args.agreement) / f"{m}.jsonl").exists():
                print(agreement(args.out, args.agreement, m))
        return 0
    first = 0 if args.map else split.first_seed
    seeds = [first + args.first_scene + i for i in range(args.scenes)]
    out = Path(args.out)
    t0 = time.time()
    scene_runner = None
    from glocdiff_ros.tools.cli import parse_sets

    try:
        sets = parse_sets(args.set)
    except ValueError as e:
        ap.error(str(e))
    if args.graph:
        from glocdiff_ros.benchmark.graph import GraphSceneRunner

        scene_runner = GraphSceneRunner(real_time_factor=args.graph_rtf, overrides=sets)
    elif args.ray:
        from glocdiff_ros.benchmark.runner import RaySceneRunner

        if sets:
            ap.error("--set runs on the local workers or the graph, not with --ray")
        scene_runner = RaySceneRunner(args.ray, args.workers)
    with tempfile.TemporaryDirectory(prefix="glocdiff-params-") as tmp:
        params_dir = None
        if sets and not args.graph:      # the workers read their settings from files, as the nodes do
            from glocdiff_ros.benchmark.methods import EVALUATOR_NODES
            from glocdiff_ros.core.errors import GlocDiffError
            from glocdiff_ros.core.settings import params_with

            unread = sorted(set(sets) - set(EVALUATOR_NODES))
            if unread:
                ap.error(f"--set {unread[0]}: the fast evaluator does not read that node's parameters (it reads "
                         f"{', '.join(EVALUATOR_NODES)}; its methods name the pose source, e.g. "
                         "glocdiff_lidar_wheel); run it with --graph")

            try:
                params_dir = params_with(sets, tmp)
            except GlocDiffError as e:
                ap.error(str(e))
        run_rows(out, methods, seeds, args.episodes, args.models, args.ablations, args.workers, args.recovery,
                 args.map, scene_runner, policy_latency=args.policy_latency, time_per_metre=args.time_per_metre,
                 params_dir=params_dir)
    elapsed = time.time() - t0
    text, _ = table(out, logged_methods(out))
    pngs = plot_episodes(out, methods, seeds, args.episodes, args.map, args.plots, args.plot_dir) if args.plots else []
    print(text)
    for png in pngs:
        print(f"eval: trajectories -> {png}")
    if args.plots and not pngs:
        print(f"eval: no trajectory PNGs: {out} holds no pose traces of these episodes (<method>.traces.jsonl "
              "stays where the episodes ran; it is not committed)")
    if compare:
        print(comparison(out, *compare))
    for m in methods if args.agreement else ():
        print(agreement(out, args.agreement, m))
    print(f"eval: {elapsed:.0f} s on {args.workers} workers -> {out}/table.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
