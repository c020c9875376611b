"""The simulator's looks: seeded, each part switchable, the held-out look's textures kept out
of training worlds, and camera faults that keep a frame a frame."""
import numpy as np
import pytest

from glocdiff_ros.sim.agv import AgvSim, SimConfig
from glocdiff_ros.sim.looks import PARTS, Look, parse_parts
from glocdiff_ros.sim.mjcf import world_xml
from glocdiff_ros.sim.textures import HELD_OUT_FAMILIES, TRAINING_FAMILIES, make_texture
from glocdiff_ros.sim.world import WorldConfig, generate_world

FAULTS = ("exposure", "white_balance", "noise", "motion_blur", "jpeg")


@pytest.fixture(scope="module")
def world():
    return generate_world(900003, WorldConfig(size=(8.0, 10.0), episodes=2))


def _frame(world, look, seed, off=""):
    sim = AgvSim(world, SimConfig(look=look, look_off=off))
    try:
        sim.randomize_look(seed)
        sim.reset(world.episodes[0].start)
        return sim.render()
    finally:
        sim.close()


@pytest.mark.parametrize("look", ["randomized", "held_out"])
def test_same_seed_same_frame_other_seed_other_frame(world, look):
    a, da = _frame(world, look, 4)
    b, db = _frame(world, look, 4)
    c, _ = _frame(world, look, 5)
    assert np.array_equal(a, b) and np.array_equal(da, db)
    assert np.abs(a.astype(int) - c.astype(int)).mean() > 2.0


def test_randomized_frames_differ_from_the_plain_look(world):
    plain, depth_plain = _frame(world, "plain", 0)
    rand, depth_rand = _frame(world, "randomized", 0, off="extrinsics")
    assert np.abs(plain.astype(int) - rand.astype(int)).mean() > 10.0
    assert np.allclose(depth_plain, depth_rand, atol=1e-4, equal_nan=True)   # the look does not move geometry


def test_plain_look_is_the_untextured_world(world):
    xml = world_xml(world, 0.18, SimConfig().camera, 0.3)
    assert 'material="wall0"' not in xml and 'builtin="checker"' in xml and 'shadowsize="0"' in xml
    look = Look("plain")
    rgb = np.full((96, 96, 3), 100, np.uint8)
    assert look.camera(rgb, 0.5, 1.5, 48.0) is rgb


def test_the_plain_floor_grid_changes_no_pixel(world, monkeypatch):
    """The plain look's floor is drawn on a coarse grid because its light is directional: the
    frames match the fine grid's, so the shipped models see what they were trained on."""
    from glocdiff_ros.sim import mjcf

    def frames():
        sim = AgvSim(world, SimConfig())
        try:
            out = []
            for ep in world.episodes:
                sim.reset(ep.start)
                for _ in range(5):
                    sim.step(0.3, 0.3)
                    out.append(sim.render()[0].astype(int))
            return np.stack(out)
        finally:
            sim.close()

    assert mjcf.FLOOR_GRID["plain"] > 0.1
    coarse = frames()
    monkeypatch.setattr(mjcf, "FLOOR_GRID", {**mjcf.FLOOR_GRID, "plain": 0.1})
    fine = frames()
    assert coarse.mean() > 20.0
    assert np.abs(coarse - fine).max() <= 2 and np.abs(coarse - fine).mean() < 0.05


def test_switching_off_scene_parts(world):
    sim = AgvSim(world, SimConfig(look="randomized", look_off="textures,lights,shadows,extrinsics"))
    m = sim.model
    sim.randomize_look(7)
    floor = m.texture("floor").id
    adr = int(m.tex_adr[floor])
    assert (m.tex_data[adr:adr + 3 * 256 * 256] == 255).all()      # textures off: the white placeholders
    assert np.allclose(m.vis.headlight.ambient, 0.45)                # lights off: the fixed headlight
    assert not m.light_castshadow.any()                              # shadows off
    assert np.allclose(m.cam_pos[sim._cam_id], sim._cam_base[0])     # extrinsics off: the mount as built
    sim.close()
    sim = AgvSim(world, SimConfig(look="randomized"))
    sim.randomize_look(7)
    assert not (sim.model.tex_data == 255).all()
    assert not np.allclose(sim.model.cam_pos[sim._cam_id], sim._cam_base[0])
    sim.close()


