"""The fast evaluator: deterministic, on the nodes' loop, and Loc-A* behaves as the baseline should."""
import numpy as np

from glocdiff_ros.benchmark.episode import EvalConfig, run_episode
from glocdiff_ros.benchmark.method import GlocDiffMethod, LocAStar
from glocdiff_ros.sim.agv import AgvSim
from glocdiff_ros.sim.world import World, WorldConfig, generate_world, make_episodes


def test_loc_astar_reaches_goals_without_furniture_and_is_deterministic():
    world = generate_world(77, WorldConfig(size=(8.0, 9.0), episodes=3))
    world.furniture = []
    world.episodes = make_episodes(world, 2, 5.0, np.random.default_rng(0))
    sim = AgvSim(world)
    cfg = EvalConfig(max_time=60.0)
    a = [run_episode(world, ep, LocAStar(world), sim, cfg, rng=np.random.default_rng(i)) for i, ep in
         enumerate(world.episodes)]
    b = [run_episode(world, ep, LocAStar(world), sim, cfg, rng=np.random.default_rng(i)) for i, ep in
         enumerate(world.episodes)]
    assert all(r.success and r.collisions == 0 for r in a)
    assert [(r.path_length, r.time) for r in a] == [(r.path_length, r.time) for r in b]
    assert all(r.spl_at(10) > 0.8 for r in a)


def _blocked_corridor():
    """An 8 m x 3 m corridor, a cabinet from wall to wall across it, and an episode through it."""
    from glocdiff_ros.sim.world import Episode, Furniture

    w, h, t = 8.0, 3.0, 0.1
    walls = [(0, 0, w, t), (0, h - t, w, h), (0, 0, t, h), (w - t, 0, w, h)]
    block = Furniture("cabinet", "box", 4.0, 1.5, 0.0, (0.3, 1.45), 1.0, (0.5, 0.5, 0.5, 1.0))
    world = World.from_walls(walls, w, h, furniture=[block])
    ep = Episode(start=(1.0, 1.5, 0.0), goal=(7.0, 1.5), geodesic=6.0, euclidean=6.0, floorplan_length=6.0,
                 blocked=True)
    return world, ep


def test_collision_triggers_the_45_degree_recovery_turn():
    world, ep = _blocked_corridor()
    r = run_episode(world, ep, LocAStar(world), AgvSim(world), EvalConfig(max_time=40.0, max_collisions=5))
    assert not r.success and r.collisions == 5     # the plan goes through the block: it keeps hitting it
    assert r.time < 40.0                           # ... until the limit ends the episode, as the navigator does


def test_the_recovery_turns_the_way_the_protocol_says():
    import math

    import pytest

    from glocdiff_ros.core.geometry import wrap_angle

    world, ep = _blocked_corridor()

    class Recorder(LocAStar):
        def on_collision(self, pose, bearing):   # before the turn
            self.touched = pose

        def plan(self, pose, t):                 # the first call after a turn: what it turned
            if getattr(self, "touched", None) is not None:
                self.turns.append(float(wrap_angle(self.sim.pose[2] - self.touched[2])))
                self.touched = None
            return super().plan(pose, t)

        def path_bearing(self, pose):            # "guided": the plan leads off to the right
            return -1.0

    turned = {}
    for protocol in ("clockwise", "escape", "guided"):
        method, sim = Recorder(world), AgvSim(world)
        method.turns, method.sim = [], sim
        run_episode(world, ep, method, sim, EvalConfig(max_time=20.0, recovery_direction=protocol))
        turned[protocol] = method.turns
    assert all(len(turns) >= 3 for turns in turned.values()), turned
    assert all(a < 0 for a in turned["guided"]), turned   # toward the plan, not escape's way
    # until 45 degrees, checked at the navigator's 20 Hz as navigator_node does, then braked
    # within the controller's acceleration limit: a few degrees past it
    assert all(-math.pi / 4 - 0.15 < a <= -math.pi / 4 for a in turned["clockwise"]), turned
    # escape: head-on, counter-clockwise; wedged at the block, the same way again and again
    assert all(math.pi / 4 <= a < math.pi / 4 + 0.15 for a in turned["escape"]), turned
    with pytest.raises(ValueError, match="recovery_direction"):
        run_episode(world, ep, LocAStar(world), AgvSim(world), EvalConfig(recovery_direction="left"))


def test_a_wedged_robot_backs_out_before_it_turns_again():
    import dataclasses
    import math

    world, ep = _blocked_corridor()

    class Recorder(LocAStar):
        def on_collision(self, pose, bearing):
            self.touched = self.sim.pose

        def plan(self, pose, t):                 # the first call after a recovery: how far it went
            if getattr(self, "touched", None) is not None:
                self.moved.append(math.dist(self.sim.pose[:2], self.touched[:2]))
                self.touched = None
            return super().plan(pose, t)

    moved = {}
    for backup in (0.0, 0.3):
        cfg = EvalConfig(max_time=20.0, max_collisions=4)
        cfg = dataclasses.replace(cfg, recovery=dataclasses.replace(cfg.recovery, backup_distance=backup))
        method, sim = Recorder(world), AgvSim(world)
        method.moved, method.sim = [], sim
        run_episode(world, ep, method, sim, cfg)
        moved[backup] = method.moved
    assert len(moved[0.0]) >= 3 and len(moved[0.3]) >= 3, moved
    assert all(m < 0.05 for m in moved[0.0]), moved            # turning on the spot
    assert moved[0.3][0] < 0.05                                 # the first collision: a turn only
    assert all(0.28 <= m < 0.4 for m in moved[0.3][1:]), moved  # wedged: backed out 0.3 m first


