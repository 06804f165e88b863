import dataclasses

import numpy as np
import pytest

from sea_mujoco.config import Config
from sea_mujoco.errors import ConfigError


def test_defaults_are_valid_and_derived_matrices_have_the_right_shape():
    cfg = Config()
    assert cfg.Q.shape == (2, 2)
    assert cfg.W.shape == (4, 4)
    np.testing.assert_array_equal(cfg.u_max, -cfg.u_min)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("forgetting", 1.0, r"forgetting must be in \(0.0, 1.0\)"),
        ("forgetting", 0.0, "forgetting"),
        ("d_min", 0.0, "d_min must be > 0"),
        ("d_min", -1.0, "d_min must be > 0"),
        ("ts", float("nan"), "ts must be finite"),
        ("a_max", "fast", "a_max must be a number"),
        ("lambda_ssa", -0.1, "lambda_ssa must be >= 0"),
        ("q", ((1.0, 0.0), (0.0, -1.0)), "positive definite"),
        ("q", ((1.0, 2.0), (0.0, 1.0)), "symmetric"),
        ("q", ((1.0, 0.0, 0.0),), "2x2"),
        ("dtheta_tracking", 1.0, "dtheta_tracking"),
    ],
)
def test_bad_values_name_the_parameter(field, value, message):
    with pytest.raises(ValueError, match=message):
        Config(**{field: value})


def test_replace_revalidates():
    with pytest.raises(ConfigError, match="k_phi"):
        dataclasses.replace(Config(), k_phi=0.0)


def test_from_mapping_rejects_unknown_keys():
    assert Config.from_mapping({"d_min": 2.5}).d_min == 2.5
    with pytest.raises(ConfigError, match="unknown config key.*dmin"):
        Config.from_mapping({"dmin": 2.5})
