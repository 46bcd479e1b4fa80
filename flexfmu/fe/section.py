"""Cross-section properties of a beam."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .material import require_positive


@dataclass(frozen=True)
class BeamSection:
    """Section properties in the element's local axes (x along the beam).

    Attributes
    ----------
    area : float, A [m^2]
    iy : float, second moment about local y, int z^2 dA [m^4] (bending in local x-z)
    iz : float, second moment about local z, int y^2 dA [m^4] (bending in local x-y)
    torsion_constant : float, St Venant J [m^4]
    cy, cz : float or None, distance of the extreme fibre from the centroid along
        local y and z [m]; needed only for stress recovery.
    """

    area: float
    iy: float
    iz: float
    torsion_constant: float
    cy: float | None = None
    cz: float | None = None

    def __post_init__(self):
        for name in ("area", "iy", "iz", "torsion_constant"):
            object.__setattr__(self, name, require_positive(getattr(self, name), name))
        for name in ("cy", "cz"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, require_positive(getattr(self, name), name))

    @property
    def polar_moment(self) -> float:
        """Ip = Iy + Iz [m^4], the rotary inertia of the section about the beam axis."""
        return self.iy + self.iz

    @classmethod
    def rectangle(cls, height_y: float, width_z: float) -> "BeamSection":
        """Solid rectangle of depth ``height_y`` along local y and ``width_z`` along z [m].

        Torsion constant of a solid rectangle with long side a and short side b
        (Roark's Formulas for Stress and Strain, 7th ed., Table 10.7 case 4):
        J = a b^3 [1/3 - 0.21 (b/a) (1 - b^4 / (12 a^4))].
        """
        h = require_positive(height_y, "height_y")
        w = require_positive(width_z, "width_z")
        a, b = max(h, w), min(h, w)
        j = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b**4 / (12.0 * a**4)))
        return cls(
            area=h * w,
            iy=h * w**3 / 12.0,
            iz=w * h**3 / 12.0,
            torsion_constant=j,
            cy=h / 2.0,
            cz=w / 2.0,
        )

    @classmethod
    def circle(cls, diameter: float) -> "BeamSection":
        """Solid circle of ``diameter`` [m]: J = Ip = pi d^4 / 32."""
        d = require_positive(diameter, "diameter")
        i = math.pi * d**4 / 64.0
        return cls(area=math.pi * d**2 / 4.0, iy=i, iz=i, torsion_constant=2.0 * i,
                   cy=d / 2.0, cz=d / 2.0)
