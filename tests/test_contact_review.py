"""`scripts/contact_review.py`: whether some manoeuvre of the box avoids a walker's true path."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

from sea_mujoco.robots.dynamics import unicycle_f, unicycle_g, unicycle_reference

_SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _review_module():
    sys.path.insert(0, str(_SCRIPTS))  # it imports fast_walkers beside it
    try:
        spec = importlib.util.spec_from_file_location(
            "contact_review", _SCRIPTS / "contact_review.py"
        )
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(_SCRIPTS))
    return module


class Unicycle:
    f = staticmethod(unicycle_f)
    g = staticmethod(unicycle_g)
    reference = staticmethod(unicycle_reference)


def test_best_clearance_of_a_walker_crossing_the_robots_spot():
    """A unicycle at rest facing +x; a walker at 1 m/s crosses its spot along y, 1 s
    away. Driving forward or back at a_max clears his path by 0.5 m in 1 s (the
    clearance, by hand, is the best manoeuvre's least distance); a walker who has
    reached the robot already cannot be avoided."""
    review = _review_module()
    lo, hi, dt = np.array([-1.0, -2.0]), np.array([1.0, 2.0]), 0.1
    t = dt * np.arange(1, 31)
    walker = np.column_stack([np.zeros_like(t), -1.0 + t])[:, None, :]  # (S, 1, 2)
    best = review.best_clearance(Unicycle, np.zeros(4), lo, hi, walker, dt)
    # straight at a_max: x = t^2 / 2, so at t = 1 s (the walker at the spot) 0.5 m;
    # the closest point of the two paths is a little earlier
    d = np.hypot(0.5 * t**2, -1.0 + t)
    assert 0.9 * d.min() < best < d.min() + 0.05
    caught = np.zeros((5, 1, 2))  # he stands on the robot's spot
    assert review.best_clearance(Unicycle, np.zeros(4), lo, hi, caught, dt) < 0.1
