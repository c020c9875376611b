"""Errors with a named cause, so that nodes can map them to action error codes."""


class GlocDiffError(Exception):
    """Base of every error this package raises on bad input."""


class FloorPlanError(GlocDiffError, ValueError):
    """A map YAML or image that cannot be used as a floor plan; the message names file and field."""


class PlanningError(GlocDiffError):
    """A query the planner cannot answer. `code` is one of the names below."""

    GOAL_OUTSIDE_MAP = "GOAL_OUTSIDE_MAP"
    START_OUTSIDE_MAP = "START_OUTSIDE_MAP"
    GOAL_IN_OBSTACLE = "GOAL_IN_OBSTACLE"
    START_IN_OBSTACLE = "START_IN_OBSTACLE"
    NO_PATH = "NO_PATH"
    INVALID_INPUT = "INVALID_INPUT"

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message
