"""Training chunks: what a sample holds, and that it is what the deployed policy will see."""
import numpy as np

from glocdiff_ros.core.geometry import world_to_agent
from glocdiff_ros.tools.dataset import build_chunk
from glocdiff_ros.tools.train import SampleBank, replan_chunk


def test_chunk_holds_consistent_samples(tmp_path):
    seed, n, reached = build_chunk(4242, str(tmp_path), episodes=2, size=(8.0, 9.0))
    assert n > 20 and reached >= 1
    d = np.load(tmp_path / "chunk_0004242.npz")
    assert d["rgb"].shape == (n, 96, 96, 3) and d["rgb"].dtype == np.uint8 and d["rgb"].std() > 5
    assert d["waypoints_w"].shape == (n, 32, 2) and d["guidance_w"].shape == (n, 32, 2)
    # context: 5 frames, the current last, never reaching into another episode or the future
    ctx, ep = d["ctx"], d["episode"]
    assert ctx.shape == (n, 5) and np.all(ctx[:, -1] == np.arange(n))
    assert np.all(np.diff(ctx, axis=1) >= 0) and np.all(ep[ctx] == ep[:, None])
    # labels: in front of the robot at the waypoint spacing; guidance starts at the robot
    i = n // 2
    wp = world_to_agent(d["waypoints_w"][i], d["pose"][i])
    steps = np.linalg.norm(np.diff(wp, axis=0), axis=1)
    assert abs(np.median(steps) - 0.045) < 0.005
    assert np.linalg.norm(wp[0]) < 0.1
    start_gap = np.linalg.norm(d["guidance_w"][:, 0] - d["pose"][:, :2], axis=1)
    assert np.median(start_gap) < 1e-3 and start_gap.max() <= 0.5   # at the robot, or snapped to free space
    assert (tmp_path / "chunk_0004242.npz").read_bytes()[:2] == b"PK"   # a zip of .npy arrays
    assert not any(name.endswith(".pkl") for name in np.load(tmp_path / "chunk_0004242.npz").files)
    assert str(d["look"]) == "randomized"                             # training data: randomised looks


def test_sample_bank_batches_perturb_guidance_but_not_labels(tmp_path):
    build_chunk(4243, str(tmp_path), episodes=1, size=(8.0, 9.0))
    n = len(np.load(tmp_path / "chunk_0004243.npz")["pose"])
    np.save(tmp_path / "feat_0004243.npy", np.random.default_rng(0).normal(size=(n, 256)).astype(np.float16))
    bank = SampleBank(str(tmp_path))
    clean = bank.batch(np.random.default_rng(1), 16, 0.0, pose_noise=False)
    noisy = bank.batch(np.random.default_rng(1), 16, 0.1, pose_noise=True)
    assert clean["feats"].shape == (16, 5, 256) and clean["floorplan"].shape[1:] == (128, 128)
    assert np.allclose(clean["waypoints"], noisy["waypoints"])        # labels: the true body frame
    assert not np.allclose(clean["guidance"], noisy["guidance"])      # inputs: perturbed
    assert np.abs(clean["guidance"][:, 0]).max() < 1e-3              # clean guidance starts at the robot



def test_localization_perturbation_replans_from_the_wrong_position(tmp_path):
    """The replans stage plans every frame's path again from positions off by the localization's
    error, as the planner does under a noisy pose; batches then start the guidance at the
    agent frame's origin (the replanned path starts where the pose says), the paper's Gaussian
    pose noise leaves it at the true start instead, and the labels never move."""
    import pytest

    build_chunk(4244, str(tmp_path), episodes=1, size=(8.0, 9.0))
    n = len(np.load(tmp_path / "chunk_0004244.npz")["pose"])
    np.save(tmp_path / "feat_0004244.npy", np.zeros((n, 256), np.float16))
    with pytest.raises(SystemExit, match="not recorded in world 4244"):
        replan_chunk(tmp_path / "chunk_0004244.npz", k=2)          # the default size: another world
    out = replan_chunk(tmp_path / "chunk_0004244.npz", k=2, size=(8.0, 9.0))
    r = np.load(out)
    assert r["offset"].shape == (n, 2, 2) and r["guidance_w"].shape == (n, 2, 32, 2)
    err = np.linalg.norm(r["offset"], axis=-1)
    assert err.max() <= 1.0 and 0.35 < err.mean() < 0.65              # U(0, 1 m)
    start = np.linalg.norm(r["guidance_w"][:, :, 0] - (np.load(tmp_path / "chunk_0004244.npz")["pose"][:, None, :2]
                                                      + r["offset"]), axis=-1)
    assert np.median(start) < 1e-3                                    # planned from the wrong position
    bank = SampleBank(str(tmp_path), replans=True)
    clean = bank.batch(np.random.default_rng(2), 64, 0.0, pose_noise=False)
    loc = bank.batch(np.random.default_rng(2), 64, 0.0, pose_noise=True, localization_share=1.0)
    paper = bank.batch(np.random.default_rng(2), 64, 0.0, pose_noise=True)
    assert np.allclose(clean["waypoints"], loc["waypoints"])          # labels: the true body frame
    assert np.median(np.abs(loc["guidance"][:, 0]).max(axis=1)) < 1e-3
    assert np.abs(paper["guidance"][:, 0]).max() > 0.05               # the paper's: at the true start
    # the position the policy is told (on the floor-plan image square) is off by up to 1 m
    _, _, res, scale = bank.meta[0]
    moved = np.linalg.norm(loc["pose_goal"][:, :2] - clean["pose_goal"][:, :2], axis=1) * 128 / scale * res
    assert moved.max() <= 1.0 + 1e-5 and moved.max() > 0.3
    with pytest.raises(ValueError, match="replans=True"):
        SampleBank(str(tmp_path)).batch(np.random.default_rng(2), 8, 0.0, localization_share=0.5)


