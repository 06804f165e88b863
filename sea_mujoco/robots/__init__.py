"""Robots: what the controller and the world need of a robot model.

Lives here: the Robot adapters and their registry (`base`) and the kinematic
models' control-affine dynamics f, g (`dynamics`).

May import: mujoco, numpy, `sea_mujoco.config`, `sea_mujoco.errors`.
"""
