"""The FMU's variables from a scene: its inputs, its sensors as outputs, solver parameters."""

from __future__ import annotations

from flexfmu.scene import Scene
from flexfmu.scene.units import input_units, sensor_units

# SI base-unit exponents of the units the FMU uses (FMI 2.0 UnitDefinitions)
BASE_UNITS = {"m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
              "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2},
              "N.m": {"kg": 1, "m": 2, "s": -2}, "Pa": {"kg": 1, "m": -1, "s": -2},
              "J": {"kg": 1, "m": 2, "s": -2}, "s": {"s": 1}}


def interface(scene: Scene, bodies: dict) -> dict:
    """Plain-data description of the FMU's variables (written as interface.json)."""
    units, sensor_unit = input_units(scene), sensor_units(scene)
    inputs = [{"name": k, "start": v, "unit": units.get(k, ""),
               "description": f"input {k} [{units.get(k, '-')}], held over each communication step"}
              for k, v in scene.inputs.items()]
    outputs = []
    for s in scene.sensors:
        if s.name in scene.inputs:
            continue                      # the input variable of that name shows its value
        unit = sensor_unit[s.name]
        where = f" of {s.where.body} at {list(s.where.at)}" if s.where is not None else ""
        detail = f" {s.component}" if s.component else ""
        outputs.append({"name": s.name, "unit": unit,
                        "description": f"{s.kind}{detail}{where} [{unit or '-'}]"})
    solver = scene.solver
    parameters = [
        {"name": "solver_step", "start": solver.step, "unit": "s",
         "description": "generalized-alpha time step [s] (communication steps are split into it)"},
        {"name": "solver_rho_inf", "start": solver.rho_inf, "unit": "",
         "description": "generalized-alpha spectral radius at infinity, 0..1"},
        {"name": "solver_newton_tol", "start": solver.newton_tol, "unit": "",
         "description": "Newton increment tolerance"}]
    return {"description": scene.description or scene.name, "scene": "scene.toml",
            "bodies": bodies, "inputs": inputs, "outputs": outputs, "parameters": parameters}
