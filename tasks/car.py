"""Domain `car`: a car-like robot on wheel contacts (models/car)."""

from sea_mujoco.tasks.hri import make_suite

SUITE = make_suite("car")
