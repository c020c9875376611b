"""A World as MuJoCo XML: static wall and furniture geoms, a textured floor, and the AGV
(slide-x, slide-y, hinge-yaw joints: a mocap body would never report contacts)."""
from __future__ import annotations

import math

from glocdiff_ros.sim.looks import FLOOR_TEXTURE, FURNITURE_MATERIALS, LIGHTS, TEXTURE, WALL_MATERIALS

WALL_HEIGHT = 2.5
ROBOT_BODY_HEIGHT = 0.35
# The floor plane's render grid (m): the renderer lights per vertex and draws the plane as a
# grid of this spacing, every pass (shadow passes too). Under the plain look's directional light
# the grid changes no pixel, so it is coarse; under the textured looks' ceiling spotlights 0.25 m
# moves a pixel by 0.2 grey levels on average (99th percentile 4 of 255, under the camera's own
# noise) where 0.1 m cost a third of the frame time.
FLOOR_GRID = {"plain": 1.0, "textured": 0.25}
# The shadow map's side (texels). A 96x96 camera cannot tell 256 from 512 (0.002 grey levels
# apart on average, against 1.9 for shadows on or off), and the shadow pass takes 2 ms less.
SHADOW_MAP = 256


def _surface(textured: bool, kind: str, i: int, rgba) -> str:
    """A geom's colour: its own flat rgba, or (textured) one of the look's materials."""
    if not textured:
        return f'rgba="{_rgba(rgba)}"'
    n = WALL_MATERIALS if kind == "wall" else FURNITURE_MATERIALS
    return f'material="{kind}{i % n}" rgba="1 1 1 1"'


def _rgb(c) -> str:
    return " ".join(f"{v:.3f}" for v in list(c)[:3])


def _rgba(c) -> str:
    return " ".join(f"{v:.3f}" for v in (list(c) + [1.0])[:4])


