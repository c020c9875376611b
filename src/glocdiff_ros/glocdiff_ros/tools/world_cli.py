"""`glocdiff world generate|from-map|show|looks`: make worlds and look at them."""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path


def main(argv=None) -> int:
    from glocdiff_ros.sim.topdown import draw_world
    from glocdiff_ros.core.errors import GlocDiffError
    from glocdiff_ros.sim.layout import INDUSTRIAL_STYLES
    from glocdiff_ros.sim.world import World, WorldConfig, generate_world, industrial_config, world_from_map

    ap = argparse.ArgumentParser(prog="glocdiff world", description=__doc__)
    sub = ap.add_subparsers(dest="verb", required=True)
    g = sub.add_parser("generate", help="a procedural world (floor plan, furniture, episodes) into a folder")
    g.add_argument("out", help="output folder")
    g.add_argument("--seed", type=int, default=1)
    g.add_argument("--style", choices=["apartment", "office", *INDUSTRIAL_STYLES], default="apartment",
                   help="warehouse: rows of racks and aisles; depot: a hall of pillars (both on the floor plan)")
    g.add_argument("--size", type=float, nargs=2, default=None, metavar=("MIN", "MAX"),
                   help="range of the outer sides, m (default 8-25; warehouse and depot 30-50)")
    g.add_argument("--episodes", type=int, default=10)
    m = sub.add_parser("from-map", help="a world from any Nav2 map YAML, with seeded furniture")
    m.add_argument("map_yaml")
    m.add_argument("out")
    m.add_argument("--furniture-seed", type=int, default=None, help="omit for no furniture")
    m.add_argument("--episodes", type=int, default=10)
    s = sub.add_parser("show", help="top-down PNG of a world folder and one episode")
    s.add_argument("world", help="world folder")
    s.add_argument("--episode", type=int, default=0)
    s.add_argument("-o", "--output", default=None, help="PNG path (default: <world>/world.png)")
    s.add_argument("--scale", type=int, default=4, help="pixels per floor-plan cell")
    lk = sub.add_parser("looks", help="contact sheet PNG: randomised training looks and the held-out look")
    lk.add_argument("-o", "--output", default="docs/looks/contact-sheet.png")
    lk.add_argument("--worlds", type=int, nargs="+", default=[1000, 1001, 1002, 1003],
                    help="training world seeds, one row of 4 randomised frames each")
    lk.add_argument("--held-out-world", type=int, default=900000, help="a procedural-test world seed")
    args = ap.parse_args(argv)

    if args.verb == "looks":
        return _looks(args)

    if args.verb == "generate":
        config = (industrial_config(args.style, args.episodes) if args.style in INDUSTRIAL_STYLES
                  else WorldConfig(style=args.style, episodes=args.episodes))
        if args.size:
            config = dataclasses.replace(config, size=tuple(args.size))
        try:
            world = generate_world(args.seed, config)
        except GlocDiffError as e:
            ap.error(str(e))
        folder = world.save(args.out)
    elif args.verb == "from-map":
        world = world_from_map(args.map_yaml, args.furniture_seed, WorldConfig(episodes=args.episodes))
        folder = world.save(args.out)
    else:
        world = World.load(args.world)
        if world.episodes and not 0 <= args.episode < len(world.episodes):
            ap.error(f"--episode {args.episode}: the world has {len(world.episodes)} episodes")
        out = Path(args.output or Path(args.world) / "world.png")
        draw_world(world, args.episode if world.episodes else None, args.scale).save(out)
        print(f"wrote {out}")
        return 0
    blocked = sum(e.blocked for e in world.episodes)
    print(f"wrote {folder}: {world.floorplan.size_m[0]:.1f} x {world.floorplan.size_m[1]:.1f} m, "
          f"{len(world.walls)} walls, {len(world.furniture)} furniture, {len(world.episodes)} episodes "
          f"({blocked} with the floor-plan path blocked)")
    return 0


def _looks(args) -> int:
    import cv2

    from glocdiff_ros.sim.sheet import contact_sheet, frames
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    rows, labels = [], []
    for seed in args.worlds:
        world = generate_world(seed, WorldConfig(style="office" if seed % 3 == 0 else "apartment", episodes=8))
        rows.append(frames(world, "randomized", 4, seed=0))
        labels.append(f"randomized look, training world {seed}, 4 episodes")
    world = generate_world(args.held_out_world, WorldConfig(episodes=8))
    rows.append(frames(world, "held_out", 4))
    labels.append(f"held-out look (never trained on), test world {args.held_out_world}")
    rows.append(frames(world, "plain", 4))
    labels.append("plain look (a share of the training data), the same views")
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), contact_sheet(rows, labels)[..., ::-1])
    print(f"wrote {out}: {sum(len(r) for r in rows)} frames")
    return 0
