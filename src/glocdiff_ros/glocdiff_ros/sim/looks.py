"""What the simulated camera sees: the look of a world, and the camera's faults.

- "plain": flat-coloured walls and furniture on a checkered floor under one fixed light, as
  the simulator has always rendered (the model shipped before was trained on it alone; the
  shipped one sees it in a share of its data).
- "randomized": domain randomisation for training data: procedural textures (textures.py,
  TRAINING_FAMILIES), colours (a third of them dark against light), a ceiling grid of lights
  with random spacing, colour and intensity, shadows, and on every frame the camera's faults
  (exposure and white-balance jitter, an auto-exposure that meters toward a brightness of its
  own, Gaussian and shot noise, motion blur from the robot's speed, JPEG artefacts) and a
  per-episode mount error (height, pitch). A real camera should be one more variation.
- "held_out": a look no training world uses, for the benchmark only: parquet floor, brick
  walls, woven furniture (HELD_OUT_FAMILIES), warm light with strong shadows, and its own
  camera model (vignetting, a soft lens, a different tone curve).

Each part can be switched off by name (PARTS); everything is seeded: the same seed gives the
same frame."""
from __future__ import annotations

import math

import cv2
import numpy as np

from glocdiff_ros.sim.textures import TRAINING_FAMILIES, make_texture

LOOKS = ("plain", "randomized", "held_out")
PARTS = ("textures", "lights", "shadows", "exposure", "white_balance", "noise", "motion_blur", "jpeg",
         "extrinsics", "lens")
WALL_MATERIALS = 4
FURNITURE_MATERIALS = 4
LIGHTS = 3
# Randomised episodes whose nearest light casts shadows. The renderer's shadow pass is not cheap
# here (software GL: a frame with shadows takes about twice as long), so a quarter of the
# training episodes have them; the held-out look always does.
SHADOW_SHARE = 0.25
FLOOR_TEXTURE = 256
TEXTURE = 128


def parse_parts(off: str) -> frozenset:
    """The parts left on when the comma-separated names in `off` are switched off."""
    names = {p.strip() for p in off.split(",") if p.strip()}
    unknown = names - set(PARTS)
    if unknown:
        raise ValueError(f"unknown look part(s) {', '.join(sorted(unknown))}; known: {', '.join(PARTS)}")
    return frozenset(PARTS) - names


def check_look(name: str) -> str:
    if name not in LOOKS:
        raise ValueError(f"unknown look {name!r}; expected one of {', '.join(LOOKS)}")
    return name


