"""The benchmark's splits of held-out worlds: their generator seeds, what the worlds are, and
the episodes' time limit.

procedural-test and validation are the paper's kind of building (apartments, every third an
office, 8-25 m across) under the paper's protocol (120 s an episode). industrial is the sites a
warehouse robot drives (warehouses of rack rows and depots of pillars, 30-50 m across, routes
up to 60 m and more), where 120 s cannot be enough: an episode gets
max(120 s, `time_per_metre` x its shortest path), 4 s a metre (half the robot's 0.5 m/s)."""
from __future__ import annotations

import dataclasses

from glocdiff_ros.tools.dataset import TEST_FIRST_SEED


@dataclasses.dataclass(frozen=True)
class Split:
    name: str
    first_seed: int
    scenes: int
    industrial: bool = False
    time_per_metre: float = 0.0     # s of episode time a metre of shortest path (0: the fixed limit)

    def __contains__(self, seed) -> bool:
        return self.first_seed <= int(seed) < self.first_seed + self.scenes

    def world_config(self, seed: int, episodes: int):
        from glocdiff_ros.sim.world import WorldConfig, industrial_config

        if self.industrial:
            return industrial_config("warehouse" if seed % 2 == 0 else "depot", episodes)
        return WorldConfig(style="office" if seed % 3 == 0 else "apartment", episodes=episodes)


SPLITS = {s.name: s for s in (
    Split("procedural-test", TEST_FIRST_SEED, 100),
    Split("validation", TEST_FIRST_SEED + 100, 100),
    Split("industrial", TEST_FIRST_SEED + 20000, 100, industrial=True, time_per_metre=4.0),
)}


def split_of(seed: int) -> Split | None:
    """The split a generator seed belongs to (None: a training world or a --map seed)."""
    return next((s for s in SPLITS.values() if seed in s), None)
