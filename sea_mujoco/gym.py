"""A Gymnasium door to the suite: `make(domain, task, filter=..., render_mode=...)`.

The environment is `sea_mujoco.suite.load(domain, task)` inside a
`filter.SafetyFilter`, behind the Gymnasium API:

- `reset(seed=...) -> (obs, info)`; `step(action) -> (obs, reward, terminated,
  truncated, info)`. `terminated`: a collision or the goal reached (the task's
  termination); `truncated`: the time limit.
- Observation space: a `Dict` of `Box`es, one per entry of the dm_control
  observation spec (`robot_state`, `goal_relative`, `human_range_bearing`,
  `human_visible`, `collision`; see `tasks.hri.HriTask`), float64; the two
  flags in [0, 1], the others unbounded.
- Action space: `Box(-1, 1, (n_u,), float32)` (n_u = 2 for the unicycle class),
  scaled to the robot's bounds: u_ref = action * u_max ([a_max, omega_max]). The
  filter projects u_ref onto the safe set ("sea", "ssa") or passes it through ("none").
- Reward: progress toward the goal in the step (m).
- `info["cost"]`, as safety-gymnasium's cost: 1.0 on a step that ends closer
  than d_min to any human, else 0.0. A collision is always such a step (d_min
  is larger than the contact distance); `info["collision"]` tells collisions
  apart. `info` also holds the filter's `diagnostics` (margin, active,
  qp_status, slack, distance, u_ref, u, x_pred, X_pred), all but the wall time
  `controller_us`, which `env.unwrapped.diagnostics` keeps.
- `render_mode="rgb_array"`: frames with the belief overlays
  (`render.render`), from the auto-framing camera unless `camera=` says otherwise.

Registered ids: `sea_mujoco/<Domain>-<Task>-v0` (for example
`sea_mujoco/Unicycle-Crossing-v0`); `gymnasium.make(id, filter="ssa")` passes
keywords through.
"""

from __future__ import annotations

from typing import Any

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - exercised without the extra installed
    raise ImportError(
        'sea_mujoco.gym needs gymnasium, an optional extra: pip install "sea_mujoco[gym]"'
    ) from exc

import numpy as np

from sea_mujoco import suite
from sea_mujoco.config import Config
from sea_mujoco.experiments.filter import SafetyFilter
from sea_mujoco.robots.defaults import robot_config

#: Diagnostics that are wall times, left out of `info`.
NONDETERMINISTIC = ("controller_us",)


