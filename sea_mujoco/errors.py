"""One exception hierarchy for sea_mujoco.

Every error the package raises on bad input derives from `SeaMujocoError`. The
subclasses also derive from the builtin a caller would expect (`ValueError`,
`FileNotFoundError`), so `except ValueError` keeps working.
"""

from __future__ import annotations


class SeaMujocoError(Exception):
    """Base class of every error raised by sea_mujoco."""


class ConfigError(SeaMujocoError, ValueError):
    """A parameter is out of its allowed range or has the wrong shape."""


class ModelError(SeaMujocoError, ValueError):
    """An MJCF model is malformed or lacks an element the code needs."""


class MeasurementError(SeaMujocoError, ValueError):
    """A measurement is not finite or has the wrong shape."""


class TrackError(SeaMujocoError, ValueError):
    """A recorded human track (CSV) is malformed or too short."""


class RenderError(SeaMujocoError, RuntimeError):
    """The offscreen rendering back-end could not start."""