class Look:
    """A look's state for one MuJoCo model: what `randomize` drew for the episode, the lights
    it moves with the camera, and the faults it adds to each frame."""

    def __init__(self, name: str = "plain", off: str = ""):
        self.name = check_look(name)
        self.parts = parse_parts(off)
        self.textures: dict = {}        # texture name -> (size, size, 3) uint8
        self.faults = {}
        self.rng = np.random.default_rng(0)

    @property
    def active(self) -> bool:
        return self.name != "plain"

    def on(self, part: str) -> bool:
        return self.active and part in self.parts

    # -- per episode ------------------------------------------------------------------------
    def randomize(self, model, seed, wall_geoms, furniture_geoms, camera_id, camera_base) -> list:
        """Draw this episode's look into the model -> the texture ids whose pixels changed (the
        renderer uploads them). camera_base: the mount's (pos, quat) as built."""
        rng = np.random.default_rng(seed)
        self.rng = np.random.default_rng(rng.integers(1 << 62))
        if not self.active:
            return []
        held = self.name == "held_out"
        changed = []
        if "textures" in self.parts:
            changed = self._draw_textures(model, rng, held)
            self._tint(model, rng, wall_geoms, furniture_geoms, held)
        self._draw_lights(model, rng, held)
        self._draw_camera(model, rng, held, camera_id, camera_base)
        return changed

    def _draw_textures(self, model, rng, held) -> list:
        changed = []
        for t in range(model.ntex):
            name = model.texture(t).name
            kind = name.rstrip("0123456789")
            if kind not in ("floor", "wall", "furn"):
                continue
            size = int(model.tex_width[t])
            if held:
                family = {"floor": "parquet", "wall": "brick", "furn": "weave"}[kind]
                c0, c1 = _held_out_colours(rng, kind)
            else:
                family = str(rng.choice(TRAINING_FAMILIES))
                c0, c1 = _training_colours(rng)
            img = make_texture(family, rng, size, c0, c1)
            self.textures[name] = (family, img)
            adr, nch = int(model.tex_adr[t]), int(model.tex_nchannel[t])
            pixels = img if nch == 3 else np.concatenate([img, np.full(img.shape[:2] + (1,), 255, np.uint8)], -1)
            model.tex_data[adr:adr + pixels.size] = np.flipud(pixels).ravel()
            changed.append(t)
            repeat = 1.0 / (rng.uniform(0.8, 3.0) if kind == "floor" else rng.uniform(0.5, 2.0))
            if held:
                repeat = 1.0 / {"floor": 1.6, "wall": 1.2, "furn": 0.5}[kind]
            mat = model.material(name).id
            model.mat_texrepeat[mat] = (repeat, repeat)
        return changed

    def _tint(self, model, rng, wall_geoms, furniture_geoms, held):
        """Each geom a slightly different shade of its material (walls of one room differ)."""
        spread = 0.05 if held else 0.25
        for g in list(wall_geoms) + list(furniture_geoms):
            model.geom_rgba[g, :3] = np.clip(1.0 - np.abs(rng.normal(0, spread, 3)), 0.3, 1.0)
        ceiling = mujoco_id(model, "ceiling")
        if ceiling is not None:
            model.geom_rgba[ceiling, :3] = (0.85, 0.8, 0.72) if held else rng.uniform(0.5, 1.0) * (
                1.0 - np.abs(rng.normal(0, 0.1, 3)))

    def _draw_lights(self, model, rng, held):
        vis = model.vis.headlight
        lights = self.on("lights")
        if held:
            vis.ambient[:] = 0.14
            vis.diffuse[:] = 0.05
            spacing = 4.0
            offset = rng.uniform(0, spacing, 2)
            colours = [np.array([1.0, 0.72, 0.45]) * k for k in (1.2, 0.6, 0.45)]
            tilt = rng.normal(0, 0.15, 2)
        elif lights:
            vis.ambient[:] = rng.uniform(0.05, 0.5)
            vis.diffuse[:] = rng.uniform(0.0, 0.4)
            spacing = float(rng.uniform(3.0, 6.0))
            offset = rng.uniform(0, spacing, 2)
            warm, cool = np.array([1.0, 0.8, 0.6]), np.array([0.8, 0.9, 1.0])
            colours = []
            for _ in range(LIGHTS):
                t = rng.uniform()
                colours.append(((1 - t) * warm + t * cool) * rng.uniform(0.2, 0.9))
            tilt = rng.normal(0, 0.3, 2)
        else:
            vis.ambient[:] = 0.45
            vis.diffuse[:] = 0.5
            spacing, offset, colours, tilt = 4.0, np.zeros(2), [np.full(3, 0.3)] * LIGHTS, np.zeros(2)
        self.grid = (spacing, offset)
        for i in range(min(LIGHTS, model.nlight)):
            model.light_diffuse[i] = colours[i]
            model.light_specular[i] = 0.0
            model.light_attenuation[i] = (1.0, 0.0, 0.05 if held else 0.08)
            d = np.array([tilt[0], tilt[1], -1.0])
            model.light_dir[i] = d / np.linalg.norm(d)
            model.light_cutoff[i] = 70.0 if held else float(rng.uniform(50.0, 80.0))
            model.light_castshadow[i] = int(i == 0 and self.on("shadows") and (held or rng.uniform() < SHADOW_SHARE))

    def _draw_camera(self, model, rng, held, camera_id, camera_base):
        pos, quat = camera_base
        model.cam_pos[camera_id] = pos
        model.cam_quat[camera_id] = quat
        if self.on("extrinsics"):
            dz = float(np.clip(rng.normal(0, 0.02), -0.05, 0.05))
            pitch = math.radians(float(np.clip(rng.normal(0, 2.0), -5.0, 5.0)))
            model.cam_pos[camera_id, 2] = pos[2] + dz
            # the camera looks along its -z; pitching it down turns it about its own x axis
            q = np.array([math.cos(-pitch / 2), math.sin(-pitch / 2), 0.0, 0.0])
            model.cam_quat[camera_id] = _quat_mul(quat, q)
        self.faults = {
            "gain": float(np.exp(rng.normal(0, 0.1 if held else 0.3))),
            "auto": float(rng.uniform(0.0, 0.7)),
            # the brightness auto-exposure pulls toward: cameras meter differently, dim rooms stay dim
            "auto_target": 0.45 if held else float(rng.uniform(0.12, 0.5)),
            "wb": (np.array([1.08, 1.0, 0.85]) if held else np.exp(rng.normal(0, 0.08, 3))).astype(np.float32),
            "sigma": float(rng.uniform(0.008, 0.015) if held else rng.uniform(0.002, 0.02)),
            "shot": float(rng.uniform(0.0, 0.003)),
            "exposure_s": float(rng.uniform(0.005, 0.04)),
            "jpeg": int(rng.integers(35, 96)) if (not held and rng.uniform() < 0.7) else 0,
        }

    # -- per frame --------------------------------------------------------------------------
    def place_lights(self, model, data, xy):
        """The ceiling grid's three lights nearest the camera: a building's fixed lights, of
        which only the near ones matter (OpenGL lights are few)."""
        if not self.active:
            return
        spacing, offset = self.grid
        base = np.floor((np.asarray(xy) - offset) / spacing)
        cand = np.array([(base + (i, j)) * spacing + offset + spacing / 2 for i in (-1, 0, 1) for j in (-1, 0, 1)])
        order = np.argsort(np.hypot(*(cand - xy).T))[:LIGHTS]
        for i, k in enumerate(order[:model.nlight]):
            model.light_pos[i] = (cand[k][0], cand[k][1], 2.3)
            data.light_xpos[i] = model.light_pos[i]
            data.light_xdir[i] = model.light_dir[i]

    def camera(self, rgb: np.ndarray, v: float, w: float, focal_px: float) -> np.ndarray:
        """The frame as the look's camera delivers it: same shape, dtype uint8."""
        if not self.active:
            return rgb
        f = self.faults
        held = self.name == "held_out"
        img = rgb.astype(np.float32) / 255.0
        if self.on("motion_blur"):
            length = (abs(w) * focal_px + abs(v) * focal_px * 0.3) * f["exposure_s"]
            if length > 0.5:
                img = _horizontal_blur(img, length)
        if held and self.on("lens"):
            img = cv2.GaussianBlur(img, (0, 0), 0.7)
        if self.on("exposure"):
            gain = f["gain"] * float(np.exp(self.rng.normal(0, 0.04)))
            mean = float(img.mean())
            if mean > 1e-3:                       # auto-exposure pulls part way toward mid-grey
                gain *= (f["auto_target"] / mean) ** f["auto"]
            img = img * min(gain, 4.0)
        if self.on("white_balance"):
            img = img * (f["wb"] * np.exp(self.rng.normal(0, 0.01, 3))).astype(np.float32)
        if held and self.on("lens"):
            img = np.clip(img, 0, 1) ** 0.8 * _vignette(img.shape[:2], 0.35)[..., None]
        if self.on("noise"):
            std = np.sqrt(f["sigma"] ** 2 + f["shot"] * np.clip(img, 0, 1))
            cv2.setRNGSeed(int(self.rng.integers(1 << 31)))   # seeded from the look's generator
            img = img + std * cv2.randn(np.empty_like(img), 0.0, 1.0)   # (4x numpy's speed here)
        out = (np.clip(img, 0, 1) * 255.0 + 0.5).astype(np.uint8)
        if self.on("jpeg") and f["jpeg"]:
            ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, f["jpeg"]])
            out = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if ok else out
        return np.ascontiguousarray(out)