class SafeHriEnv(gymnasium.Env):
    """One suite task with a safety filter, as a Gymnasium environment (module docstring).

    Args:
        domain: robot ("unicycle", "diff_drive").
        task: scenario (`suite.TASKS_BY_DOMAIN`).
        filter: "sea", "ssa" or "none".
        render_mode: None or "rgb_array".
        cfg: controller and task config (default: the domain's, `robots.defaults.robot_config`).
        width, height, camera: of rendered frames (pixels; see `render.render`).
        seed: seeds the task's random source (scenarios and sensor noise) before
            the first `reset()`; None draws one from the OS.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        domain: str = "unicycle",
        task: str = "crossing",
        filter: str = "sea",  # noqa: A002 - the suite's word
        render_mode: str | None = None,
        cfg: Config | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "auto",
        seed: int | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, "
                f"got {render_mode!r}"
            )
        self.domain, self.task_name, self.filter = domain, task, filter
        self.cfg = cfg or robot_config(domain)
        self.render_mode = render_mode
        self._size, self._camera = (width, height), camera
        self._renderer = None
        if seed is None:
            seed = int(np.random.SeedSequence().generate_state(1)[0])
        self._env = self._load(seed)
        self.metadata = dict(self.metadata, render_fps=round(1.0 / self.cfg.ts))
        spec = self._env.observation_spec()
        bounds = {"human_visible": (0.0, 1.0), "collision": (0.0, 1.0)}  # flags
        self.observation_space = spaces.Dict(
            {
                name: spaces.Box(*bounds.get(name, (-np.inf, np.inf)), s.shape, np.float64)
                for name, s in spec.items()
            }
        )
        action = self._env.action_spec()  # the robot's own u and bounds (unicycle: 2)
        self.action_space = spaces.Box(-1.0, 1.0, shape=action.shape, dtype=np.float32)
        self._u_max = np.asarray(action.maximum, dtype=float)

    def _load(self, seed: int) -> SafetyFilter:
        env = suite.load(self.domain, self.task_name, task_kwargs={"random": seed, "cfg": self.cfg})
        return SafetyFilter(env, self.filter)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start an episode; a `seed` restarts the task's random source (scenario and noise)."""
        super().reset(seed=seed)
        if seed is not None:  # a new task random source: a new environment
            self._close_renderer()
            self._env.close()
            self._env = self._load(seed)
        ts = self._env.reset()
        return self._observation(ts.observation), {"cost": 0.0, "collision": False}

    def step(self, action) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        """Filter u_ref = action * u_max and step the task (module docstring)."""
        u_ref = np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self._u_max
        ts = self._env.step(u_ref)
        env = self._env
        terminated = env.task.get_termination(env.physics) is not None
        truncated = bool(ts.last()) and not terminated
        diagnostics = env.diagnostics
        collision = bool(ts.observation["collision"][0] > 0.0)
        # Wall time differs run to run: kept out of info, so that info is
        # deterministic for a seed (Gymnasium's checker); see `diagnostics`.
        info = {k: v for k, v in diagnostics.items() if k not in NONDETERMINISTIC}
        info["cost"] = float(diagnostics["distance"] < self.cfg.d_min)
        info["collision"] = collision
        return self._observation(ts.observation), float(ts.reward), terminated, truncated, info

    @property
    def diagnostics(self) -> dict[str, Any]:
        """The filter's diagnostics of the last step, `controller_us` (wall time) included."""
        return self._env.diagnostics

    def render(self) -> np.ndarray | None:
        """The current frame with the belief overlays (rgb_array), or None without a render_mode."""
        if self.render_mode is None:
            return None
        from sea_mujoco.viz.render import Overlays, make_renderer, render

        physics = self._env.physics
        width, height = self._size
        if self._renderer is None:
            self._renderer = make_renderer(physics.model.ptr, width, height)
        overlays = Overlays.from_filter(self._env)
        return render(physics, overlays, self._camera, width, height, self._renderer)

    def close(self) -> None:
        self._close_renderer()
        self._env.close()

    def _close_renderer(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @staticmethod
    def _observation(observation) -> dict[str, np.ndarray]:
        return {name: np.asarray(value, dtype=np.float64) for name, value in observation.items()}


def make(
    domain: str = "unicycle",
    task: str = "crossing",
    filter: str = "sea",  # noqa: A002 - the suite's word
    render_mode: str | None = None,
    seed: int | None = None,
    **kwargs: Any,
) -> SafeHriEnv:
    """A `SafeHriEnv` (see the module docstring); `seed` makes its episodes reproducible.

    kwargs go to `SafeHriEnv` (cfg, width, height, camera).
    """
    return SafeHriEnv(domain, task, filter, render_mode, seed=seed, **kwargs)


def env_id(domain: str, task: str) -> str:
    """The registered id of (domain, task), e.g. `sea_mujoco/Unicycle-Crossing-v0`."""
    camel = "".join(part.capitalize() for part in domain.split("_"))
    return f"sea_mujoco/{camel}-{''.join(p.capitalize() for p in task.split('_'))}-v0"


for _domain, _task in suite.ALL_TASKS:
    if env_id(_domain, _task) not in gymnasium.registry:
        gymnasium.register(
            env_id(_domain, _task),
            entry_point=SafeHriEnv,
            kwargs={"domain": _domain, "task": _task},
        )
