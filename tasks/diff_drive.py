"""Domain `diff_drive`: a differential-drive base on wheel contacts (models/diff_drive)."""

from sea_mujoco.tasks.hri import make_suite

SUITE = make_suite("diff_drive")
