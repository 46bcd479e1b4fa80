"""Solid bodies imported from ANSYS: the SOLID186 elements of an archive give the body's
geometric stiffness. The data: ansys-mapdl-reader's HexBeam, a 1 x 1 x 5 bar of 40
20-node hexahedra clamped at z = 0 (file.full, its archive HexBeam.cdb). The .full file was
written with E = 1.69e7, nu = 0.31 (a titanium bar in inch units: the mass matrix gives a
density of 4.06e-4 lbf s^2/in^4), the archive holds another material (EX = 7e10,
NUXY = 0.35); the tests give the archive the .full file's material."""

from dataclasses import replace
from pathlib import Path

import meshio
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from flexfmu.errors import InputError
from flexfmu.fe import Material, node_at, rectangular_plate
from flexfmu.fe.readers import read_full, read_matrix_market, with_solid_elements
from flexfmu.fe.solid import (GAUSS, NATURAL, SolidGroup, assemble, assembled_stiffness,
                              shape_gradients, von_mises)
from flexfmu.modal.eigen import normal_modes
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate

pytest.importorskip("ansys.mapdl.reader")
from ansys.mapdl.reader import examples  # noqa: E402

E_FULL, NU_FULL = 1.69e7, 0.31
ARCHIVE = Path(examples.hexarchivefile).read_text()


def archive(tmp_path, text=None) -> Path:
    """HexBeam.cdb with the .full file's material (or ``text``), in ``tmp_path``."""
    if text is None:
        text = ARCHIVE.replace("7.000000000E+10", "1.690000000E+07").replace(
            "NUXY,       1, 1, 0.350000000", "NUXY,       1, 1, 0.310000000")
    path = tmp_path / "HexBeam.cdb"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def full_model():
    """The .full file's model (read once: each ANSYS read is a child process)."""
    return read_full(examples.fullfile)


@pytest.fixture
def model(full_model, tmp_path):
    """The model with the elements of the archive with its material."""
    return with_solid_elements(full_model, archive(tmp_path))


def test_serendipity_gradients_reproduce_linear_fields():
    """At the Gauss points and at random points: sum_a grad N_a = 0 and
    sum_a x_a (grad N_a)^T = I, so a linear field has the exact gradient."""
    rng = np.random.default_rng(1)
    for point in np.vstack([GAUSS, rng.uniform(-1, 1, (5, 3))]):
        grad = shape_gradients(point)
        assert np.abs(grad.sum(axis=0)).max() < 1e-14
        assert np.abs(NATURAL.T @ grad - np.eye(3)).max() < 1e-14


def test_the_archives_solid186_elements_give_the_full_files_stiffness(model):
    """The 40 hexahedra assembled with reduced integration against ANSYS's K (seen
    2.5e-13 of its largest entry): element, node order, integration and material agree."""
    (group,) = model.elements
    assert group.connectivity.shape == (40, 20)
    assert (group.youngs_modulus, group.poisson_ratio) == (E_FULL, NU_FULL)
    K = assembled_stiffness(group, model.coords, model.dof_table[:, :3], model.n_dof)
    free = model.free
    diff = abs((K - model.stiffness)[free][:, free]).max() / abs(model.stiffness).max()
    assert diff < 1e-11


def test_the_elements_serve_the_models_matrix_market_export_alike(model, tmp_path):
    """K and M written as Matrix Market with the .mapping and NLIST files (the clamped DOFs
    left out): the archive's elements pass the same check there, and give the pressed bar
    the same stressed frequencies (to 1e-9)."""
    from test_readers import write_exports
    exported = with_solid_elements(read_matrix_market(*write_exports(model, tmp_path, "mm")),
                                   archive(tmp_path))
    assert exported.n_dof == model.free.size
    assert np.allclose(pressed_frequencies_hz(exported, PRESS),
                       pressed_frequencies_hz(model, PRESS), rtol=1e-9)


def test_an_archive_that_is_not_the_models_is_refused(full_model, tmp_path):
    """The archive as shipped (another material): a wrong geometric stiffness would follow,
    so it is an error naming the archive."""
    with pytest.raises(InputError, match="do not give the stiffness") as err:
        with_solid_elements(full_model, archive(tmp_path, ARCHIVE))
    assert "HexBeam.cdb" in str(err.value)


