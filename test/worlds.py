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
