"""Modal damping of an M-orthonormal basis with diagonal stiffness omega^2."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class Damping:
    """Either stiffness-proportional damping D = beta K (``beta`` [s]), or a modal
    damping ratio per mode (``ratio``, one value for all or one per mode [-]); not both."""

    beta: float = 0.0
    ratio: tuple = ()

    def __post_init__(self):
        if not (np.isfinite(self.beta) and self.beta >= 0):
            raise InputError("must be finite and >= 0", field="beta", value=self.beta)
        r = tuple(float(x) for x in np.atleast_1d(self.ratio))
        if any(not (np.isfinite(x) and 0 <= x < 1) for x in r):
            raise InputError("each ratio must lie in [0, 1)", field="ratio", value=r)
        if self.beta and r:
            raise InputError("give beta or ratio, not both", field="beta, ratio", value=(self.beta, r))
        object.__setattr__(self, "ratio", r)

    def matrix(self, omega2: np.ndarray) -> np.ndarray:
        """Modal damping matrix (m, m) [1/s]: beta diag(omega^2) or diag(2 zeta omega)."""
        if self.ratio:
            if len(self.ratio) not in (1, omega2.size):
                raise InputError(f"{len(self.ratio)} damping ratios for {omega2.size} modes: give "
                                 "one for all or one per mode", field="damping.ratio",
                                 value=self.ratio)
            zeta = np.broadcast_to(np.asarray(self.ratio), omega2.shape)
            return np.diag(2.0 * zeta * np.sqrt(np.maximum(omega2, 0.0)))
        return np.diag(self.beta * omega2)
