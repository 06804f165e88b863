"""docs/config.md is generated from Config and must be up to date."""

import dataclasses
from pathlib import Path

from sea_mujoco.config import Config
from sea_mujoco.config_reference import UNITS, field_reasons, reference

DOC = Path(__file__).resolve().parent.parent / "docs" / "config.md"


def test_every_field_has_a_unit_a_default_and_a_reason():
    names = [f.name for f in dataclasses.fields(Config)]
    assert set(UNITS) == set(names)
    reasons = field_reasons()
    for name in names:
        assert len(reasons[name]) > 20, name
    text = reference()
    for f in dataclasses.fields(Config):
        assert f"| `{f.name}` | {UNITS[f.name]} |" in text


def test_the_committed_reference_is_up_to_date():
    assert DOC.read_text() == reference(), (
        "docs/config.md is stale: python -m sea_mujoco.config_reference > docs/config.md"
    )
