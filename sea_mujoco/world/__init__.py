"""The MuJoCo world: scene assembly, sensing and the humans.

Lives here: the scene (`scene`: MJCF assembly, mocap humans, sensors, contacts),
the range-bearing sensing and the human state rebuilt from it (`sensing`), the
human motion sources (`humans`: scripted, social-force, ORCA, replayed and
interactive) and the scenarios that place them (`scenarios`).

May import: mujoco, numpy, `sea_mujoco.robots`, `sea_mujoco.config`, `sea_mujoco.files`,
`sea_mujoco.errors`. Never the controller.
"""
