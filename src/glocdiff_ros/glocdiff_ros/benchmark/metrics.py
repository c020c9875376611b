"""SR and SPL at each collision threshold, and paired comparisons with intervals."""
from __future__ import annotations

import math

import numpy as np

def tau_name(tau_c) -> str:
    """How the table names a collision threshold: '10', ..., 'inf'."""
    return "inf" if math.isinf(tau_c) else str(int(tau_c))


def summarise(results, taus=(10, 30, 50, math.inf)) -> dict:
    out = {"episodes": len(results), "blocked_share": float(np.mean([r.blocked for r in results]))}
    for tau in taus:
        name = tau_name(tau)
        out[f"SR@{name}"] = 100.0 * float(np.mean([r.success_at(tau) for r in results]))
        out[f"SPL@{name}"] = 100.0 * float(np.mean([r.spl_at(tau) for r in results]))
    out["collisions"] = float(np.mean([r.collisions for r in results]))
    out["path_length"] = float(np.mean([r.path_length for r in results]))
    out["latency_ms"] = float(np.mean([r.latency_ms for r in results]))
    return out


def _scene_resampler(keys, resamples, seed):
    """d (one value per key) -> (mean, 2.5th, 97.5th percentile of the mean over resampled
    scenes): a scene's episodes share a world, so they are not independent."""
    scenes = sorted({k[0] for k in keys})
    index = {s: n for n, s in enumerate(scenes)}
    scene_of = np.array([index[k[0]] for k in keys])
    counts = np.bincount(scene_of, minlength=len(scenes)).astype(float)
    draws = np.random.default_rng(seed).integers(0, len(scenes), size=(resamples, len(scenes)))

    def interval(d):
        d = np.asarray(d, dtype=float)
        sums = np.bincount(scene_of, weights=d, minlength=len(scenes))
        boot = sums[draws].sum(axis=1) / counts[draws].sum(axis=1)
        low, high = np.percentile(boot, [2.5, 97.5])
        return float(d.mean()), float(low), float(high)
    return interval, len(scenes)


def paired_collisions(a: dict, b: dict, resamples=2000, seed=0) -> tuple[float, float, float]:
    """Collisions an episode, a minus b on the episodes both ran, with a 95% interval from
    resampling whole scenes: (difference, low, high)."""
    keys = sorted(set(a) & set(b))
    if not keys:
        raise ValueError("paired_collisions: the two methods share no (scene, episode)")
    interval, _ = _scene_resampler(keys, resamples, seed)
    return interval([a[k].collisions - b[k].collisions for k in keys])


def paired_comparison(a: dict, b: dict, taus=(10, 30, 50, math.inf), resamples=2000, seed=0) -> list[dict]:
    """Method a minus method b on the episodes both ran ({(scene, episode): EpisodeResult}):
    SR and SPL differences in points with a 95% interval from resampling whole scenes, and the
    episodes one reached within tau_c and the other did not. Tells a 6-point gap on 50
    episodes from noise."""
    keys = sorted(set(a) & set(b))
    if not keys:
        raise ValueError("paired_comparison: the two methods share no (scene, episode)")
    interval, n_scenes = _scene_resampler(keys, resamples, seed)
    out = []
    for tau in taus:
        row = {"tau_c": tau_name(tau), "episodes": len(keys), "scenes": n_scenes,
               "a_only": sum(a[k].success_at(tau) and not b[k].success_at(tau) for k in keys),
               "b_only": sum(b[k].success_at(tau) and not a[k].success_at(tau) for k in keys)}
        for metric, value in (("SR", lambda r: float(r.success_at(tau))), ("SPL", lambda r: r.spl_at(tau))):
            mean, low, high = interval([value(a[k]) - value(b[k]) for k in keys])
            row[metric], row[f"{metric}_low"], row[f"{metric}_high"] = 100.0 * mean, 100.0 * low, 100.0 * high
        out.append(row)
    return out
