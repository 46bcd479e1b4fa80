import re
import tomllib
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from flexfmu.fe import BeamSection, Material

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"


def pytest_configure(config):
    """Stop with one message, not an import error per test module, when the Python that
    runs the tests lacks the project's dependencies (read from pyproject.toml)."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = project["dependencies"] + project["optional-dependencies"]["test"]
    missing = []
    for requirement in wanted:
        name = re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0]
        try:
            metadata.version(name)
        except metadata.PackageNotFoundError:
            missing.append(name)
    if missing:
        pytest.exit(f"this Python lacks the project's dependencies {missing}; set up and run "
                    "the tests as the README says: python3 -m venv .venv && .venv/bin/pip "
                    "install -e '.[test,ansys]' && .venv/bin/python -m pytest", returncode=4)

STEEL = Material(density=7700.0, youngs_modulus=207e9, poisson_ratio=0.3)


@pytest.fixture
def steel():
    return STEEL


@pytest.fixture
def thin_section():
    """Scene B section: 0.01 m along local y, 0.1 m along z (Iz = 8.3333e-9 m^4)."""
    return BeamSection.rectangle(height_y=0.01, width_z=0.1)


def loglog_slope(h, err):
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])


# The torque of pendulum_torque.toml raised to 1e7 N m: far beyond the linear floating
# frame, Newton fails at t = 0.077 s on both paths, a run that stops with a clear error.
EXTREME_TORQUE = ("offset = 1000.0, amplitude = 300.0", "offset = 1e7, amplitude = 0.0")


def scenario_variant(tmp_path, name, *replacements) -> Path:
    """A copy of scenarios/<name> in tmp_path with text replacements (each must match)."""
    text = (SCENARIOS / name).read_text()
    for old, new in replacements:
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path
