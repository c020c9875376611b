"""Procedural textures for the simulator's looks, made from numpy noise (no image files).

Two disjoint sets of families: TRAINING_FAMILIES are what randomised training worlds draw
from; HELD_OUT_FAMILIES belong to the held-out look only, so a benchmark in that look shows a
surface structure no training frame had."""
from __future__ import annotations

import math

import cv2
import numpy as np

TRAINING_FAMILIES = ("noise", "stripes", "tiles", "planks", "checker", "speckle", "flat", "marble", "cells",
                     "dots", "carpet", "blotches")
HELD_OUT_FAMILIES = ("parquet", "brick", "weave")


def value_noise(rng, size: int, octaves=(4, 8, 16, 32), aspect: float = 1.0) -> np.ndarray:
    """Smooth noise in [0, 1], (size, size): random grids resized and summed; aspect > 1 stretches
    it along x (wood grain)."""
    out = np.zeros((size, size), np.float32)
    total = 0.0
    for i, k in enumerate(octaves):
        kx = max(2, int(round(k / aspect)))
        grid = rng.random((k, kx)).astype(np.float32)
        out += cv2.resize(grid, (size, size), interpolation=cv2.INTER_CUBIC) * 0.6 ** i
        total += 0.6 ** i
    out /= total
    lo, hi = out.min(), out.max()
    return (out - lo) / max(hi - lo, 1e-6)


def _mix(t: np.ndarray, c0, c1) -> np.ndarray:
    t = t[..., None]
    return (1 - t) * np.asarray(c0, np.float32) + t * np.asarray(c1, np.float32)


def _noise(rng, size, c0, c1):
    return _mix(value_noise(rng, size), c0, c1)


def _stripes(rng, size, c0, c1):
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    angle = rng.choice([0.0, math.pi / 2, rng.uniform(0, math.pi)])
    period = rng.choice([4, 8, 16, 32])            # divides the size: the texture tiles seamlessly
    if angle not in (0.0, math.pi / 2):
        period = float(rng.uniform(6, 24))
    u = xx * math.cos(angle) + yy * math.sin(angle)
    t = (np.sin(2 * math.pi * u / period) > rng.uniform(-0.6, 0.6)).astype(np.float32)
    return _mix(np.clip(t * 0.85 + 0.15 * value_noise(rng, size), 0, 1), c0, c1)


def _tiles(rng, size, c0, c1):
    n = int(rng.choice([2, 4, 8]))
    cell = size // n
    grout = max(1, int(cell * rng.uniform(0.04, 0.12)))
    jitter = rng.uniform(-0.12, 0.12, (n, n, 1)).astype(np.float32)
    base = np.kron(np.ones((n, n, 1), np.float32) + jitter, np.ones((cell, cell, 1), np.float32))
    img = base * np.asarray(c1, np.float32) * (0.9 + 0.1 * value_noise(rng, size)[..., None])
    lines = np.zeros((size, size), bool)
    for k in range(n):
        lines[k * cell:k * cell + grout] = True
        lines[:, k * cell:k * cell + grout] = True
    img[lines] = np.asarray(c0, np.float32)
    return img


def _planks(rng, size, c0, c1):
    """Straight boards with grain along them (a wood-like floor or panelling)."""
    n = int(rng.choice([4, 8]))
    width = size // n
    grain = value_noise(rng, size, octaves=(8, 32, 64), aspect=8.0)
    img = np.empty((size, size, 3), np.float32)
    for k in range(n):
        shade = rng.uniform(0.75, 1.15)
        rows = slice(k * width, (k + 1) * width)
        img[rows] = _mix(grain[rows], c0, c1) * shade
        img[k * width] *= 0.55                       # the joint between two boards
        cut = int(rng.integers(0, size))
        img[rows, cut] *= 0.6                        # a butt joint
    return img


