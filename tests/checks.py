"""Checks shared by several test modules."""

import mujoco


def assert_every_element_named(model: mujoco.MjModel) -> None:
    """Every body, geom, joint, actuator, sensor, site and camera has a name."""
    for kind, count in [
        (mujoco.mjtObj.mjOBJ_BODY, model.nbody),
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
        (mujoco.mjtObj.mjOBJ_JOINT, model.njnt),
        (mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu),
        (mujoco.mjtObj.mjOBJ_SENSOR, model.nsensor),
        (mujoco.mjtObj.mjOBJ_SITE, model.nsite),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
    ]:
        for i in range(count):
            assert mujoco.mj_id2name(model, kind, i), f"unnamed {kind.name} {i}"
