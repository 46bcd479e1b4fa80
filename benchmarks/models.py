"""flexfmu's models of scene P for the benchmarks: the scene's own (root and tip interfaces,
4 fixed-interface modes: 10 modes), a coarser one (the root interface alone, 3
fixed-interface modes) and the converged reference (root and tip interfaces, 8
fixed-interface modes: 14 modes); and scene P's text without the rotary inertias a
planar cable model lacks."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT / "scenarios"
MODELS = {"FFRF, 10 CB modes (root and tip interfaces), tip lumped": None,
          "FFRF, 3 fixed-interface modes (root interface), tip lumped": (["start"], 3)}
REFERENCE_MODEL = (["start", "end"], 8)


def scenario_with_modes(file: str, model, folder: Path) -> Path:
    """Scenario ``file`` of scenarios/ with its pendulum reduced to ``model`` (interface
    nodes, fixed-interface mode count) written into ``folder``, or the file itself (None)."""
    if model is None:
        return SCENES / file
    interface, count = model
    text = (SCENES / file).read_text()
    text = text.replace('interface = ["start", "end"]',
                        "interface = [" + ", ".join(f'"{n}"' for n in interface) + "]")
    text, n = re.subn(r"^count = \d+", f"count = {count}", text, flags=re.M)
    assert n == 1, file
    path = Path(folder) / file
    path.write_text(text)
    return path


def without_rotary_inertia(text: str) -> str:
    """Scene P's text without the section's rotary inertia and the tip's own inertia,
    which Exudyn's ANCF cable (Euler-Bernoulli, a point mass at the tip) does not have."""
    for old, new in (("rotary_inertia = true", "rotary_inertia = false"),
                     ("inertia = [0.05, 0.05, 0.05]", "inertia = [1e-9, 1e-9, 1e-9]")):
        assert old in text, old
        text = text.replace(old, new)
    return text