@pytest.mark.parametrize("part", FAULTS)
def test_each_camera_fault_can_be_switched_alone(world, part):
    rng = np.random.default_rng(0)
    rgb = (rng.random((96, 96, 3)) * 200 + 20).astype(np.uint8)
    look = Look("randomized", off=",".join(p for p in PARTS if p != part))
    sim = AgvSim(world, SimConfig(look="randomized"))
    look.randomize(sim.model, 11, [], [], sim._cam_id, sim._cam_base)
    look.faults.update(jpeg=40, exposure_s=0.03, gain=1.5)
    out = look.camera(rgb, 0.5, 1.5, 48.0)
    assert out.shape == rgb.shape and out.dtype == np.uint8
    assert not np.array_equal(out, rgb), part
    none = Look("randomized", off=",".join(PARTS))
    none.randomize(sim.model, 11, [], [], sim._cam_id, sim._cam_base)
    assert np.array_equal(none.camera(rgb, 0.5, 1.5, 48.0), rgb)
    sim.close()


@pytest.mark.parametrize("look_name", ["randomized", "held_out"])
def test_camera_faults_keep_shape_type_and_range(world, look_name):
    sim = AgvSim(world, SimConfig(look=look_name))
    look = Look(look_name)
    for seed in range(20):
        look.randomize(sim.model, seed, [], [], sim._cam_id, sim._cam_base)
        for rgb in (np.zeros((96, 96, 3), np.uint8), np.full((96, 96, 3), 255, np.uint8),
                    np.random.default_rng(seed).integers(0, 256, (96, 96, 3)).astype(np.uint8)):
            out = look.camera(rgb, 0.5, 1.5, 48.0)
            assert out.shape == (96, 96, 3) and out.dtype == np.uint8 and out.flags.c_contiguous
    sim.close()


def test_held_out_textures_never_appear_in_a_training_world(world):
    assert not set(TRAINING_FAMILIES) & set(HELD_OUT_FAMILIES)
    sim = AgvSim(world, SimConfig(look="randomized"))
    seen = set()
    for seed in range(60):
        sim.randomize_look(seed)
        seen |= {family for family, _ in sim.look.textures.values()}
    assert seen <= set(TRAINING_FAMILIES) and len(seen) >= 5
    sim.close()
    sim = AgvSim(world, SimConfig(look="held_out"))
    assert {family for family, _ in sim.look.textures.values()} == set(HELD_OUT_FAMILIES)
    sim.close()


def test_training_draws_include_dark_against_light_colours_and_dim_metering(world):
    from glocdiff_ros.sim.looks import _training_colours

    rng = np.random.default_rng(0)
    pairs = [_training_colours(rng) for _ in range(300)]
    assert all(0.0 <= c.min() and c.max() <= 1.0 for pair in pairs for c in pair)
    contrast = [abs(float(np.mean(c1) - np.mean(c0))) for c0, c1 in pairs]
    assert 0.15 < np.mean(np.array(contrast) > 0.4) < 0.6      # about a third are dark against light
    sim = AgvSim(world, SimConfig(look="randomized"))
    targets = []
    for seed in range(20):
        sim.randomize_look(seed)
        targets.append(sim.look.faults["auto_target"])
    assert min(targets) < 0.25 and max(targets) > 0.35 and all(0.12 <= t <= 0.5 for t in targets)
    sim.close()


@pytest.mark.parametrize("family", TRAINING_FAMILIES + HELD_OUT_FAMILIES)
def test_every_texture_family_makes_an_image(family):
    img = make_texture(family, np.random.default_rng(1), 128, (0.2, 0.3, 0.4), (0.8, 0.7, 0.6))
    assert img.shape == (128, 128, 3) and img.dtype == np.uint8 and img.std() > 1.0


def test_bad_look_names_are_refused_by_name(world):
    with pytest.raises(ValueError, match="sunny"):
        AgvSim(world, SimConfig(look="sunny"))
    with pytest.raises(ValueError, match="fog"):
        parse_parts("noise,fog")