def _checker(rng, size, c0, c1):
    n = int(rng.choice([2, 4, 8, 16]))
    cell = size // n
    yy, xx = np.mgrid[0:size, 0:size]
    t = (((yy // cell) + (xx // cell)) % 2).astype(np.float32)
    return _mix(t, c0, c1)


def _speckle(rng, size, c0, c1):
    """A base with scattered chips (terrazzo, carpet flecks)."""
    img = _mix(0.3 * value_noise(rng, size), c0, c0)
    chips = rng.random((size, size)) < rng.uniform(0.03, 0.15)
    chips = cv2.dilate(chips.astype(np.uint8), np.ones((2, 2), np.uint8)).astype(bool)
    img[chips] = np.asarray(c1, np.float32) * rng.uniform(0.7, 1.1, (int(chips.sum()), 1)).astype(np.float32)
    return img


def _flat(rng, size, c0, c1):
    return _mix(0.08 * value_noise(rng, size), c0, c1)


def _marble(rng, size, c0, c1):
    """Thin veins through a smooth base (stone, polished concrete)."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    angle = rng.uniform(0, math.pi)
    u = (xx * math.cos(angle) + yy * math.sin(angle)) / size
    turbulence = value_noise(rng, size, octaves=(4, 8, 16, 32))
    veins = np.abs(np.sin(2 * math.pi * (rng.uniform(1.5, 4.0) * u + rng.uniform(2.0, 5.0) * turbulence)))
    t = 1.0 - veins ** rng.uniform(0.2, 0.5)
    return _mix(np.clip(0.8 * t + 0.2 * value_noise(rng, size), 0, 1), c0, c1)


def _cells(rng, size, c0, c1):
    """Irregular flagstones (Voronoi cells), each its own shade, with dark seams."""
    n = int(rng.integers(6, 40))
    pts = rng.random((n, 2)).astype(np.float32) * size
    pts = np.concatenate([pts + (dx, dy) for dx in (-size, 0, size) for dy in (-size, 0, size)])  # tiles seamlessly
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    near = np.full((size, size), np.inf, np.float32)      # the nearest and second-nearest centre
    second = np.full((size, size), np.inf, np.float32)
    label = np.zeros((size, size), np.int64)
    for k, (px, py) in enumerate(pts):
        d = (xx - px) ** 2 + (yy - py) ** 2
        closer = d < near
        second = np.where(closer, near, np.minimum(second, d))
        label = np.where(closer, k % n, label)
        near = np.minimum(near, d)
    seam = (np.sqrt(second) - np.sqrt(near)) < rng.uniform(0.8, 2.5)
    shade = rng.uniform(0.7, 1.15, n)[label]
    img = _mix(0.2 * value_noise(rng, size), c1, c1) * shade[..., None].astype(np.float32)
    img[seam] = np.asarray(c0, np.float32)
    return img


def _dots(rng, size, c0, c1):
    """Dots on a regular grid (a rubber floor, perforated panels)."""
    period = int(rng.choice([8, 16, 32]))
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    r = np.hypot((xx % period) - period / 2, (yy % period) - period / 2)
    return _mix((r < period * rng.uniform(0.15, 0.4)).astype(np.float32), c0, c1)


def _carpet(rng, size, c0, c1):
    """Fine, high-contrast loop pile: pixel-scale noise over a faint larger pattern."""
    fine = rng.random((size, size)).astype(np.float32)
    return _mix(np.clip(0.6 * fine + 0.4 * value_noise(rng, size, octaves=(8, 16)), 0, 1), c0, c1)


def _blotches(rng, size, c0, c1):
    """Large soft stains and worn patches: brightness that changes over a metre, as shade does."""
    t = value_noise(rng, size, octaves=(2, 4, 8))
    return _mix(np.clip((t - rng.uniform(0.3, 0.6)) * rng.uniform(2.0, 5.0) + 0.5, 0, 1), c0, c1)


def _parquet(rng, size, c0, c1):
    """Basket-weave parquet at 45 degrees: blocks of short boards, alternating direction."""
    big = size * 2
    n = 8
    block = big // n
    strips = 4
    grain = value_noise(rng, big, octaves=(8, 32, 64), aspect=6.0)
    img = np.empty((big, big, 3), np.float32)
    for i in range(n):
        for j in range(n):
            g = grain[i * block:(i + 1) * block, j * block:(j + 1) * block]
            if (i + j) % 2:
                g = g.T
            tile = _mix(g, c0, c1) * rng.uniform(0.8, 1.1)
            for s in range(strips):                        # the joints between the short boards
                k = s * block // strips
                if (i + j) % 2:
                    tile[:, k] *= 0.6
                else:
                    tile[k] *= 0.6
            img[i * block:(i + 1) * block, j * block:(j + 1) * block] = tile
    rot = cv2.getRotationMatrix2D((big / 2, big / 2), 45.0, 1.0)
    img = cv2.warpAffine(img, rot, (big, big), borderMode=cv2.BORDER_WRAP)
    return img[big // 4:big // 4 + size, big // 4:big // 4 + size]


def _brick(rng, size, c0, c1):
    rows = 8
    h = size // rows
    length = 2 * h
    mortar = max(1, h // 6)
    img = np.empty((size, size, 3), np.float32)
    img[:] = np.asarray(c0, np.float32)
    for r in range(rows):
        offset = (length // 2) * (r % 2)
        for x in range(-offset, size, length):
            shade = rng.uniform(0.75, 1.15)
            x0, x1 = max(0, x + mortar), min(size, x + length)
            img[r * h + mortar:(r + 1) * h, x0:x1] = np.asarray(c1, np.float32) * shade
    return img * (0.85 + 0.15 * value_noise(rng, size)[..., None])


def _weave(rng, size, c0, c1):
    """Woven fabric: over-under threads in two directions."""
    yy, xx = np.mgrid[0:size, 0:size].astype(np.float32)
    period = float(rng.choice([4, 8]))
    warp = 0.5 + 0.5 * np.sin(2 * math.pi * xx / period)
    weft = 0.5 + 0.5 * np.sin(2 * math.pi * yy / period)
    over = ((xx // period + yy // period) % 2).astype(np.float32)
    t = over * warp + (1 - over) * weft
    return _mix(0.7 * t + 0.3 * value_noise(rng, size, octaves=(16, 64)), c0, c1)


_FAMILIES = {"noise": _noise, "stripes": _stripes, "tiles": _tiles, "planks": _planks, "checker": _checker,
             "speckle": _speckle, "flat": _flat, "marble": _marble, "cells": _cells, "dots": _dots,
             "carpet": _carpet, "blotches": _blotches, "parquet": _parquet, "brick": _brick, "weave": _weave}


def make_texture(family: str, rng, size: int, c0, c1) -> np.ndarray:
    """(size, size, 3) uint8 of one family, between colours c0 and c1 (RGB in [0, 1])."""
    if family not in _FAMILIES:
        raise ValueError(f"unknown texture family {family!r}; known: {', '.join(_FAMILIES)}")
    img = _FAMILIES[family](rng, size, c0, c1)
    return np.clip(img * 255.0, 0, 255).astype(np.uint8)
