"""The OpenGL back-end of MuJoCo's offscreen rendering (the `MUJOCO_GL` variable).

MuJoCo and dm_control read `MUJOCO_GL` once, when they are first imported, so
`choose_backend` runs in `sea_mujoco/__init__.py`, before either loads: with
the variable unset and no display, it sets `egl` (headless GPUs and Mesa) and
logs the choice. An explicit value is kept; `check_backend` tells whether it
can work on this machine.
"""

from __future__ import annotations

import ctypes.util
import importlib.util
import logging
import os
import sys
from collections.abc import MutableMapping

from sea_mujoco.errors import RenderError

log = logging.getLogger("sea_mujoco")

#: Back-ends MuJoCo can render with on Linux.
BACKENDS = ("egl", "glfw", "osmesa")
#: The system library egl and osmesa load (glfw comes with the `glfw` Python package).
LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}
#: Values that turn rendering off (MuJoCo's and dm_control's spellings).
DISABLED = ("disable", "disabled", "off", "false", "0")


def has_display(environ: MutableMapping[str, str] = os.environ) -> bool:
    """Whether an X11 or Wayland display is set."""
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def choose_backend(environ: MutableMapping[str, str] = os.environ) -> str | None:
    """Set MUJOCO_GL=egl when it is unset and no display exists; returns the back-end in use.

    None means unset with a display: MuJoCo then picks glfw itself.
    """
    value = environ.get("MUJOCO_GL", "").strip().lower()
    if value:
        return value
    if has_display(environ):
        return None
    environ["MUJOCO_GL"] = "egl"
    log.info("MUJOCO_GL was unset and no display exists: rendering offscreen with egl")
    if "mujoco" in sys.modules:
        log.warning(
            "mujoco was imported before sea_mujoco and may have chosen glfw already; "
            "set MUJOCO_GL=egl in the environment, or import sea_mujoco first"
        )
    return "egl"


def check_backend(
    display_needed: bool = True, environ: MutableMapping[str, str] = os.environ
) -> None:
    """Raise `RenderError` (naming MUJOCO_GL) when the chosen back-end cannot start here.

    Checks: the value is one MuJoCo knows; its library is installed; and, with
    `display_needed` (about to render), that glfw has a display. Unset or a
    "disable" spelling passes (nothing to load).
    """
    value = environ.get("MUJOCO_GL", "").strip().lower()
    if not value or value in DISABLED:
        return
    hint = "set MUJOCO_GL=egl (headless GPUs and Mesa), or unset it"
    if value not in BACKENDS:
        raise RenderError(
            f"MUJOCO_GL={value!r} is not a rendering back-end; valid ones are {list(BACKENDS)}: "
            f"{hint}"
        )
    if value == "glfw":
        if importlib.util.find_spec("glfw") is None:
            raise RenderError(f"MUJOCO_GL=glfw: the glfw package is not installed: {hint}")
    elif ctypes.util.find_library(LIBRARIES[value]) is None:
        raise RenderError(
            f"MUJOCO_GL={value}: the {LIBRARIES[value]} library is not installed on this "
            f"machine: {hint}"
        )
    if display_needed and value == "glfw" and not has_display(environ):
        raise RenderError(
            f"MUJOCO_GL={value} needs a display and none is set (DISPLAY is empty). "
            "Set the environment variable MUJOCO_GL to egl for offscreen rendering"
        )
