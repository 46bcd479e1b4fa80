"""Scenario text for the benchmarks' chains: bodies along +X joined end to end."""

from __future__ import annotations


def joint(name: str, kind: str, body_i: str, body_j: str, x: float) -> str:
    """A joint at (x, 0, 0); revolute joints turn about Z."""
    axis = "axis = [0.0, 0.0, 1.0]\n" if kind == "revolute" else ""
    return f"""
[[joints]]
name = "{name}"
type = "{kind}"
body_i = "{body_i}"
body_j = "{body_j}"
at = [{x}, 0.0, 0.0]
{axis}"""


def beam(name: str, start: float, end: float, elements: int, height_y: float,
         modes: str) -> str:
    """A steel beam from (start, 0, 0) to (end, 0, 0), 0.01 m wide along Z, its
    Craig-Bampton interface at both ends; ``modes``: further lines of its modes table."""
    return f"""
[bodies.{name}]
type = "flexible"
[bodies.{name}.fe]
mesh = "beam"
material = "steel"
start = [{start}, 0.0, 0.0]
end = [{end}, 0.0, 0.0]
elements = {elements}
orientation = [0.0, 1.0, 0.0]
section = {{ shape = "rectangle", height_y = {height_y}, width_z = 0.01 }}
[bodies.{name}.modes]
interface = ["start", "end"]
{modes}
"""
