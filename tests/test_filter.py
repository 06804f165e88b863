import numpy as np
import pytest

from sea_mujoco import suite
from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError
from sea_mujoco.experiments.filter import SafetyFilter, run_filtered_episode

SEEDS = range(20)


@pytest.mark.parametrize(
    ("task", "policy"),
    [
        ("crossing", "goal"),
        ("head_on", "goal"),
        ("overtaking", "goal"),
        ("crossing", "random"),
        ("overtaking", "random"),
    ],
)
def test_sea_wrapped_policies_never_collide(task, policy):
    collisions = [
        run_filtered_episode("unicycle", task, "sea", policy, s)["collisions"] for s in SEEDS
    ]
    assert sum(collisions) == 0


def test_sea_wrapped_random_policy_head_on_under_the_paper_index():
    """The paper's index (Config.paper()). Known limit, measured: 2 collisions in 20
    seeds (seeds 6 and 9; unwrapped: 10 of 20). The default approach index has 0 in
    50 seeds on every cell (tests/test_feasibility_bars.py, scripts/feasibility_table.py).

    The random policy leaves the robot almost at rest, heading across the path
    of a scripted human who walks straight through it. At v ~ 0 with the human
    abeam, L of (45) vanishes: the rows are infeasible and the least-violation
    answer alternates between box corners. Which seeds end in contact depends
    on 1e-8-level differences of that answer (1 seed with the unscaled slack
    problem, 2 with the scaled one); the count is the measurement, not a goal.
    """
    cfg = Config.paper()
    collisions = [
        run_filtered_episode("unicycle", "head_on", "sea", "random", s, cfg)["collisions"]
        for s in SEEDS
    ]
    assert sum(collisions) <= 2


def test_unwrapped_goal_policy_collides_where_sea_does_not():
    """The filter's effect, measured: the same policy and seeds with filter none."""
    none = [run_filtered_episode("unicycle", "head_on", "none", "goal", s) for s in range(5)]
    assert sum(r["collisions"] for r in none) >= 4


def test_crowd_far_fewer_collisions_than_unwrapped():
    seeds = range(10)
    sea = sum(
        run_filtered_episode("unicycle", "crowd", "sea", "goal", s)["collisions"] for s in seeds
    )
    none = sum(
        run_filtered_episode("unicycle", "crowd", "none", "goal", s)["collisions"] for s in seeds
    )
    assert none >= 5 and sea <= none // 4


def test_none_is_a_pass_through():
    a = SafetyFilter(suite.load("unicycle", "crossing", task_kwargs={"random": 3}), "none")
    b = suite.load("unicycle", "crossing", task_kwargs={"random": 3})
    a.reset(), b.reset()
    rng = np.random.default_rng(0)
    for _ in range(20):
        u = rng.uniform(-1, 1, 2)
        ta, tb = a.step(u), b.step(u)
        np.testing.assert_array_equal(ta.observation["robot_state"], tb.observation["robot_state"])
        np.testing.assert_array_equal(a.diagnostics["u"], np.clip(u, [-1, -2], [1, 2]))
        assert a.diagnostics["qp_status"] == "unfiltered"


def test_diagnostics_after_each_step():
    env = SafetyFilter(suite.load("unicycle", "head_on", task_kwargs={"random": 1}), "sea")
    env.reset()
    seen_active = False
    for _ in range(60):
        env.step(np.array([1.0, 0.0]))
        d = env.diagnostics
        assert set(d) >= {"margin", "qp_status", "slack", "distance", "controller_us", "u", "u_ref"}
        assert d["qp_status"] in ("solved", "infeasible") and d["distance"] > 0
        assert np.all(np.abs(d["u"]) <= [1.0, 2.0])
        if d["active"].any():
            seen_active = True
            if d["qp_status"] == "solved":
                assert d["slack"] >= -1e-6
    assert seen_active
    assert env.action_spec().shape == (2,) and "robot_state" in env.observation_spec()


def test_bad_filter_name():
    with pytest.raises(ConfigError, match="filter must be one of"):
        SafetyFilter(suite.load("unicycle", "crossing"), "cbf")
    with pytest.raises(ConfigError, match="policy"):
        run_filtered_episode("unicycle", "crossing", "sea", "greedy", 0)
