"""What a wrong pose does to each policy's waypoints, open loop: on clean training samples,
how far the predicted waypoints (mean of K = 8 samples) move when the pose input alone is off
by r m, when the guidance alone is (the recorded path expressed at the wrong pose), and when both
are, as a localization error makes them (why the perturbation ablation shows no closed-loop gap);
and when the floor-plan image is blank or another world's (how much the plan's own encoding is
read, beside the path drawn from it).
Run: source env.sh && python scripts/policy_pose_sensitivity.py  (data/train: glocdiff train --stages data;
the ablation: glocdiff train --ablation no-perturbation). A few minutes on 2 cores."""
import argparse
import tempfile
from pathlib import Path

import numpy as np
import torch

from glocdiff_ros.core.model.glocdiff import GlocDiffNet, ModelConfig
from glocdiff_ros.core.weights import load_module
from glocdiff_ros.tools.train import SampleBank, _pose_goal, _to_agent

ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--data", default="data/train")
ap.add_argument("--chunks", type=int, default=8, help="the last this many chunks of the data")
ap.add_argument("--samples", type=int, default=192)
ap.add_argument("--models", default="GlocDiff=models/glocdiff.safetensors,"
                                    "w/o perturbation=runs/ablations/glocdiff_noperturb.safetensors")
args = ap.parse_args()
chunks = sorted(Path(args.data).glob("chunk_*.npz"))[-args.chunks:]
if not chunks:
    raise SystemExit(f"{args.data}: no chunk_*.npz (make them with: glocdiff train --stages data)")
with tempfile.TemporaryDirectory() as tmp:   # SampleBank reads a folder: one of links to the chosen chunks
    for c in chunks:
        (Path(tmp) / c.name).symlink_to(c.resolve())
        feat = c.with_name(c.name.replace("chunk_", "feat_").replace(".npz", ".npy"))
        (Path(tmp) / feat.name).symlink_to(feat.resolve())
    bank = SampleBank(tmp)
rng = np.random.default_rng(0)
i = rng.choice(bank.n, args.samples, replace=False)
pose = bank.pose[i].astype(np.float64)
meta = bank.meta[bank.cid[i]]
maps, fp_index = np.unique(bank.cid[i], return_inverse=True)
direction = rng.uniform(-np.pi, np.pi, len(i))


def off_by(r):
    p = pose.copy()
    p[:, 0] += r * np.cos(direction)
    p[:, 1] += r * np.sin(direction)
    return p


@torch.no_grad()
def predict(net, told_pose, guidance_pose, plans=None):
    feats = torch.from_numpy(bank.feats[bank.ctx[i]].astype(np.float32))
    plans = bank.floorplans[maps] if plans is None else plans
    fp = net.floorplan(torch.from_numpy(plans)[:, None].float())[torch.from_numpy(fp_index)]
    c_l = net.geometry_guidance(feats, fp, torch.from_numpy(_pose_goal(told_pose, bank.goal[i], meta)))
    guidance = torch.from_numpy(_to_agent(bank.guid[i], guidance_pose).astype(np.float32))
    g = torch.Generator().manual_seed(0)
    return np.stack([net.sample(c_l[b:b + 1], guidance[b:b + 1], 8, generator=g).mean(0).numpy()
                     for b in range(len(i))])


target = _to_agent(bank.wps[i], pose)
print(f"{len(i)} samples of {len(chunks)} chunks; waypoints moved (mean over the horizon, m):")
for spec in args.models.split(","):
    name, path = spec.split("=", 1)
    net = GlocDiffNet(ModelConfig())
    load_module(net, path)
    net.eval()
    base = predict(net, pose, pose)
    cells = [f"{name}: {np.linalg.norm(base - target, axis=-1).mean():.3f} from the expert"]
    for r in (0.5, 1.0):
        wrong = off_by(r)
        for what, told, guided in (("pose input", wrong, pose), ("guidance", pose, wrong), ("both", wrong, wrong)):
            cells.append(f"{r:g} m {what} {np.linalg.norm(predict(net, told, guided) - base, axis=-1).mean():.3f}")
    others = np.stack([bank.floorplans[m] for m in np.roll(np.arange(len(bank.floorplans)), 1)[maps]])
    for what, plans in (("blank plan", np.zeros_like(bank.floorplans[maps])), ("another world's plan", others)):
        cells.append(f"{what} {np.linalg.norm(predict(net, pose, pose, plans) - base, axis=-1).mean():.3f}")
    print("; ".join(cells), flush=True)
