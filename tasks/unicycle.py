"""Domain `unicycle`: the paper's vehicle (models/unicycle)."""

from sea_mujoco.tasks.hri import make_suite

SUITE = make_suite("unicycle")
