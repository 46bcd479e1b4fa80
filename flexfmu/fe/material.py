"""Linear elastic isotropic material."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError


def require_positive(value, field: str, where: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not a finite number > 0."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError("must be a number", where=where, field=field, value=value) from None
    if not math.isfinite(x) or x <= 0.0:
        raise InputError("must be finite and > 0", where=where, field=field, value=value)
    return x


@dataclass(frozen=True)
class Material:
    """Isotropic linear elastic material.

    Attributes
    ----------
    density : float, [kg/m^3]
    youngs_modulus : float, [Pa]
    poisson_ratio : float, [-], in (-1, 0.5)
    """

    density: float
    youngs_modulus: float
    poisson_ratio: float

    def __post_init__(self):
        object.__setattr__(self, "density", require_positive(self.density, "density"))
        object.__setattr__(
            self, "youngs_modulus", require_positive(self.youngs_modulus, "youngs_modulus")
        )
        nu = float(self.poisson_ratio)
        if not (-1.0 < nu < 0.5):
            raise InputError("must lie in (-1, 0.5)", field="poisson_ratio", value=nu)
        object.__setattr__(self, "poisson_ratio", nu)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
