"""One digest of what the simulator shows and does. A change of one grey level on a few pixels
moves single episodes, so a log (and a paired comparison) should hold episodes of one simulator:
the digest is logged with each episode and checked like the weights' digest."""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import os

PROBE_SEED = 7                      # a fixed generated world: walls, doors, furniture
PROBE_DRIVE = ((0.0, -1.0, 1.5), (0.5, 0.0, 3.0), (0.4, 0.5, 2.0), (0.6, 0.0, 4.0))  # (v, w, s): 2.5 m, into a wall


def simulator_digest(look: str | None = None, params_dir=None) -> str:
    """The first 12 hex digits of the sha256 of a probe: the generated world's geometry and
    episodes, the camera's RGB and depth and the LiDAR scan at the start and after each leg of
    a fixed drive, the poses, odometry and collisions on the way. look: the sim_agv_node look
    to probe (default: the params file's)."""
    return _digest(look, None if params_dir is None else str(params_dir))


@functools.lru_cache(maxsize=None)
def _digest(look, params_dir) -> str:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np

    from glocdiff_ros.core.settings import node_config
    from glocdiff_ros.sim.agv import AgvSim, SimConfig
    from glocdiff_ros.sim.world import WorldConfig, generate_world

    config = node_config("sim_agv_node", SimConfig, params_dir)
    if look is not None:
        config = dataclasses.replace(config, look=look)
    world = generate_world(PROBE_SEED, WorldConfig(episodes=2))
    sim = AgvSim(world, config)
    h = hashlib.sha256()
    try:
        m = sim.model
        for a in (m.geom_type, m.geom_size, m.geom_pos, m.geom_quat, m.geom_rgba):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(repr([(e.start, e.goal) for e in world.episodes]).encode())
        sim.randomize_look(1)
        sim.reset(world.episodes[0].start, seed=0)

        def observe():
            rgb, depth = sim.render()
            h.update(np.ascontiguousarray(rgb).tobytes())
            h.update(np.ascontiguousarray(depth).tobytes())
            h.update(sim.scan().tobytes())
            h.update(repr((sim.pose, sim.odom, sim.collisions)).encode())

        observe()
        for v, w, seconds in PROBE_DRIVE:
            sim.run(v, w, seconds)
            observe()
    finally:
        sim.close()
    return h.hexdigest()[:12]
