"""Time functions for loads and inputs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Constant:
    value: float

    def __call__(self, t, inputs):
        return self.value


@dataclass(frozen=True)
class Step:
    """``value`` from ``t0`` on (inclusive), 0 before."""
    value: float
    t0: float = 0.0

    def __call__(self, t, inputs):
        return self.value if t >= self.t0 else 0.0


@dataclass(frozen=True)
class Sine:
    """offset + amplitude sin(omega t + phase); omega in rad/s."""
    amplitude: float
    omega: float
    phase: float = 0.0
    offset: float = 0.0

    def __call__(self, t, inputs):
        return self.offset + self.amplitude * np.sin(self.omega * t + self.phase)


@dataclass(frozen=True)
class Table:
    """Piecewise-linear table, held constant beyond its ends."""
    times: tuple
    values: tuple

    def __call__(self, t, inputs):
        return float(np.interp(t, self.times, self.values))


@dataclass(frozen=True)
class Input:
    """A named external input (an FMU input or a controller output)."""
    name: str

    def __call__(self, t, inputs):
        return inputs[self.name]
