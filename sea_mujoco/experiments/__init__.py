"""Experiments: the closed loops, their metrics and the paper's figures.

Lives here: the episode loop and its log (`episode`), the dm_control safety
filter (`filter`), the per-episode metrics (`metrics`), the Fig. 3 study (`fig3`) and sweeps
over robots, tasks, algorithms, config grids and seeds, local or on Ray (`sweep`).

May import: `sea_mujoco.control`, `sea_mujoco.world`, `sea_mujoco.robots`,
`sea_mujoco.config`, `sea_mujoco.errors`. Data flows down: nothing below imports it.
"""
