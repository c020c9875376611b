"""The `glocdiff` command: bringup, demo, bench, world tools. Subcommands import lazily so
that `glocdiff --help` is fast and a missing optional piece fails only its own command."""
from __future__ import annotations

import argparse
import sys


def _bringup(args) -> int:
    from glocdiff_ros.tools.bringup import lifecycle_options, load_graph, run_graph

    try:
        overrides = parse_sets(args.set)
    except ValueError as e:
        print(f"glocdiff bringup: {e}", file=sys.stderr)
        return 2
    specs = load_graph(args.graph, overrides, one_process=args.one_process, manage=True)
    return run_graph(specs, lifecycle=lifecycle_options(args.graph))


def sets_or_exit(parser, items) -> dict:
    """parse_sets, a bad item ending the command with the parser's usage error."""
    try:
        return parse_sets(items)
    except ValueError as e:
        parser.error(str(e))


def parse_sets(items) -> dict:
    """--set NODE.PARAM=VALUE items -> {node: {param: value}} (values read as YAML)."""
    import yaml

    overrides = {}
    for item in items or []:
        try:
            target, value = item.split("=", 1)
            node, param = target.split(".", 1)
        except ValueError:
            raise ValueError(f"--set wants node.param=value, got {item!r}") from None
        overrides.setdefault(node, {})[param] = yaml.safe_load(value)
    return overrides


def _bench(args) -> int:
    if args.what == "planner":
        from glocdiff_ros.tools.bench_planner import main as bench_main
    elif args.what == "sim":
        from glocdiff_ros.tools.bench_sim import main as bench_main
    elif args.what == "policy":
        from glocdiff_ros.tools.bench_policy import main as bench_main
    elif args.what == "graph":
        from glocdiff_ros.tools.bench_graph import main as bench_main
    elif args.what == "localizer":
        from glocdiff_ros.tools.bench_localizer import main as bench_main
    elif args.what == "bag":
        from glocdiff_ros.tools.bench_bag import main as bench_main
    elif args.what == "eval":
        from glocdiff_ros.tools.bench_eval import main as bench_main
    elif args.what == "depth":
        from glocdiff_ros.tools.bench_depth import main as bench_main
    else:
        print(f"glocdiff bench: unknown benchmark {args.what!r}", file=sys.stderr)
        return 2
    return bench_main(args.rest)


def _world(args) -> int:
    from glocdiff_ros.tools.world_cli import main as world_main

    return world_main(args.rest)


def _demo(args) -> int:
    from glocdiff_ros.tools.demo import main as demo_main

    return demo_main(args.rest)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="glocdiff", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    b = sub.add_parser("bringup", help="start a node graph (params/<graph>.yaml) as separate processes")
    b.add_argument("graph", help="graph file, e.g. params/sim_bringup.yaml")
    b.add_argument("--set", action="append", metavar="NODE.PARAM=VALUE", help="override a node parameter")
    b.add_argument("--one-process", action="store_true", help="the package's nodes in one process on one "
                   "executor, as a component container runs them (log lines prefixed 'container')")
    b.set_defaults(func=_bringup)
    d = sub.add_parser("demo", help="the main job: run the graph on a generated apartment and report")
    d.add_argument("rest", nargs=argparse.REMAINDER)
    d.set_defaults(func=_demo)
    w = sub.add_parser("world", help="generate worlds (procedural or from a Nav2 map) and draw them")
    w.add_argument("rest", nargs=argparse.REMAINDER)
    w.set_defaults(func=_world)
    sub.add_parser("dataset", help="expert episodes in procedural worlds -> training chunks", add_help=False)
    sub.add_parser("train", help="the shipped model: data, depth module, features, policy", add_help=False)
    sub.add_parser("eval", help="closed-loop evaluation (the paper's protocol) in the fast evaluator", add_help=False)
    sub.add_parser("bag", help="record, play and inspect rosbag2-layout MCAP bags", add_help=False)
    sub.add_parser("export", help="the policy's networks as ONNX files (for ONNX Runtime, TensorRT)", add_help=False)
    sub.add_parser("fuzz", help="attack a running sim graph with malformed messages, then drive it to a goal",
                   add_help=False)
    sub.add_parser("faults", help="kill and freeze each node of a running sim graph mid-goal; what the robot does",
                   add_help=False)
    sub.add_parser("soak", help="back-to-back episodes through the sim graph, each node's memory, threads and "
                   "descriptors watched (a load test with --camera-rate, --policy-slowdown)", add_help=False)
    be = sub.add_parser("bench", help="benchmarks that print their figures (last line: JSON)")
    be.add_argument("what", choices=["planner", "sim", "policy", "graph", "bag", "localizer", "eval", "depth"])
    be.add_argument("rest", nargs=argparse.REMAINDER)
    be.set_defaults(func=_bench)
    return p


def main(argv=None) -> int:
    from glocdiff_ros.core.errors import GlocDiffError

    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if argv and argv[0] in ("train", "dataset", "eval", "bag", "export", "fuzz", "faults", "soak"):
        import importlib

        module = {"train": "train", "dataset": "dataset", "eval": "evaluate", "bag": "bag_cli",
                  "export": "export", "fuzz": "fuzz", "faults": "faults", "soak": "soak"}[argv[0]]
        return int(importlib.import_module(f"glocdiff_ros.tools.{module}").main(argv[1:]) or 0)
    if argv and argv[0] in ("demo", "world", "bench"):
        # these hand their own arguments to their own parsers (options included)
        args, rest = parser.parse_known_args(argv[:2] if argv[0] == "bench" else argv[:1])
        args.rest = argv[2:] if argv[0] == "bench" else argv[1:]
    else:
        args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except GlocDiffError as e:
        print(f"glocdiff {args.command}: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
