"""The safety controller: everything between a measurement and a control.

Lives here: the belief (RLS + MSEE, `belief`), the safety indices (`safety` for the
paper's (6-9, 45) and dispatch, `approach` for the closest-approach index) and their
synthesis (`synthesis`), the safe-set QP (`qp`, `_qp_kernels`), the controller that
ties one step together (`controller`) and the reference policies (`baseline`).

May import: numpy, proxsuite, numba, `sea_mujoco.config`, `sea_mujoco.errors`.
Never MuJoCo's world, the humans or the experiments: the controller sees only
measurements and the robot's f, g and bounds.
"""
