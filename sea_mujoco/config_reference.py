"""The config reference (docs/config.md), generated from `Config` itself.

Every field's name, type and default come from the dataclass; its reason is the
comment above it in `sea_mujoco/config.py` (a field right below another without
a comment of its own shares that one's); its unit comes from `UNITS`. Run
`python -m sea_mujoco.config_reference > docs/config.md` after changing
`Config`; a test checks that the committed file is up to date.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import sys

from sea_mujoco import config as config_module
from sea_mujoco.config import Config

#: The unit of every Config field ("-" for a pure number, a name or a flag).
UNITS = {
    "ts": "s",
    "qp_rate": "-",
    "a_max": "m/s^2",
    "omega_max": "rad/s",
    "k_v": "s",
    "k_theta": "1/s",
    "index": "-",
    "d_min": "m",
    "v_max": "m/s",
    "lookahead": "m",
    "horizon": "s",
    "tau_min": "s",
    "approach_eta": "m/s",
    "approach_brake": "m/s^2",
    "approach_go": "m/s^2",
    "approach_go_tau": "s",
    "approach_arc": "-",
    "approach_arc_backup": "-",
    "approach_joint": "-",
    "approach_resolve": "-",
    "evasion": "-",
    "human_accel_max": "m/s^2",
    "accel_after": "s",
    "accel_speed": "m/s",
    "ssa_margin": "m",
    "sea_margin_o": "m",
    "k_phi": "s",
    "eta_r": "m^2/s",
    "lambda_ssa": "m^2/s",
    "lambda_o": "m^2/s",
    "q": "-",
    "forgetting": "-",
    "stabilized_forgetting": "-",
    "w_pos": "m",
    "w_vel": "m/s",
    "dtheta": "-",
    "dtheta_tracking": "-",
    "gain0": "-",
    "theta_mse0": "-",
    "gain_max_trace": "-",
    "forget_after": "s",
    "velocity_smoothing": "-",
    "manoeuvre_false_alarm": "-",
    "sensor_range": "m",
    "sensor_half_fov": "rad",
    "human_sensor_noise": "m",
    "pf_gain": "m^3/s^2",
    "pf_range": "m",
    "sm_rate": "m^2/s",
    "sm_layer": "m^2",
    "zbf_horizon": "s",
    "zbf_gamma": "1/s",
    "sss_gamma": "1/s",
}


def field_reasons() -> dict[str, str]:
    """{field: the comment above it in config.py}, comments joined into one paragraph."""
    source = inspect.getsource(config_module)
    lines = source.splitlines()
    tree = ast.parse(source)
    cls = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Config")
    reasons: dict[str, str] = {}
    last = ""
    for node in cls.body:
        if not (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)):
            continue
        comment: list[str] = []
        i = node.lineno - 2  # the line above, 0-based
        while i >= 0 and lines[i].strip().startswith("#"):
            text = lines[i].strip().lstrip("#").strip()
            if text.startswith("---") or text.endswith("---"):  # a section header
                break
            comment.insert(0, text)
            i -= 1
        if comment:
            last = " ".join(comment)
        reasons[node.target.id] = last
    return reasons


def _default(value) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, tuple):
        return "[" + ", ".join(_default(v) for v in value) + "]"
    return repr(value)


def reference() -> str:
    """docs/config.md: one row per Config field (name, unit, default, reason).

    Raises:
        KeyError: a field without a unit in UNITS or without a comment in config.py.
    """
    reasons = field_reasons()
    rows = []
    for f in dataclasses.fields(Config):
        if f.name not in UNITS:
            raise KeyError(f"Config field {f.name!r} has no unit in config_reference.UNITS")
        if not reasons.get(f.name):
            raise KeyError(f"Config field {f.name!r} has no comment (its reason) in config.py")
        reason = reasons[f.name].replace("|", "\\|")
        rows.append(f"| `{f.name}` | {UNITS[f.name]} | `{_default(f.default)}` | {reason} |")
    head = [
        "# Config reference",
        "",
        "Generated from `sea_mujoco.config.Config` by `python -m sea_mujoco.config_reference"
        " > docs/config.md`; do not edit by hand. Every field can be set in a config TOML",
        "file (`--config FILE.toml`), in an experiment file's `[config]` table, or with",
        "`--set KEY=VALUE`. `Config.paper()` changes `index`, `q` and `velocity_smoothing`",
        "(the paper's set-up); `--index paper` starts from it. A robot's own",
        "`safety_index.json` (beside its MJCF; `models/<robot>/` for the shipped ones) sets",
        "its defaults between the two: explicit values > the robot's file > the defaults",
        "below (`sea_mujoco.robots.defaults`).",
        "",
        "| field | unit | default | reason |",
        "|---|---|---|---|",
    ]
    return "\n".join(head + rows) + "\n"


if __name__ == "__main__":
    sys.stdout.write(reference())
