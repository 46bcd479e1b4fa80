"""What a run shows: figures (read through matplotlib's objects), mode shapes, the
animation (pillow reads it back) and the ParaView series (meshio reads it back)."""

from dataclasses import replace
from xml.etree import ElementTree

import matplotlib.pyplot as plt
import meshio
import numpy as np
import pytest
from PIL import Image

from conftest import SCENARIOS, scenario_variant
from flexfmu.cli import main
from flexfmu.modal.eigen import normal_modes
from flexfmu.post.plots import marker_paths, path_figure, sensor_figure
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant
from flexfmu.sim.run import simulate


def until(scene, end_time):
    return replace(scene, output=replace(scene.output, end_time=end_time))


@pytest.fixture(scope="module")
def p3():
    scene = until(load_scene(SCENARIOS / "pendulum_pid.toml"), 2.0)
    plant = build_plant(scene)
    return scene, plant, simulate(scene, plant=plant, motion=True)


def panel_lines(ax):
    return {line.get_label(): line for line in ax.get_lines()}


def test_sensor_figure_has_units_groups_and_the_reference(p3):
    """P3: tip_x and tip_y (metres, ranges 40x apart) in panels of their own, the torque
    with its unit, the controller's reference on tip_y's panel, tip_z (1e-15 m) named as
    noise, not drawn."""
    scene, _, result = p3
    fig = sensor_figure(result, scene)
    axes = [ax for ax in fig.axes if ax.get_lines()]
    labels = [ax.get_ylabel() for ax in axes]
    assert labels == ["position [m]", "position [m]", "input [N m]"]
    assert [sorted(panel_lines(ax)) for ax in axes] == \
        [["tip_x"], ["reference 0.05 m", "tip_y"], ["motor_torque"]]
    reference = panel_lines(axes[1])["reference 0.05 m"]
    assert np.allclose(reference.get_ydata(), 0.05)
    assert axes[-1].get_xlabel() == "t [s]"
    notes = " ".join(t.get_text() for t in fig.texts)
    assert "tip_z stays within" in notes and "m of 0" in notes
    assert all("tip_z" not in panel_lines(ax) for ax in axes)
    plt.close(fig)


def test_a_path_for_each_marker_with_two_moving_components(p3):
    """P3's tip: a path of x and y (tip_z is noise); its extents differ ~40 times, so the
    axes are not forced to one scale (the title says so). P1's swing (a quarter circle of
    2 m) is drawn to scale."""
    scene, _, result = p3
    paths = marker_paths(result, scene)
    assert list(paths.values()) == [{"x": "tip_x", "y": "tip_y"}]
    fig = path_figure(result, next(iter(paths.values())), "tip")
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("tip_x: x [m]", "tip_y: y [m]")
    assert ax.get_aspect() == "auto" and "not to scale" in ax.get_title()
    plt.close(fig)
    p1 = until(load_scene(SCENARIOS / "pendulum_free.toml"), 0.6)
    swing = simulate(p1)
    fig = path_figure(swing, marker_paths(swing, p1)[("tip_mass", (2.0, 0.0, 0.0))], "tip")
    assert fig.axes[0].get_aspect() == 1.0
    plt.close(fig)


