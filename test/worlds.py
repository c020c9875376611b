"""Small worlds built in code for the tests."""
import numpy as np

from glocdiff_ros.core.floorplan import FloorPlan


def three_rooms() -> FloorPlan:
    """A 6 m x 4 m plan at 0.1 m: outer walls, two inner walls with doors,
    and a solid block in the third room centred at (4.0, 1.2)."""
    occ = np.zeros((40, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[:, 20] = True
    occ[15:25, 20] = False  # door
    occ[:, 40] = True
    occ[5:15, 40] = False
    occ[26:39, 43:58] = True  # a solid block (a pillar drawn on the plan): 1.5 m x 1.3 m
    return FloorPlan(np.where(occ, 100, 0).astype(np.int8), 0.1, (-1.0, -2.0, 0.0))


def depth_view(box_depth=None, cols=(26, 38), size=64, fov=90.0, height=0.45):
    """A level camera's depth: the floor, and (box_depth) a box that far ahead in `cols`."""
    import math

    f = (size / 2) / math.tan(math.radians(fov) / 2)
    v = np.arange(size)[:, None] - (size - 1) / 2
    floor = np.where(v > 0, height * f / np.maximum(v, 1e-6), np.inf) * np.ones((1, size))
    depth = floor.astype(np.float32)
    if box_depth is not None:
        h = height - v[:, 0] * box_depth / f                  # the height each row sees at the box
        rows = (h > 0.0) & (h < 0.8)
        depth[np.ix_(rows, np.arange(*cols))] = box_depth
    return depth


# a 6 x 4 m room with two pieces of furniture (segments: (x0, y0), (x1, y1)), for scan odometry
ROOM = [((-3, -2), (3, -2)), ((3, -2), (3, 2)), ((3, 2), (-3, 2)), ((-3, 2), (-3, -2)),
        ((1, 0.5), (1.6, 0.5)), ((1.6, 0.5), (1.6, 1.2)), ((-2, -1), (-1.2, -1))]


def room_ranges(pose, beams=360):
    """A 360-degree scan of ROOM from pose (x, y, yaw): ranges from angle 0 counter-clockwise
    (inf: no return)."""
    x, y, yaw = pose
    ang = np.arange(beams) * 2 * np.pi / beams
    d = np.stack([np.cos(yaw + ang), np.sin(yaw + ang)], 1)
    r = np.full(beams, np.inf)
    for p, q in ROOM:
        p, q = np.asarray(p, float), np.asarray(q, float)
        e = q - p
        den = d[:, 0] * e[1] - d[:, 1] * e[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((p[0] - x) * e[1] - (p[1] - y) * e[0]) / den
            u = ((p[0] - x) * d[:, 1] - (p[1] - y) * d[:, 0]) / den
        hit = (np.abs(den) > 1e-9) & (t > 0) & (u >= 0) & (u <= 1)
        r[hit] = np.minimum(r[hit], t[hit])
    return r


def room_scan(pose, beams=360):
    """ROOM's points seen from pose (x, y, yaw), in the sensor frame, z = 0."""
    r = room_ranges(pose, beams)
    ang = np.arange(beams) * 2 * np.pi / beams
    ok = np.isfinite(r)
    return np.stack([r[ok] * np.cos(ang[ok]), r[ok] * np.sin(ang[ok]), np.zeros(int(ok.sum()))], 1)