def test_chunks_record_their_look_and_a_folder_of_another_look_is_refused(tmp_path):
    import pytest

    from glocdiff_ros.tools.dataset import chunk_look, main

    build_chunk(4245, str(tmp_path), episodes=1, size=(8.0, 9.0), look="plain")
    assert chunk_look(tmp_path / "chunk_0004245.npz") == "plain"
    with pytest.raises(SystemExit, match="plain look"):
        main(["--out", str(tmp_path), "--worlds", "1", "--first-seed", "4246", "--look", "randomized"])
    assert not (tmp_path / "chunk_0004246.npz").exists()


def test_the_plain_look_share_is_the_first_training_worlds_again_in_the_plain_look(tmp_path):
    from glocdiff_ros.tools.dataset import TRAIN_FIRST_SEED, build_plain_share, chunk_look

    n = build_plain_share(tmp_path, 1, workers=1, episodes=1)
    plain = tmp_path / f"chunk_plain_{TRAIN_FIRST_SEED:07d}.npz"
    assert n > 20 and chunk_look(plain) == "plain"
    assert build_plain_share(tmp_path, 1, workers=1, episodes=1) == 0, "made once, then skipped"
    build_chunk(TRAIN_FIRST_SEED, str(tmp_path), episodes=1)
    a, b = np.load(plain), np.load(tmp_path / f"chunk_{TRAIN_FIRST_SEED:07d}.npz")
    assert str(b["look"]) == "randomized"
    assert np.array_equal(a["pose"], b["pose"]), "the same expert episodes, seen in another look"
    assert not np.array_equal(a["rgb"], b["rgb"])


def test_a_plain_look_share_without_on_policy_rounds_is_refused():
    import pytest

    from glocdiff_ros.tools.train import main

    with pytest.raises(SystemExit) as e:
        main(["--plain-worlds", "40", "--dagger-rounds", "0", "--stages", "policy"])
    assert e.value.code == 2
    with pytest.raises(SystemExit):
        main(["--plain-worlds", "40", "--dagger-rounds", "1", "--look", "plain"])


def test_the_default_recipe_is_the_shipped_one_and_the_plain_look_one_has_no_rounds():
    from glocdiff_ros.tools.train import parse_args

    shipped = parse_args([])
    assert (shipped.look, shipped.dagger_rounds, shipped.plain_worlds) == ("randomized", 1, 40)
    plain = parse_args(["--look", "plain"])
    assert (plain.dagger_rounds, plain.plain_worlds) == (0, 0)
    ablation = parse_args(["--ablation", "no-path"])
    assert (ablation.dagger_rounds, ablation.plain_worlds) == (0, 0)
    assert parse_args(["--dagger-rounds", "2"]).plain_worlds == 40
    assert parse_args(["--dagger-rounds", "0"]).plain_worlds == 0
    assert parse_args(["--plain-worlds", "0"]).dagger_rounds == 1


def test_a_round_done_without_the_plain_look_share_is_not_taken_for_one_with_it(tmp_path):
    import json
    import types

    import pytest

    from glocdiff_ros.tools.train import dagger_round

    (tmp_path / "dagger_round_1.json").write_text(json.dumps({"round": 1, "new_frames": 10}))
    with pytest.raises(SystemExit, match="done with --plain-worlds 0 .*asks for 40"):
        dagger_round(types.SimpleNamespace(data=str(tmp_path), plain_worlds=40), 1, None, None)
    dagger_round(types.SimpleNamespace(data=str(tmp_path), plain_worlds=0), 1, None, None)   # done: skipped
