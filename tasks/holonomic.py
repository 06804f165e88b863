"""Domain `holonomic`: an omnidirectional base (models/holonomic)."""

from sea_mujoco.tasks.hri import make_suite

SUITE = make_suite("holonomic")
