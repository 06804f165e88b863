"""sea_mujoco: SSA and SEA (Liu & Tomizuka, ACC 2015) for safe human-robot interaction in MuJoCo.

Importing the package picks a headless GL back-end (`sea_mujoco.viz.gl.choose_backend`:
egl when MUJOCO_GL is unset and no display exists) before MuJoCo is loaded.
"""

from sea_mujoco.viz import gl

gl.choose_backend()

# ruff: noqa: E402 - the back-end is chosen before anything imports MuJoCo

from sea_mujoco.config import Config
from sea_mujoco.control.belief import BeliefBank, HumanBelief, Prediction
from sea_mujoco.control.controller import ControlStep, SafetyController
from sea_mujoco.control.qp import QPResult, SafeSetQP
from sea_mujoco.control.safety import SafeSet, safe_set, safety_gradients, safety_index
from sea_mujoco.errors import (
    ConfigError,
    MeasurementError,
    ModelError,
    RenderError,
    SeaMujocoError,
    TrackError,
)

__version__ = "0.1.0"

__all__ = [
    "BeliefBank",
    "Config",
    "ConfigError",
    "ControlStep",
    "HumanBelief",
    "MeasurementError",
    "ModelError",
    "Prediction",
    "QPResult",
    "RenderError",
    "SafeSet",
    "SafeSetQP",
    "SafetyController",
    "SeaMujocoError",
    "TrackError",
    "safe_set",
    "safety_gradients",
    "safety_index",
]