@pytest.mark.parametrize("old, new, message", [
    ("ET,        1,186", "ET,        1,185", "only SOLID186"),
    ("MPDATA,R5.0, 1,NUXY,       1, 1, 0.350000000    ,\n", "", "needs EX and PRXY"),
    ("MPDATA,R5.0, 1,EX  ,       1, 1, 7.000000000E+10,",
     "MPDATA,R5.0, 2,EX  ,       1, 1, 7.000000000E+10, 7.1E+10,", "temperature-dependent"),
    ("MPDATA,R5.0, 1,EX  ,       1, 1, 7.000000000E+10,", "MPDATA,R5.0, 1,EX  ,  one,",
     "malformed MPDATA"),
], ids=["element type", "no Poisson ratio", "temperature table", "malformed"])
def test_bad_archives_are_named(full_model, tmp_path, old, new, message):
    assert old in ARCHIVE
    with pytest.raises(InputError, match=message):
        with_solid_elements(full_model, archive(tmp_path, ARCHIVE.replace(old, new)))


def test_elements_on_nodes_the_model_lacks_or_turned_inside_out_are_refused(model, tmp_path):
    """An archive of another model (here a plate's, 49 nodes) and an element
    whose top and bottom faces are swapped (negative Jacobian) are errors naming them."""
    plate = rectangular_plate([0, 0, 0], [1, 1], [6, 6], 0.01, Material(7800, 2e11, 0.3))
    with pytest.raises(InputError, match="nodes that the model does not have"):
        with_solid_elements(plate, archive(tmp_path))
    (group,) = model.elements
    flipped = group.connectivity.copy()
    flipped[3] = flipped[3][[4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11,
                             16, 17, 18, 19]]
    with pytest.raises(InputError, match="element 3.*inverted or degenerate"):
        SolidGroup(flipped, E_FULL, NU_FULL).element_stiffness(model.coords)


def test_the_clamped_bar_buckles_at_eulers_load_with_engessers_shear_correction(model):
    """K_G of a uniform axial stress -P/A on 20 modes: (K + P K_G(1)) phi = 0 gives
    P_cr against pi^2 EI / (4 L^2) / (1 + P_E / (kappa G A)), kappa = 10 (1 + nu) /
    (12 + 11 nu) (Cowper) for the square section (seen 0.75 % above it, a pair for the two
    axes); a missing factor or a wrong stress would be off by far more than 1.5 %."""
    (group,) = model.elements
    modes = normal_modes(model, 20)
    x = model.coords
    strain = 1.0 / E_FULL                                   # P = 1, A = 1
    u = np.zeros((model.n_nodes, 6))
    u[:, :3] = np.column_stack([NU_FULL * strain * x[:, 0], NU_FULL * strain * x[:, 1],
                                -strain * x[:, 2]])
    conn = group.connectivity
    KG = group.geometric_stiffening(x, u[conn].reshape(40, 120, 1),
                                    model.element_values(conn, modes.shapes))[0]
    loads = np.sort(sla.eigh(np.diag((2 * np.pi * modes.frequencies_hz) ** 2), -KG,
                             eigvals_only=True))
    loads = loads[loads > 0]
    euler = np.pi**2 * E_FULL / 12 / (4 * 5.0**2)
    kappa = 10 * (1 + NU_FULL) / (12 + 11 * NU_FULL)
    engesser = euler / (1 + euler / (kappa * E_FULL / (2 * (1 + NU_FULL))))
    assert abs(loads[0] / engesser - 1) < 0.015
    assert abs(loads[1] / loads[0] - 1) < 1e-9


COLUMN = """
[scene]
name = "column"
description = "ANSYS HexBeam clamped at z = 0, pressed along its axis at the top centre"
gravity = [0.0, 0.0, 0.0]

[bodies.column]
type = "flexible"

[bodies.column.fe]
mesh = "ansys_full"
file = "{full}"
nodes = "HexBeam.cdb"
elements = "HexBeam.cdb"

[bodies.column.modes]
interface = [[0.5, 0.5, 5.0]]
count = 6

[[loads]]
name = "press"
type = "force"
body = "column"
at = [0.5, 0.5, 5.0]
direction = [0.0, 0.0, -1.0]
signal = {{ type = "constant", value = {press} }}

[[loads]]
name = "push"
type = "force"
body = "column"
at = [0.5, 0.5, 5.0]
direction = [1.0, 0.0, 0.0]
signal = {{ type = "constant", value = 100.0 }}

[[sensors]]
name = "tip_x"
type = "displacement"
body = "column"
at = [0.5, 0.5, 5.0]
component = "x"

[solver]
step = 1e-5

[output]
end_time = 0.012
interval = 1e-5
"""
PRESS = 68000.0      # about half the buckling load


