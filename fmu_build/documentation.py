"""documentation/index.html of an FMU: what the plant is and how to run it, for a team that
has no FE data and no flexfmu."""

from __future__ import annotations

import base64
import html
import io
import platform
from importlib.metadata import version
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from flexfmu.post.modes import mode_figure
from flexfmu.post.vtk import mesh_cells
from flexfmu.sim.watch import LINEAR_RANGE

STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 60rem;
       margin: 2rem auto; padding: 0 1.5rem; color: #1d2733; line-height: 1.5; }
h1 { font-size: 1.8rem; border-bottom: 3px solid #2f6db5; padding-bottom: .3rem; }
h2 { font-size: 1.25rem; margin-top: 2rem; color: #2f6db5; }
table { border-collapse: collapse; width: 100%; margin: .8rem 0; font-size: .92rem; }
th, td { border: 1px solid #d5dbe3; padding: .35rem .6rem; text-align: left; vertical-align: top; }
th { background: #eef3f9; }
tr:nth-child(even) td { background: #f8fafc; }
code, pre { background: #f2f4f7; border-radius: 4px; font-size: .88rem; }
code { padding: .05rem .3rem; }
pre { padding: .8rem 1rem; overflow-x: auto; }
figure { margin: 1rem 0; text-align: center; }
figure img { max-width: 100%; border: 1px solid #e3e7ed; }
figcaption { font-size: .85rem; color: #5b6675; }
.facts { display: grid; grid-template-columns: max-content 1fr; gap: .2rem 1rem; }
"""


REQUIRED = ("numpy", "scipy", "pythonfmu")


def versions() -> dict:
    out = {"Python": platform.python_version(), "flexfmu": version("flexfmu")}
    out.update({name: version(name) for name in REQUIRED})
    return out


def _listed(title: str, lines) -> str:
    """A titled list of sentences, or nothing when there are none."""
    items = "".join(f"<li>{html.escape(s)}</li>" for s in lines)
    return f"<p>{title}</p><ul>{items}</ul>\n" if items else ""


def _running(runtime: str, v: dict, ident: str) -> str:
    """The validity range and what the FMU needs to run, for its runtime."""
    e = html.escape
    validity = """<p>Linear floating-frame theory: deformations small against the body size (the
in-process runs warn past 10&nbsp;%); frequencies above the highest retained mode are not
represented. A step that cannot be solved (an extreme input) returns fmi2Discard with the
reason in the log, and the FMU stays at the last communication point. """
    if runtime == "native":
        return validity + f"""A NaN or infinite input is refused when set (fmi2Warning) and
the next steps return fmi2Discard until a finite value is set; misuse of the FMI calls
(a call not allowed in the FMU's state, setting an output or a parameter after
initialization) returns fmi2Error with a sentence in the log.</p>
<h2>Running it</h2>
<p>Platform: linux64; the binary needs only the C runtime (libc, libm). The plant is
<code>resources/plant.img</code> (flexfmu plant image, format version 2).
<code>sources/</code> holds the whole of it in C99 (the kernel and the FMI 2.0 wrapper, no
other dependency): on another platform compile it into
<code>binaries/&lt;platform&gt;/{e(ident)}</code>, e.g. <code>cc -std=c99 -O3 -shared -fPIC
sources/*.c -o {e(ident)}.so -lm</code> (the same flags give the same numbers).</p>
"""
    return validity + f"""NaN or infinite inputs are logged and the step answers
fmi2Discard.</p>
<h2>Running it</h2>
<p>Platform: linux64. The FMU needs Python {e(v['Python'].rsplit('.', 1)[0])} as a shared
library (libpython{e(v['Python'].rsplit('.', 1)[0])}.so.1.0, found at the build's path or on
the library path) with these packages importable (built against):
{e(', '.join(f'{k} {v[k]}' for k in REQUIRED))}. It carries its own copy of flexfmu,
pythonfmu's slave classes and its reduced bodies; no FE data is needed. Its binary loads in
Python hosts (fmpy) and in hosts that are not Python (OpenModelica, Simulink, Dymola, C)
without further set-up; there it starts the interpreter itself (set PYTHONHOME to point it at
another Python installation) and adds the build's site-packages to sys.path.</p>
"""


def _embedded(fig) -> str:
    """A figure as an <img> with the PNG inside the page (the FMU's page stands alone)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90)
    plt.close(fig)
    data = base64.b64encode(buffer.getvalue()).decode()
    return f'<img src="data:image/png;base64,{data}" alt="figure">'


def _figures(scene, plant) -> str:
    """The retained modes of each flexible body and their frequencies, as figures."""
    e, out, bars = html.escape, [], []
    for body in plant.system.bodies:
        reduced = body.reduced
        if reduced is None:
            continue
        cells = mesh_cells(scene, body.name, reduced.coords.shape[0])
        fig = mode_figure(body.name, reduced.coords, reduced.modes_t, reduced.frequencies_hz,
                          cells, "retained modes of the plant")
        out.append(f"<figure>{_embedded(fig)}<figcaption>{e(body.name)}: the retained modes "
                   "(orthonormalised Craig-Bampton basis) the plant integrates</figcaption>"
                   "</figure>")
        bars.append((body.name, reduced.frequencies_hz))
    if bars:
        fig, ax = plt.subplots(figsize=(7, 2.2 + 0.25 * len(bars)))
        for k, (name, f) in enumerate(bars):
            ax.scatter(f, np.full(f.size, k), marker="|", s=300, lw=2, label=name)
        ax.set_xscale("log")
        ax.set_yticks(range(len(bars)), [name for name, _ in bars])
        ax.set_xlabel("frequency [Hz]")
        ax.grid(alpha=0.3, which="both")
        ax.set_title("frequencies of the retained modes", fontsize=10)
        fig.tight_layout()
        out.insert(0, f"<figure>{_embedded(fig)}</figure>")
    return "\n".join(out)


def _validity(plant) -> str:
    """The validity range in numbers: deflections, frequencies, the solver step."""
    e, rows = html.escape, []
    for body in plant.system.bodies:
        if body.reduced is not None:
            size = float(np.linalg.norm(np.ptp(body.reduced.coords, axis=0)))
            rows.append((body.name, f"nodal deflections below {LINEAR_RANGE * size:.3g} m "
                         f"({LINEAR_RANGE:.0%} of its size {size:.3g} m); motion below "
                         f"{body.reduced.frequencies_hz.max():.4g} Hz, its highest retained "
                         "mode"))
    cells = "".join(f"<tr><td>{e(a)}</td><td>{e(b)}</td></tr>" for a, b in rows)
    step = plant.scene.solver.step
    return (f"<table><tr><th>body</th><th>valid for</th></tr>{cells}</table>"
            f"<p>Generalized-alpha step {step:g} s (parameter <code>solver_step</code>): "
            "communication steps longer than it are split into it.</p>")


def _exchange(scene) -> str:
    """What else the team that built the FMU can hand over from the same scenario."""
    e = html.escape
    stem = Path(scene.file).name
    inputs = " ".join(f"{name}={value:g}" for name, value in scene.inputs.items())
    bodies = [b.name for b in scene.flexible_bodies]
    sid = "".join(f"<code>flexfmu export-sid {e(stem)} {e(b)} -o {e(b)}.sid</code> " for b in bodies)
    sid_item = f"""<li>Each flexible body as Standard Input Data, for Simpack or a Modelica
flexible-body library: {sid}(inertia invariants, modal mass, stiffness and damping, node
mode shapes).</li>""" if bodies else ""
    return f"""<h2>Beyond the FMU</h2>
<p>From the same scenario (<code>{e(stem)}</code>), flexfmu also gives:</p><ul>
<li>The linear model, for control design: <code>flexfmu linearize {e(stem)} --at static
{('--inputs ' + e(inputs)) if inputs else ''} --out plant.mat</code>, then in MATLAB
<code>load plant.mat; sys = ss(A, B, C, D)</code> (state, input and output names and units
in the file; minimal coordinates, the controller left out).</li>
{sid_item}</ul>
"""


def write_documentation(folder: Path, scene, plant, spec: dict, ident: str, *,
                        runtime: str, notes=()) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    e = html.escape
    rows = lambda cells: "".join(f"<tr>{''.join(f'<td>{e(str(c))}</td>' for c in r)}</tr>" for r in cells)
    bodies = []
    for body in plant.system.bodies:
        if body.reduced is not None:
            f, zeta = body.natural_modes()
            bodies.append((body.name, f"flexible, {body.n_modes} modes"
                           + (", fixed to ground" if body.grounded else ", floating frame"),
                           ", ".join(f"{x:.2f}" for x in f),
                           ", ".join(f"{z:.2e}" for z in zeta), f"{body.inv.mass:.4g}"))
        else:
            bodies.append((body.name, "rigid", "-", "-", f"{body.inv.mass:.4g}"))
    variables = [(v["name"], group, v.get("unit") or "-", v.get("start", ""), v["description"])
                 for group in ("inputs", "outputs", "parameters") for v in spec[group]]
    v = versions()
    how = _listed("How this FMU runs the plant:",
                  notes + ([plant.stiffening] if plant.stiffening else [])) + \
        _listed("Simplified exactly before integration:", plant.shortcuts)
    page = f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{e(ident)}: flexfmu plant</title>
<style>{STYLE}</style></head><body>
<h1>{e(ident)}</h1>
<p>{e(scene.description or scene.name)}</p>
<p>A flexible multibody plant made by flexfmu {e(v['flexfmu'])}: flexible bodies reduced to
orthonormalised Craig-Bampton modes in the floating frame of reference, joints as
constraints with Lagrange multipliers, integrated by generalized-alpha (index 3) inside each
communication step. Gravity {e(str(list(scene.gravity)))} m/s<sup>2</sup>.</p>
{how}<h2>Bodies</h2>
<table><tr><th>body</th><th>kind</th><th>natural frequencies of the body on its own, retained modes [Hz]</th>
<th>modal damping ratios</th><th>mass [kg]</th></tr>{rows(bodies)}</table>
{_figures(scene, plant)}
<h2>Variables</h2>
<table><tr><th>name</th><th>kind</th><th>unit</th><th>start</th><th>description</th></tr>
{rows(variables)}</table>
<p>Outputs depend on the state only (no direct feedthrough). Inputs are held constant over
each communication step (zero-order hold).</p>
<h2>Validity</h2>
{_validity(plant)}
{_running(runtime, v, ident)}<pre>
from fmpy import simulate_fmu
result = simulate_fmu("{e(ident)}.fmu", stop_time=10.0, output_interval=1e-3)
</pre>
{_exchange(scene)}<h2>Built with</h2><p>{e(', '.join(f'{k} {x}' for k, x in v.items()))}</p>
</body></html>
"""
    path = folder / "index.html"
    path.write_text(page)
    return path