def mujoco_id(model, geom_name: str):
    """A geom's id by name, None when the model has none of that name."""
    try:
        return model.geom(geom_name).id
    except KeyError:
        return None


def _training_colours(rng):
    """A texture's two colours: mostly near each other; in a third of the draws a dark one and a
    light one (dark boards with light joints, black-and-white stone)."""
    c0 = rng.uniform(0.05, 0.95, 3)
    if rng.uniform() < 1 / 3:
        hue = rng.uniform(0.5, 1.0, 3)
        c0, c1 = hue * rng.uniform(0.03, 0.3), hue * rng.uniform(0.6, 1.0)
        return (c0, c1) if rng.uniform() < 0.5 else (c1, c0)
    return c0, np.clip(c0 + rng.normal(0, 0.35, 3), 0.0, 1.0)


def _held_out_colours(rng, kind):
    if kind == "floor":
        base = np.array([0.42, 0.25, 0.12]) * rng.uniform(0.85, 1.15)
        return base, np.clip(base * 1.45, 0, 1)
    if kind == "wall":
        return np.array([0.78, 0.74, 0.68]), np.array([0.58, 0.25, 0.17]) * rng.uniform(0.85, 1.15)
    base = rng.uniform(0.2, 0.6, 3)
    return base * 0.7, base


def _horizontal_blur(img, length: float):
    """A box blur `length` pixels long along the image rows (the robot mostly turns)."""
    n = int(length)
    kernel = np.array([[1.0] * n + [length - n]], np.float32)
    return cv2.filter2D(img, -1, kernel / kernel.sum(), borderType=cv2.BORDER_REPLICATE)


_VIGNETTES: dict = {}


def _vignette(shape, strength):
    key = (shape, strength)
    if key not in _VIGNETTES:
        h, w = shape
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
        _VIGNETTES[key] = (1.0 - strength * r2).astype(np.float32)
    return _VIGNETTES[key]


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])
