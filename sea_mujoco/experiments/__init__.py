"""Experiments: the one episode loop, the experiment as data, metrics and the paper's figures.

Lives here: the loop and its log (`episode.run_episode`: a policy around the safety
filter around a dm_control task), the safety filter (`filter`), the experiment as
data (`experiment`: TOML files and CLI flags, the paper's run), the interactive
viewer (`interactive`), the per-episode metrics (`metrics`), the Fig. 3 study
(`fig3`) and sweeps over robots, tasks, algorithms, config grids and seeds, local
or on Ray (`sweep`).

May import: `sea_mujoco.control`, `sea_mujoco.world`, `sea_mujoco.robots`,
`sea_mujoco.config`, `sea_mujoco.errors`, and the dm_control tasks
(`sea_mujoco.tasks`, the loop's environment). Data flows down: nothing below imports it.
"""
