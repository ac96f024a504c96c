"""Convex polygons on the floor (mm): the convex hull (the C's gait_convex_hull is the same
algorithm), a sole's rectangle and whether a point is inside a polygon with a margin."""
from __future__ import annotations

import math

import numpy as np

from marcha.model.robot import ROBOT, Robot


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def convex_hull(points) -> np.ndarray:
    """Counter-clockwise convex hull (Andrew's monotone chain), collinear points dropped; the
    C version (gait_convex_hull) is the same algorithm."""
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) <= 2:
        return np.array(pts)
    lower, upper = [], []
    for pt in pts:
        while len(lower) >= 2 and _cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    for pt in reversed(pts):
        while len(upper) >= 2 and _cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    return np.array(lower[:-1] + upper[:-1])


def sole_rectangle(foot, robot: Robot = ROBOT) -> np.ndarray:
    hl, hw = robot.sole_length_mm / 2.0, robot.sole_width_mm / 2.0
    x, y = foot[0], foot[1]
    return np.array([[x - hl, y - hw], [x + hl, y - hw], [x + hl, y + hw], [x - hl, y + hw]])


def inside_polygon(pt, poly: np.ndarray, margin: float = 0.0) -> bool:
    """True when pt is inside the CCW convex polygon (or on its edge), at least `margin` mm in."""
    m = len(poly)
    for i in range(m):
        a, b = poly[i], poly[(i + 1) % m]
        e = b - a
        if _cross(a, b, pt) < margin * math.hypot(e[0], e[1]):
            return False
    return True
