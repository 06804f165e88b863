"""The safety controller: everything between a measurement and a control.

Lives here: the belief (RLS + MSEE, `belief`), the safety indices (`safety` for the
paper's (6-9, 45) and dispatch, `approach` for the closest-approach index) and their
synthesis (`synthesis`), the safe-set QP (`qp`, `_qp_kernels`), the evasive
manoeuvre where the QP's answer runs into a human (`evasion`), the controller that
ties one step together (`controller`), the comparators BIS compares it with and the
factory `make_controller` for every algorithm (`comparators`), and the reference
policies (`baseline`).

May import: numpy, proxsuite, numba, `sea_mujoco.config`, `sea_mujoco.errors`.
Never MuJoCo's world, the humans or the experiments: the controller sees only
measurements and the robot's f, g and bounds.
"""


def __getattr__(name: str):
    """`make_controller` and `COMPARATORS`, imported on first use (they pull in the QP)."""
    if name in ("make_controller", "COMPARATORS"):
        from sea_mujoco.control import comparators

        return getattr(comparators, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
