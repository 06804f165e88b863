"""MJCF models shipped with sea_mujoco (package data)."""
