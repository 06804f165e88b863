"""Every scene compiles and steps with noisy controls, in the menagerie style."""

from pathlib import Path

import mujoco
import numpy as np
import pytest
from checks import assert_every_element_named

from sea_mujoco.robots.base import MODELS_DIR

SCENES = sorted(MODELS_DIR.glob("*/scene*.xml"))


def test_there_are_scenes_for_both_robots():
    assert {p.parent.name for p in SCENES} >= {"unicycle", "diff_drive"}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scene_steps_one_second_with_noisy_controls_without_warnings(path: Path):
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    limited = model.actuator_ctrllimited.astype(bool)
    for _ in range(int(round(1.0 / model.opt.timestep))):
        ctrl = rng.normal(scale=1.0, size=model.nu)
        data.ctrl[:] = np.where(limited, np.clip(ctrl, lo, hi), ctrl)
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning), [w.number for w in data.warning]
    assert np.all(np.isfinite(data.qpos))


@pytest.mark.parametrize("path", SCENES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_element_is_named_and_visual_is_split_from_collision(path: Path):
    model = mujoco.MjModel.from_xml_path(str(path))
    assert_every_element_named(model)
    for i in range(model.ngeom):
        name = model.geom(i).name
        if name.endswith("_visual"):
            assert model.geom_group[i] == 2 and model.geom_contype[i] == 0
        elif name.endswith("_collision"):
            assert model.geom_group[i] == 3
    assert {model.camera(i).name for i in range(model.ncam)} >= {"top", "chase"}
