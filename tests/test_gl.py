import os
import subprocess
import sys

import pytest

from sea_mujoco.errors import RenderError
from sea_mujoco.viz import gl


def test_unset_without_a_display_picks_egl_and_logs_it(caplog):
    env = {}
    with caplog.at_level("INFO", logger="sea_mujoco"):
        assert gl.choose_backend(env) == "egl"
    assert env["MUJOCO_GL"] == "egl"
    assert "rendering offscreen with egl" in caplog.text


def test_a_display_or_an_explicit_choice_is_left_alone():
    env = {"DISPLAY": ":0"}
    assert gl.choose_backend(env) is None and "MUJOCO_GL" not in env
    env = {"MUJOCO_GL": "osmesa"}
    assert gl.choose_backend(env) == "osmesa" and env["MUJOCO_GL"] == "osmesa"


@pytest.mark.parametrize(
    ("env", "display_needed", "message"),
    [
        ({"MUJOCO_GL": "vulkan"}, False, "MUJOCO_GL='vulkan' is not a rendering back-end"),
        ({"MUJOCO_GL": "glfw"}, True, "needs a display"),
    ],
)
def test_check_backend_names_the_variable(env, display_needed, message):
    with pytest.raises(RenderError, match=message):
        gl.check_backend(display_needed, env)


def test_check_backend_passes_what_can_work():
    gl.check_backend(True, {"MUJOCO_GL": "egl"})
    gl.check_backend(False, {"MUJOCO_GL": "glfw"})  # not rendering: no display needed
    gl.check_backend(True, {"MUJOCO_GL": "disable"})
    gl.check_backend(True, {})


def test_importing_the_package_makes_a_plain_mujoco_renderer_work_headless():
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY")}
    code = (
        "import logging; logging.basicConfig(level=logging.INFO)\n"
        "import sea_mujoco, mujoco\n"
        'm = mujoco.MjModel.from_xml_string(\'<mujoco><worldbody><geom size="1"/></worldbody>'
        "</mujoco>')\n"
        "print(mujoco.Renderer(m, 16, 16).render().shape)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "(16, 16, 3)"
    assert "INFO:sea_mujoco:MUJOCO_GL was unset and no display exists" in proc.stderr
