"""Which engine steps a plant: the native kernel where it covers the scene, else Python
(``[solver] kernel``: ``auto``, ``native`` or ``python``)."""

from __future__ import annotations

from ..errors import InputError
from ..mbs.joint_coordinates import JointCoordinates
from ..native.binding import KernelUnavailable, NativePlant
from .image import coverage, plant_image


def choose_kernel(plant):
    """(NativePlant or None, a sentence saying which steps the plant and why)."""
    scene = plant.scene
    choice = scene.solver.kernel
    if choice == "python":
        return None, 'steps in Python ([solver] kernel = "python")'
    missing = coverage(plant)
    if missing:
        if choice == "native":
            raise InputError("the native kernel does not cover " + "; ".join(missing),
                             where=scene.file, field="solver.kernel", value=choice)
        return None, "steps in Python: the native kernel does not cover " + "; ".join(missing)
    try:
        native = NativePlant(plant_image(plant))
    except KernelUnavailable as exc:
        if choice == "native":
            raise InputError(exc.reason, where=scene.file, field="solver.kernel",
                             value=choice) from None
        return None, f"steps in Python: {exc.reason}"
    note = "steps in the native kernel"
    if isinstance(plant.integrated, JointCoordinates):
        note += " (in absolute coordinates: its joints stay constraints there)"
    return native, note
