"""Fixtures shared by soft_arm_bringup's tests."""
from pathlib import Path

import pytest
import yaml

STUDIES = Path(__file__).resolve().parents[4] / "studies"


@pytest.fixture
def step17_rest_law() -> dict:
    """The Step 17 law as the population judged it (studies/population_step17_rest.yaml's variant
    step17_rest): its settings as scenario overrides, a new dict each test."""
    study = yaml.safe_load((STUDIES / "population_step17_rest.yaml").read_text())
    return dict(study["variants"]["step17_rest"])