def pressed_displacements(model, press: float) -> np.ndarray:
    """The full FE model's static element displacements (E, 120, 1) under ``press`` [N]
    down at the top centre."""
    top = node_at(model, [0.5, 0.5, 5.0])
    force = np.zeros(model.n_dof)
    force[model.dof_table[top, 2]] = -press
    free = model.free
    u = np.zeros(model.n_dof)
    u[free] = spla.spsolve(model.stiffness.tocsc()[free][:, free], force[free])
    return model.element_values(model.elements[0].connectivity, u[:, None])


def pressed_frequencies_hz(model, press: float) -> np.ndarray:
    """The lowest two frequencies of the full FE model under ``press`` at the top centre:
    (K + K_G(u), M), K u = the nodal force, K_G from the elements' stresses."""
    (group,) = model.elements
    free = model.free
    K, M = model.stiffness.tocsc(), model.mass.tocsc()
    conn = group.connectivity
    kg = group.geometric_stiffness(model.coords, pressed_displacements(model, press))[..., 0]
    kg = np.einsum("eab,ij->eaibj", kg, np.eye(3)).reshape(40, 60, 60)     # k_ab I_3
    KG = assemble(kg, conn, model.dof_table[:, :3], model.n_dof)
    A, B = (K + KG).toarray()[np.ix_(free, free)], M.toarray()[np.ix_(free, free)]
    return np.sqrt(sla.eigh(A, B, eigvals_only=True, subset_by_index=[0, 1])) / (2 * np.pi)


def mean_frequency_hz(t, v) -> float:
    """1 / the mean period between upward crossings of v's mid-range."""
    v = v - 0.5 * (v.max() + v.min())
    up = np.flatnonzero((v[:-1] < 0) & (v[1:] >= 0))
    crossings = t[up] - v[up] * (t[up + 1] - t[up]) / (v[up + 1] - v[up])
    return 1.0 / np.diff(crossings).mean()


def test_the_imported_column_pressed_at_its_top_sways_at_the_stressed_frequency(model, tmp_path):
    """The bar under half its buckling load, pushed sideways at the top: "auto" turns
    stiffening on (the press is foreseen), and the tip sways at the first frequency of the
    full FE model with the geometric stiffness of the press (seen 926.0 Hz against
    926.3 Hz), in the kernel and in Python alike; without stiffening it keeps the unstressed
    1283.2 Hz. The test bounds: 0.2 % and 0.1 %, the two engines to 1e-9 of the peak."""
    stressed = pressed_frequencies_hz(model, PRESS)
    assert stressed[0] < 0.75 * 1283.2 and abs(stressed[1] / stressed[0] - 1) < 1e-9
    path = tmp_path / "column.toml"
    path.write_text(COLUMN.format(full=Path(examples.fullfile).as_posix(), press=PRESS))
    scene = load_scene(path)
    plant = build_plant(scene)
    assert plant.stiffening.startswith("stiffening on: load 'press'")
    runs = {}
    for kernel in ("native", "python"):
        r = simulate(replace(scene, solver=replace(scene.solver, kernel=kernel)))
        runs[kernel] = r.values["tip_x"]
    peak = np.abs(runs["python"]).max()
    assert np.abs(runs["native"] - runs["python"]).max() < 1e-9 * peak
    assert abs(mean_frequency_hz(r.t, runs["native"]) / stressed[0] - 1) < 2e-3
    linear = simulate(replace(scene, solver=replace(scene.solver, stiffening=False)))
    assert abs(mean_frequency_hz(linear.t, linear.values["tip_x"]) / 1283.2004 - 1) < 1e-3


