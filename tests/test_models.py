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


#: Measured, where visual geoms still carry the default density (strict xfails: they
#: fail the day the model is fixed):
#: - the unicycle: 68 kg on top of the 10 kg written (78.2 kg). Massless, its slide
#:   servos (kv 20000) follow their targets a little closer and the paper run's
#:   outcomes move: SSA misses its goal on seed 2 and reaches it on seed 5, keeps d_min
#:   on seed 7, and the cut-in of `tests/test_evasion.py` collides without the
#:   manoeuvre. Kept until the paper's claims are re-measured on it.
#: - the car: 21.7 kg on top of the 10.6 kg written (32.3 kg). Massless, the finite
#:   differences through its tyres' shallower contacts jump: d v / d delta_dot over a
#:   period is -1.54 T_s after the cruise [0.6, 0.3] (0.010 T_s as shipped; rollouts of
#:   +-0.2 give -0.06). Its drive and steering were tuned and measured at 32.3 kg.
#: - the holonomic base: 60.6 kg on top of the 20 kg written (80.6 kg). Massless, its
#:   gap to g falls from 0.095 to 0.024 T_s and its re-synthesis takes l = 0.3 m, T =
#:   5 s, tau_0 = 1.0 s; over 20 seeds of the suite 0 cells under 0.99 and 0 collision
#:   events, but SSA under d_min in 26 episodes (3 as shipped), and on the tracks
#:   (`scripts/fast_walkers.py --tracks --robot holonomic`, 60 episodes) SSA collides
#:   once, at fault (episode 22; 0 as shipped).
VISUAL_MASS = {
    "unicycle": "the unicycle's visual geoms carry 68 kg (see VISUAL_MASS)",
    "holonomic": "the holonomic base's visual geoms carry 60.6 kg (see VISUAL_MASS)",
    "car": "the car's visual geoms carry 21.7 kg (see VISUAL_MASS)",
}
ROBOT_MODELS = [
    pytest.param(name, marks=pytest.mark.xfail(strict=True, reason=VISUAL_MASS[name]))
    if name in VISUAL_MASS
    else name
    for name in ("unicycle", "diff_drive", "holonomic", "car")
]


@pytest.mark.parametrize("robot", ROBOT_MODELS)
def test_visual_geoms_carry_no_mass_unless_given_one(robot: str):
    """A visual geom's mass is 0 (density 0 in its class) or written on it (as on the
    car's steering knuckles): the default density of 1000 kg/m^3 adds its volume's."""
    spec = mujoco.MjSpec.from_file(str(MODELS_DIR / robot / f"{robot}.xml"))
    visual = [g for g in spec.geoms if g.name.endswith("_visual")]
    assert visual
    heavy = [g.name for g in visual if np.isnan(g.mass) and g.density != 0.0]
    assert not heavy, heavy
