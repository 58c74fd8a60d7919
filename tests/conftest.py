"""Shared fixtures: the example problems, loaded once per session."""

from pathlib import Path

import pytest

from spinopt.problem import load_problem

PROBLEMS_DIR = Path(__file__).resolve().parent.parent / "problems"


@pytest.fixture(scope="session")
def problems_dir() -> Path:
    """The directory of example problem files."""
    return PROBLEMS_DIR


@pytest.fixture(scope="session")
def scout():
    """problems/scout_like.yaml: the Scout-like fourth stage at 120 rpm, 0.1 deg thrust misalignment."""
    return load_problem(PROBLEMS_DIR / "scout_like.yaml")


@pytest.fixture(scope="session")
def spherical():
    """problems/spherical_motor.yaml: the Star-24 class motor, I_x/I from 0.82 to 0.32."""
    return load_problem(PROBLEMS_DIR / "spherical_motor.yaml")


@pytest.fixture(scope="module")
def injection(problems_dir):
    """problems/scout_injection.yaml: the Scout-like stage fired at 700 km, 4850 m/s, east."""
    return load_problem(problems_dir / "scout_injection.yaml")
