"""Robots: what the controller and the world need of a robot model.

Lives here: a robot as data, its MJCF plus a TOML description (`description`);
the kinematic classes (unicycle, diff_drive, holonomic, bicycle), their registry
and `resolve_robot` (names, MJCF paths, `module:Class`, the entry-point group
`sea_mujoco.robots`) (`base`); and the classes' control-affine dynamics f, g and
reference points (`dynamics`).

May import: mujoco, numpy, `sea_mujoco.config`, `sea_mujoco.errors`.
"""