def world_xml(world, robot_radius: float, camera, lidar_height: float, look: str = "plain") -> str:
    """camera: object with width, height, fov_deg, height_m (camera mount height). A look other
    than "plain" gives walls, furniture and floor textured materials and a ceiling's lights,
    whose pixels and settings sim.looks.Look draws after the model is built."""
    textured = look != "plain"
    x0, y0, x1, y1 = world.bounds
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    half = max(x1 - x0, y1 - y0) / 2 + 1.0
    f1, f2 = world.floor_rgb
    geoms = []
    for i, ((wx0, wy0, wx1, wy1), rgba) in enumerate(zip(world.walls, world.wall_rgba)):
        hx, hy = max((wx1 - wx0) / 2, 1e-3), max((wy1 - wy0) / 2, 1e-3)
        geoms.append(f'<geom name="wall{i}" type="box" pos="{(wx0 + wx1) / 2:.4f} {(wy0 + wy1) / 2:.4f} '
                     f'{WALL_HEIGHT / 2:.3f}" size="{hx:.4f} {hy:.4f} {WALL_HEIGHT / 2:.3f}" '
                     f'{_surface(textured, "wall", i, rgba)} class="static"/>')
    for i, f in enumerate(world.furniture):
        if f.shape == "cylinder":
            geoms.append(f'<geom name="furn{i}" type="cylinder" pos="{f.x:.4f} {f.y:.4f} {f.height / 2:.3f}" '
                         f'size="{f.size[0]:.4f} {f.height / 2:.3f}" {_surface(textured, "furn", i, f.rgba)} class="static"/>')
        else:
            geoms.append(f'<geom name="furn{i}" type="box" pos="{f.x:.4f} {f.y:.4f} {f.height / 2:.3f}" '
                         f'euler="0 0 {f.yaw:.5f}" size="{f.size[0]:.4f} {f.size[1]:.4f} {f.height / 2:.3f}" '
                         f'{_surface(textured, "furn", i, f.rgba)} class="static"/>')
    fovy = 2 * math.degrees(math.atan(math.tan(math.radians(camera.fov_deg) / 2) * camera.height / camera.width))
    offw, offh = max(camera.width, 64), max(camera.height, 64)
    if textured:
        assets = [f'<texture name="floor" type="2d" builtin="flat" rgb1="1 1 1" width="{FLOOR_TEXTURE}" '
                  f'height="{FLOOR_TEXTURE}"/>',
                  '<material name="floor" texture="floor" texuniform="true" texrepeat="1 1" reflectance="0"/>']
        for kind, n in (("wall", WALL_MATERIALS), ("furn", FURNITURE_MATERIALS)):
            for k in range(n):
                assets += [f'<texture name="{kind}{k}" type="2d" builtin="flat" rgb1="1 1 1" width="{TEXTURE}" '
                           f'height="{TEXTURE}"/>',
                           f'<material name="{kind}{k}" texture="{kind}{k}" texuniform="true" texrepeat="1 1"/>']
        lights = [f'<light name="ceiling{k}" pos="{cx:.2f} {cy:.2f} 2.3" dir="0 0 -1" diffuse="0.3 0.3 0.3" '
                  f'castshadow="{"true" if k == 0 else "false"}"/>' for k in range(LIGHTS)]
        shadowsize = SHADOW_MAP
    else:
        assets = [f'<texture name="floor" type="2d" builtin="checker" rgb1="{_rgb(f1)}" rgb2="{_rgb(f2)}" '
                  f'width="64" height="64"/>',
                  f'<material name="floor" texture="floor" texrepeat="{2 * half:.1f} {2 * half:.1f}" reflectance="0"/>']
        lights = [f'<light pos="{cx:.2f} {cy:.2f} 6" dir="0 0 -1" diffuse="0.4 0.4 0.4" directional="true" '
                  f'castshadow="false"/>']
        shadowsize = 0
    return f"""<mujoco model="{world.name or 'glocdiff_world'}">
  <compiler angle="radian"/>
  <option timestep="0.02" gravity="0 0 0"/>
  <visual>
    <global offwidth="{offw}" offheight="{offh}"/>
    <quality offsamples="0" shadowsize="{shadowsize}"/>
    <map znear="0.01" zfar="50"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.5 0.5 0.5" specular="0 0 0"/>
  </visual>
  <asset>
    {chr(10).join('    ' + a for a in assets).strip()}
  </asset>
  <default>
    <default class="static"><geom contype="2" conaffinity="1" group="1"/></default>
  </default>
  <worldbody>
    {chr(10).join('    ' + li for li in lights).strip()}
    <geom name="floor" type="plane" pos="{cx:.3f} {cy:.3f} 0" size="{half:.2f} {half:.2f} {FLOOR_GRID['textured' if textured else 'plain']}" material="floor"
          contype="0" conaffinity="0" group="0"/>
    <geom name="ceiling" type="box" pos="{cx:.3f} {cy:.3f} {WALL_HEIGHT + 0.01:.3f}" size="{half:.2f} {half:.2f} 0.01"
          rgba="0.92 0.92 0.9 1" contype="0" conaffinity="0" group="0"/>
    {chr(10).join('    ' + g for g in geoms).strip()}
    <body name="robot" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" damping="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0"/>
      <joint name="yaw" type="hinge" axis="0 0 1" damping="0"/>
      <geom name="chassis" type="cylinder" pos="0 0 {0.03 + ROBOT_BODY_HEIGHT / 2:.3f}"
            size="{robot_radius:.3f} {ROBOT_BODY_HEIGHT / 2:.3f}" rgba="0.9 0.5 0.1 1" contype="1" conaffinity="2"
            group="2" mass="20"/>
      <camera name="rgb" pos="{robot_radius * 0.6:.3f} 0 {camera.height_m:.3f}" xyaxes="0 -1 0 0 0 1" fovy="{fovy:.4f}"/>
      <site name="lidar" pos="0 0 {lidar_height:.3f}" size="0.01"/>
    </body>
  </worldbody>
</mujoco>
"""
