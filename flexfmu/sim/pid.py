"""Discrete PID with zero-order hold (SCENES.md, scene P3)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class DiscretePID:
    """e_k = r - y_k, I_k = I_{k-1} + h e_k, D_k = (e_k - e_{k-1}) / h (e_{-1} = e_0),
    u_k = kp e_k + ki I_k + kd D_k."""

    kp: float
    ki: float
    kd: float
    period: float
    reference: float
    integral: float = 0.0
    previous_error: float | None = None

    def update(self, measurement: float) -> float:
        e = self.reference - measurement
        self.integral += self.period * e
        prev = e if self.previous_error is None else self.previous_error
        self.previous_error = e
        return self.kp * e + self.ki * self.integral + self.kd * (e - prev) / self.period