def test_the_stress_of_the_pressed_column_at_mid_height_is_the_full_models(model, tmp_path):
    """The press ramped up over 20 ms, damped (beta = 2e-5 s), without stiffening (linear
    statics): the von Mises stress at the element centre nearest (0.25, 0.25, 2.3) is the
    full FE model's static stress there (to round-off: the static response to a force at
    the interface node lies in the Craig-Bampton span), which is P/A of the 1 x 1 section
    (Saint-Venant's far field) to 0.2 %; the kernel and Python alike."""
    path = tmp_path / "column.toml"
    text = COLUMN.format(full=Path(examples.fullfile).as_posix(), press=PRESS)
    ramp = f'{{ type = "table", times = [0.0, 0.02], values = [0.0, {PRESS}] }}'
    text = text.replace(f'signal = {{ type = "constant", value = {PRESS} }}', f"signal = {ramp}")
    text = text.replace("count = 6", "count = 6\ndamping = { beta = 2e-5 }")
    text = text.replace('value = 100.0', 'value = 0.0')
    text += ('\n[[sensors]]\nname = "stress"\ntype = "stress"\nbody = "column"\n'
             'at = [0.25, 0.25, 2.3]\n')
    text = text.replace("step = 1e-5", "step = 1e-5\nstiffening = false")
    path.write_text(text.replace("end_time = 0.012", "end_time = 0.03"))
    scene = load_scene(path)
    runs = {k: simulate(replace(scene, solver=replace(scene.solver, kernel=k))).values["stress"]
            for k in ("native", "python")}
    assert np.abs(runs["native"] - runs["python"]).max() < 1e-9 * np.abs(runs["python"]).max()
    (group,) = model.elements
    centres = model.coords[group.connectivity].mean(axis=1)
    e = int(np.argmin(np.linalg.norm(centres - [0.25, 0.25, 2.3], axis=1)))
    sigma = group.stress_shapes(model.coords, pressed_displacements(model, PRESS))
    static = von_mises(sigma["solid_stress"][e])[0]
    assert abs(runs["native"][-1] / static - 1) < 1e-9
    assert abs(static / PRESS - 1) < 0.005


def test_the_pressed_column_in_paraview_and_in_its_animation(model, tmp_path):
    """The imported solid written as a ParaView series: its 40 hexahedra with the archive's
    connectivity, the cell stress the stress sensor of the element it reads, and the
    animation draws the bricks' edges."""
    path = tmp_path / "column.toml"
    text = COLUMN.format(full=Path(examples.fullfile).as_posix(), press=PRESS)
    text += ('\n[[sensors]]\nname = "stress"\ntype = "stress"\nbody = "column"\n'
             'at = [0.25, 0.25, 2.3]\n')
    path.write_text(text.replace("end_time = 0.012", "end_time = 0.002"))
    scene = load_scene(path)
    plant = build_plant(scene)
    result = simulate(scene, plant=plant, motion=True)
    from flexfmu.post.animate import animate
    from flexfmu.post.vtk import write_vtk
    _, frames = write_vtk(result, plant, tmp_path, "column")
    mesh = meshio.read(tmp_path / "column_vtk" / f"column_{frames - 1:05d}.vtu")
    (group,) = scene.bodies["column"].model.elements
    assert mesh.cells[0].type == "hexahedron20"
    assert np.array_equal(mesh.cells[0].data, group.connectivity)
    centres = model.coords[group.connectivity].mean(axis=1)
    e = int(np.argmin(np.linalg.norm(centres - [0.25, 0.25, 2.3], axis=1)))
    assert mesh.cell_data["stress"][0][e] == pytest.approx(result.values["stress"][-1], rel=1e-12)
    (gif,) = animate(result, plant, tmp_path / "column.gif")
    assert gif.stat().st_size > 0


def test_mode_figures_draw_the_solids_edges(model):
    """Each mode drawn as the bricks' 24 edge segments per element, undeformed and deformed,
    in the plane of the body's length and the mode's largest displacement across it."""
    from flexfmu.modal.reduced_body import node_vectors
    from flexfmu.post.modes import mode_figure, model_cells
    modes = normal_modes(model, 2)
    fig = mode_figure("column", model.coords, node_vectors(model, modes.shapes, slice(0, 3)),
                      modes.frequencies_hz, model_cells(model), "modes")
    for ax in fig.axes:
        undeformed, deformed = ax.collections
        assert len(undeformed.get_segments()) == len(deformed.get_segments()) == 40 * 24
