"""Time functions for loads, inputs and prescribed motions.

Each signal gives its value ``s(t, inputs)`` and its exact time derivatives
``s.rate(t)`` and ``s.curvature(t)`` (right-sided at breakpoints), which prescribed motions
need for consistent velocities and accelerations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class _Held:
    """Piecewise constant in time: zero derivatives."""

    def rate(self, t):
        return 0.0

    def curvature(self, t):
        return 0.0


@dataclass(frozen=True)
class Constant(_Held):
    value: float

    def __call__(self, t, inputs):
        return self.value


@dataclass(frozen=True)
class Step(Constant):
    """``value`` from ``t0`` on (inclusive), 0 before."""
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

    def rate(self, t):
        return self.amplitude * self.omega * np.cos(self.omega * t + self.phase)

    def curvature(self, t):
        return -self.amplitude * self.omega**2 * np.sin(self.omega * t + self.phase)


@dataclass(frozen=True)
class Table:
    """Piecewise-linear table, held constant beyond its ends."""
    times: tuple
    values: tuple

    def __call__(self, t, inputs):
        return float(np.interp(t, self.times, self.values))

    def rate(self, t):
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        if k < 0 or k >= len(self.times) - 1:
            return 0.0
        return (self.values[k + 1] - self.values[k]) / (self.times[k + 1] - self.times[k])

    def curvature(self, t):
        return 0.0


@dataclass(frozen=True)
class SpinUp:
    """The spin-up angle of Simo & Vu-Quoc (1987) [rad]: the rate rises smoothly from 0 to
    ``omega`` [rad/s] over ``ramp_time`` T [s] and stays there,
    theta = (omega/T) (t^2/2 + (T/(2 pi))^2 (cos(2 pi t/T) - 1)) for 0 <= t <= T and
    omega (t - T/2) after (0 before t = 0); rate and curvature are continuous."""
    omega: float
    ramp_time: float

    def __call__(self, t, inputs):
        w, T = self.omega, self.ramp_time
        if t <= 0.0:
            return 0.0
        if t >= T:
            return w * (t - T / 2)
        return w / T * (t * t / 2 + (T / (2 * np.pi)) ** 2 * (np.cos(2 * np.pi * t / T) - 1))

    def rate(self, t):
        w, T = self.omega, self.ramp_time
        if t <= 0.0:
            return 0.0
        return w if t >= T else w / T * (t - T / (2 * np.pi) * np.sin(2 * np.pi * t / T))

    def curvature(self, t):
        w, T = self.omega, self.ramp_time
        return 0.0 if t <= 0.0 or t >= T else w / T * (1 - np.cos(2 * np.pi * t / T))


@dataclass(frozen=True)
class Input(_Held):
    """A named external input (an FMU input or a controller output), held between updates."""
    name: str

    def __call__(self, t, inputs):
        return inputs[self.name]