def _shipped_policy():
    from pathlib import Path

    from glocdiff_ros.core.policy import Policy, PolicyConfig

    models = Path(__file__).resolve().parents[1] / "models"
    return Policy.load(PolicyConfig(model_path=str(models / "glocdiff.safetensors"),
                                    depth_path=str(models / "depth_rgb.safetensors"), threads=1, jit=False))


def _glocdiff_at_a_start():
    """(world, policy, sim, GlocDiffMethod reset for the world's first episode, start pose)."""
    world = generate_world(77, WorldConfig(size=(8.0, 9.0), episodes=1))
    policy = _shipped_policy()
    sim = AgvSim(world)
    sim.reset(world.episodes[0].start)
    m = GlocDiffMethod(world, policy, EvalConfig())
    m.reset(sim, np.asarray(world.episodes[0].goal))
    return world, policy, sim, m, tuple(sim.pose)


def test_glocdiff_marks_each_collision_on_the_plan_it_is_guided_by():
    world = generate_world(77, WorldConfig(size=(8.0, 9.0), episodes=1))
    policy = _shipped_policy()
    sim = AgvSim(world)
    start = world.episodes[0].start
    marked = {}
    for name, kw in {"off": {}, "thin": {"contact_map": True, "contact_depth": 0.0},
                     "deep": {"contact_map": True, "contact_depth": 0.5}}.items():
        m = GlocDiffMethod(world, policy, EvalConfig(), **kw)
        m.reset(sim, np.asarray(world.episodes[0].goal))
        m.on_collision(start, 0.0)
        marked[name] = m.planner.marked_cells
        m.reset(sim, np.asarray(world.episodes[0].goal))          # a new episode forgets them
        assert m.planner.marked_cells == 0
    sim.close()
    assert marked["off"] == 0 < marked["thin"] < marked["deep"]


def test_a_refused_plan_holds_the_robot_and_the_episode_goes_on():
    """As the nodes do (planner_node publishes nothing, the controller stops): a pose the
    planner refuses (a noisy reading in a wall) does not end the episode."""
    from glocdiff_ros.core.errors import PlanningError

    world, ep = _blocked_corridor()
    world.furniture = []

    class RefusesAtFirst(LocAStar):
        def plan(self, pose, t):
            if t < 1.0 - 1e-9:
                self.held.append(self.sim.pose)
                raise PlanningError(PlanningError.NO_PATH, "start inside a wall")
            return super().plan(pose, t)

    sim = AgvSim(world)
    method = RefusesAtFirst(world)
    method.held, method.sim = [], sim
    r = run_episode(world, ep, method, sim, EvalConfig(max_time=40.0))
    assert len(method.held) == 20                                    # 1 s of the controller's 20 Hz
    assert np.allclose(np.array(method.held)[:, :2], ep.start[:2], atol=1e-3)   # held still
    assert r.success and r.time > 1.0                                 # then drove there


def test_a_plan_older_than_the_waypoint_timeout_is_not_followed():
    world, ep = _blocked_corridor()
    world.furniture = []

    class OnePlan(LocAStar):
        def plan(self, pose, t):
            self.first = getattr(self, "first", None) or super().plan(pose, t)
            return self.first                                        # never renewed: stamped t = 0

    sim = AgvSim(world)
    r = run_episode(world, ep, OnePlan(world), sim, EvalConfig(max_time=5.0, waypoint_timeout=0.5))
    # followed for 0.5 s (accelerating at 1 m/s^2), then stopped: the robot moved a few cm
    assert not r.success and 0.01 < r.path_length < 0.3, r.path_length


def test_glocdiff_predicts_on_every_context_frame_and_drops_its_plan_at_a_collision():
    world, policy, sim, m, pose = _glocdiff_at_a_start()
    for t in (0.0, 0.1, 0.2, 0.3, 0.4):                            # the camera at 10 Hz
        m.on_frame(sim, pose, t)
    assert len(m.latencies) == 3 and m.plan(pose, 0.4)[0] == 0.4     # context frames 0.2 s apart: a step on each
    m.on_collision(pose, 0.0)
    assert m.plan(pose, 0.45) is None                                # re-predicted only after the turn
    m.on_frame(sim, pose, 0.9)
    assert m.plan(pose, 0.9)[0] == 0.9
    sim.close()


def test_glocdiff_goes_on_with_the_last_guidance_while_it_is_young():
    """planner_node refuses a plan -> policy_node uses the last guidance, re-expressed at the new
    pose, for guidance_timeout; past it no plan is made (the old one goes stale, the robot stops)."""
    import pytest

    from glocdiff_ros.core.errors import PlanningError
    from glocdiff_ros.core.geometry import world_to_agent

    world, policy, sim, m, pose = _glocdiff_at_a_start()
    m.on_frame(sim, pose, 0.0)
    made = m.guidance_map.copy()
    seen, real_step = [], policy.step

    def step(p, goal, guidance, **options):
        seen.append(guidance)
        return real_step(p, goal, guidance, **options)

    policy.step = step

    def refuse(*_):
        raise PlanningError(PlanningError.NO_PATH, "start inside a wall")

    m.planner.plan = refuse
    moved = (pose[0] + 0.2, pose[1], pose[2])
    m.on_frame(sim, moved, 0.4)                                       # 0.4 s old: used
    assert np.allclose(seen[-1], world_to_agent(made, moved))
    with pytest.raises(PlanningError):
        m.on_frame(sim, moved, 1.6)                                   # 1.6 s old: refused on
    assert m.plan(moved, 1.6)[0] == 0.4                               # the last plan stays, and ages
    sim.close()
