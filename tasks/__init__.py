"""dm_control task suite of human-robot scenarios: one module per domain (robot).

Loaded through `sea_mujoco.suite`; installed as the package `sea_mujoco.tasks`.
"""