def test_compare_overlays_a_reference_run_with_the_difference(tmp_path, capsys):
    """--compare REF.csv: each panel gets the reference dashed and a difference panel
    below (P1's tip_x and tip_y share one); the difference drawn is the runs' difference."""
    tight = scenario_variant(tmp_path, "pendulum_free.toml", ("end_time = 3.0", "end_time = 0.5"),
                             ("rho_inf = 0.8", "rho_inf = 0.8\nnewton_tol = 1e-13"))
    assert main(["run", str(tight), "--out", str(tmp_path / "ref")]) == 0
    loose = tmp_path / "loose"
    loose.mkdir()
    scene = scenario_variant(loose, "pendulum_free.toml", ("end_time = 3.0", "end_time = 0.5"),
                             ("rho_inf = 0.8", "rho_inf = 0.5"))
    reference = tmp_path / "ref" / "pendulum_free.csv"
    assert main(["run", str(scene), "--out", str(tmp_path / "out"), "--compare",
                 str(reference)]) == 0
    assert (tmp_path / "out" / "pendulum_free_sensors.png").is_file()
    from flexfmu.sim.output import read_csv
    from flexfmu.sim.run import Result
    t, values = read_csv(reference)
    ran = load_scene(scene)
    fig = sensor_figure(simulate(ran), ran, Result("ref", t, values))
    diff = [ax for ax in fig.axes if ax.get_ylabel() == "difference [m]"]
    assert len(diff) == 1 and sorted(panel_lines(diff[0])) == ["tip_x - reference",
                                                                "tip_y - reference"]
    tip_y = panel_lines(diff[0])["tip_y - reference"].get_ydata()
    assert 1e-9 < np.abs(tip_y).max() < 1e-2             # rho_inf 0.5 against 0.8: small, not 0
    plt.close(fig)
    bad = tmp_path / "bad.csv"
    bad.write_text("time,tip_y\n0,1\n")
    assert main(["run", str(scene), "--out", str(tmp_path / "out2"), "--compare", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv: header" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out2").exists()


@pytest.mark.parametrize("scene, body, kind", [("pendulum_free.toml", "pendulum", "line"),
                                               ("plate_gravity.toml", "plate", "surface")])
def test_mode_shapes_are_drawn_with_their_frequencies(tmp_path, capsys, scene, body, kind):
    """flexfmu modes SOURCE --plot DIR: one panel per mode titled with the frequency the
    command prints; a beam as its deformed line, a plate as a surface."""
    assert main(["modes", str(SCENARIOS / scene), "--count", "4", "--plot", str(tmp_path)]) == 0
    assert f"figure: {tmp_path / f'{body}_modes.png'}" in capsys.readouterr().out
    assert Image.open(tmp_path / f"{body}_modes.png").size[0] > 800
    from flexfmu.post.modes import mode_figure, model_cells
    from flexfmu.modal.reduced_body import node_vectors
    model = next(b.model for b in load_scene(SCENARIOS / scene).flexible_bodies)
    modes = normal_modes(model, 4)
    fig = mode_figure(body, model.coords, node_vectors(model, modes.shapes, slice(0, 3)),
                      modes.frequencies_hz, model_cells(model), "modes")
    titles = [ax.get_title() for ax in fig.axes]
    assert titles == [f"mode {k + 1}: {f:.4g} Hz" for k, f in enumerate(modes.frequencies_hz)]
    if kind == "line":
        deformed = fig.axes[0].get_lines()[1].get_ydata()
        assert np.abs(deformed).max() == pytest.approx(0.15 * np.linalg.norm(
            np.ptp(model.coords, axis=0)), rel=0.2)
    else:
        assert all(ax.name == "3d" for ax in fig.axes)
    plt.close(fig)


def test_paraview_series_reads_back(tmp_path, p3):
    """--vtk: the .pvd names one .vtu per body and instant; meshio reads the beam's mesh
    (the FE model's nodes and elements), its displacement at the tip node equals the tip
    sensors minus their start, the lumped tip mass is a point at the tip, and the root
    element carries the largest stress."""
    scene, plant, result = p3
    from flexfmu.post.vtk import MAX_FRAMES, frame_indices, write_vtk
    pvd, frames = write_vtk(result, plant, tmp_path, "p3")
    keep = frame_indices(result.t.size)                 # 2001 samples: every 3rd, and the last
    assert frames == keep.size <= MAX_FRAMES + 1 and keep[-1] == result.t.size - 1
    sets = ElementTree.parse(pvd).getroot().find("Collection")
    names = [d.get("name") for d in sets]
    assert names.count("pendulum") == names.count("tip_mass") == frames
    times = [float(d.get("timestep")) for d in sets if d.get("name") == "pendulum"]
    assert np.array_equal(times, result.t[keep])
    model = scene.bodies["pendulum"].model
    tip = int(np.argmin(np.linalg.norm(model.coords - [2.0, 0.0, 0.0], axis=1)))
    for frame in (0, 233, frames - 1):
        k = keep[frame]
        beam = meshio.read(tmp_path / "p3_vtk" / f"pendulum_{frame:05d}.vtu")
        assert beam.points.shape == model.coords.shape
        assert np.array_equal(beam.cells[0].data, np.asarray(model.elements[0].connectivity))
        u = beam.point_data["displacement"][tip]
        expected = [result.values[c][k] - result.values[c][0] for c in ("tip_x", "tip_y")]
        assert np.abs(u[:2] - expected).max() < 1e-12
        mass = meshio.read(tmp_path / "p3_vtk" / f"tip_mass_{frame:05d}.vtu")
        assert np.abs(mass.points[0, :2] - [result.values["tip_x"][k],
                                            result.values["tip_y"][k]]).max() < 1e-12
        assert np.allclose(np.linalg.norm(mass.point_data["axis_x"][0]), 1.0)
    stress = beam.cell_data["stress"][0]
    assert np.argmax(stress) == 0 and 3e7 < stress[0] < 1e8    # ~M c / I at the root [Pa]
    nodal = beam.point_data["stress"]                          # each node: its elements' mean
    assert nodal[0] == stress[0] and nodal[1] == pytest.approx((stress[0] + stress[1]) / 2)


def test_animation_frames_and_size(tmp_path):
    """--animate: a GIF of 25 frames per second, at least 50 (1 s of P3: 50, in slow
    motion), the deformation exaggerated as asked; --exaggerate 0 is refused before the
    run."""
    scene = scenario_variant(tmp_path, "pendulum_pid.toml", ("end_time = 10.0", "end_time = 1.0"))
    assert main(["run", str(scene), "--out", str(tmp_path / "out"), "--animate",
                 "--exaggerate", "20"]) == 0
    gif = Image.open(tmp_path / "out" / "pendulum_pid.gif")
    assert gif.n_frames == 50 and gif.size[0] == 640 and 150 < gif.size[1] < 640
    assert main(["run", str(scene), "--out", str(tmp_path / "no"), "--animate",
                 "--exaggerate", "0"]) == 2


def test_paraview_series_of_a_plate(tmp_path):
    """S1's clamped plate: its quads as the FE model's shell elements, its stress (von
    Mises, on the surfaces) on cells and nodes, its centre's displacement the run's
    uz_center sensor (the plate starts undeformed)."""
    scene = until(load_scene(SCENARIOS / "plate_gravity.toml"), 0.02)
    plant = build_plant(scene)
    result = simulate(scene, plant=plant, motion=True)
    from flexfmu.post.vtk import write_vtk
    _, frames = write_vtk(result, plant, tmp_path, "s1")
    model = scene.bodies["plate"].model
    mesh = meshio.read(tmp_path / "s1_vtk" / f"plate_{frames - 1:05d}.vtu")
    assert mesh.cells[0].type == "quad"
    assert np.array_equal(mesh.cells[0].data, np.asarray(model.elements[0].connectivity))
    assert mesh.cell_data["stress"][0].min() >= 0 and mesh.point_data["stress"].max() > 0
    centre = int(np.argmin(np.linalg.norm(model.coords - model.coords.mean(axis=0), axis=1)))
    sensor = next(s for s in scene.sensors if s.kind == "displacement")
    assert mesh.point_data["displacement"][centre, 2] == pytest.approx(
        result.values[sensor.name][-1], abs=1e-12)
