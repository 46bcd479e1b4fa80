"""Bad input gives an error that names what is wrong and where."""

import numpy as np
import pytest
import scipy.sparse as sp

from flexfmu.errors import InputError
from flexfmu.fe import BeamSection, FEModel, Material, rectangular_plate, straight_beam
from flexfmu.modal.eigen import normal_modes


def small_model(K, M, n_nodes=1):
    dofs = np.stack([np.repeat(np.arange(n_nodes), 6), np.tile(np.arange(6), n_nodes)], axis=1)
    return FEModel(np.arange(1, n_nodes + 1), np.zeros((n_nodes, 3)), dofs, K, M,
                   np.zeros(6 * n_nodes, bool), source="test.full")


def test_asymmetric_mass():
    K, M = sp.eye(6), sp.eye(6).tolil()
    M[0, 1] = 0.5
    with pytest.raises(InputError, match=r"test.full: mass.*not symmetric.*row 0, column 1|row 1, column 0"):
        small_model(K, M)


def test_indefinite_mass_negative_diagonal():
    M = sp.diags([1, 1, -1, 1, 1, 1.0])
    with pytest.raises(InputError, match=r"mass at node 1 uz.*indefinite"):
        small_model(sp.eye(6), M)


def test_indefinite_mass_with_positive_diagonal(steel):
    """Positive diagonal, but [[1, 2], [2, 1]] has eigenvalue -1: caught by the LDL^T pivots."""
    beam = straight_beam([0, 0, 0], [1, 0, 0], 2, BeamSection.rectangle(0.1, 0.01), steel)
    M = beam.mass.tolil()
    M[0, 6] = M[6, 0] = 10 * max(M[0, 0], M[6, 6])
    bad = FEModel(beam.node_ids, beam.coords, beam.dofs, beam.stiffness, M, beam.fixed)
    with pytest.raises(InputError, match="not positive definite"):
        normal_modes(bad, 2)


def test_mismatched_sizes():
    with pytest.raises(InputError, match=r"stiffness matrix has shape \(5, 5\), expected \(6, 6\)"):
        small_model(sp.eye(5), sp.eye(6))


def test_nan_in_matrix():
    K = sp.eye(6).tolil()
    K[3, 3] = np.nan
    with pytest.raises(InputError, match="non-finite entry in row 3"):
        small_model(K, sp.eye(6))


@pytest.mark.parametrize("field, kwargs", [
    ("area", dict(area=0.0, iy=1e-8, iz=1e-8, torsion_constant=1e-8)),
    ("iz", dict(area=1e-3, iy=1e-8, iz=-1e-8, torsion_constant=1e-8)),
    ("torsion_constant", dict(area=1e-3, iy=1e-8, iz=1e-8, torsion_constant=float("nan"))),
])
def test_bad_section_properties(field, kwargs):
    with pytest.raises(InputError, match=rf"{field} = .*finite and > 0"):
        BeamSection(**kwargs)


def test_bad_material_and_mesh(steel):
    with pytest.raises(InputError, match="poisson_ratio = 0.5"):
        Material(7700, 207e9, 0.5)
    with pytest.raises(InputError, match="youngs_modulus = -1"):
        Material(7700, -1, 0.3)
    with pytest.raises(InputError, match="elements = 0"):
        straight_beam([0, 0, 0], [1, 0, 0], 0, BeamSection.rectangle(0.1, 0.01), steel)
    with pytest.raises(InputError, match="parallel to the beam axis"):
        straight_beam([0, 0, 0], [1, 0, 0], 2, BeamSection.rectangle(0.1, 0.01), steel,
                      orientation=[2, 0, 0])
    with pytest.raises(InputError, match="thickness"):
        rectangular_plate([0, 0, 0], [1, 1], [2, 2], 0.0, steel)


def test_interface_node_that_does_not_exist(steel):
    from flexfmu.modal.craig_bampton import craig_bampton
    beam = straight_beam([0, 0, 0], [1, 0, 0], 2, BeamSection.rectangle(0.1, 0.01), steel)
    with pytest.raises(InputError, match=r"interface = \[7\]"):
        craig_bampton(beam, [7], 2)
    with pytest.raises(InputError, match="node = 99"):
        beam.node_index(99)
    with pytest.raises(InputError, match="unknown node set"):
        beam.node_set("tip")


@pytest.mark.parametrize("table, old, new, key", [
    ("solver", "rho_inf = 0.8", "rho_inf = 0.8\nstepp = 1e-3", "solver.stepp"),
    ("bodies", 'count = 4                         # fixed-interface normal modes',
     "count = 4\ncuont = 8", "cuont"),
    ("scene", 'name = "pendulum_free"', 'name = "pendulum_free"\ngravty = [0.0, 0.0, 0.0]', "gravty")])
def test_unknown_keys_in_a_scenario_are_refused_with_the_known_ones(tmp_path, table, old, new, key):
    """A misspelt option must not pass silently: it is named, with the keys known there."""
    from conftest import scenario_variant
    from flexfmu.scene import load_scene
    path = scenario_variant(tmp_path, "pendulum_free.toml", (old, new))
    with pytest.raises(InputError, match=rf"{key.split('.')[-1]}.*unknown key \(known here: \[") as info:
        load_scene(path)
    assert str(path) in str(info.value)


STRESS_ON_TIP = '\n[[sensors]]\nname = "tip_stress"\ntype = "stress"\nbody = "tip_mass"\nat = [2.0, 0.0, 0.0]\n'


TIP_SENSOR = '[[sensors]]\nname = "tip_x"'


@pytest.mark.parametrize("edits, message", [
    [[(TIP_SENSOR, STRESS_ON_TIP + TIP_SENSOR)],
     "sensors.tip_stress.body = 'tip_mass': a stress sensor needs a flexible body"],
    [[(TIP_SENSOR, STRESS_ON_TIP + TIP_SENSOR), ("rho_inf = 0.8", "rho_inf = 0.8\nshortcuts = false")],
     "a stress sensor needs a flexible body"],
    [[('name = "tip_weld"', 'name = "motor"')], "joints = ['motor']: joint names must be unique"],
    [[("interval = 1e-3", "interval = 5.0")], "output.interval = 5.0: is longer than end_time"],
    [[('name = "tip_y"', 'name = "tip,y"')], "name = 'tip,y': must be a name"],
    [[('name = "tip_y"', 'name = "t"')], "the name t is the time column"],
    [[('name = "pendulum_free"', 'name = "../../x"')], "scene.name = '../../x': must be a name"],
    [[('name = "pendulum_free"', 'name = "a/b"')], "must be a name"],
], ids=["stress on the lumped tip", "stress on the rigid tip, no shortcuts", "duplicate joints",
        "interval past the end", "comma in a sensor name", "sensor named t", "scene name with ..",
        "scene name with a slash"])
def test_scenario_mistakes_are_one_line_errors(tmp_path, capsys, edits, message):
    """Mistakes that used to be accepted with a wrong or misleading result: `flexfmu run`
    refuses them before any work, naming the file, the key and the value."""
    from conftest import scenario_variant
    from flexfmu.cli import main
    path = scenario_variant(tmp_path, "pendulum_free.toml", *edits)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_a_box_must_have_two_corners_of_three_numbers(tmp_path):
    """box = [[0, 0, 0], [1]] used to be broadcast and clamped half the beam."""
    from conftest import scenario_variant
    from flexfmu.scene import load_scene
    support = '\n[[bodies.beam.supports]]\nbox = [[0.0, -1.0, -1.0], [1.0]]\ndofs = ["all"]\n'
    path = scenario_variant(tmp_path, "beam_static.toml",
                            ("[bodies.beam.modes]", support + "\n[bodies.beam.modes]"))
    with pytest.raises(InputError, match=r"box .*must be \[\[xmin, ymin, zmin\], \[xmax, ymax, zmax\]\]"):
        load_scene(path)


def test_files_that_are_not_scenarios_are_named(tmp_path, capsys):
    """`flexfmu run` on an FE file, a folder, UTF-16 or non-UTF-8 text: one line each; a
    UTF-8 byte-order mark is read as the text it marks."""
    from conftest import SCENARIOS
    from flexfmu.cli import main
    text = (SCENARIOS / "pendulum_free.toml").read_text().replace("end_time = 3.0", "end_time = 0.01")
    cases = {"model.full": (b"\x00\x01binary", "is not a scenario file"),
             "utf16.toml": (text.encode("utf-16"), "is UTF-16 text: save it as UTF-8"),
             "latin1.toml": ("# Gr\u00fc\u00dfe\n".encode("latin-1") + text.encode(), "is not UTF-8 text")}
    for name, (data, message) in cases.items():
        (tmp_path / name).write_bytes(data)
        assert main(["run", str(tmp_path / name), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert message in err and len(err.strip().splitlines()) == 1, err
    (tmp_path / "folder.toml").mkdir()
    assert main(["run", str(tmp_path / "folder.toml"), "--out", str(tmp_path / "out")]) == 2
    assert "is a folder" in capsys.readouterr().err
    (tmp_path / "bom.toml").write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert main(["run", str(tmp_path / "bom.toml"), "--out", str(tmp_path / "out")]) == 0


def test_sizes_are_checked_before_anything_is_allocated(tmp_path, capsys):
    """end_time = 1e9 at a 1 ms interval (1e12 samples, 7 TiB of time stamps) is refused
    when the file is read, naming what is too big."""
    from conftest import scenario_variant
    from flexfmu.cli import main
    path = scenario_variant(tmp_path, "pendulum_free.toml", ("end_time = 3.0", "end_time = 1e9"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "gives 1e+12 samples" in capsys.readouterr().err
    path = scenario_variant(tmp_path, "pendulum_pid.toml", ("period = 1e-3", "period = 1e-12"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "controller.period = 1e-12: is shorter than 1 ns" in capsys.readouterr().err
    path = scenario_variant(tmp_path, "pendulum_free.toml", ("elements = 20", "elements = 1000000"))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "bodies.pendulum.fe.elements = 1000000: the element matrices would hold 1.44e+08 " \
        "entries" in err and "use fewer elements" in err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kernel", ["native", "python"])
@pytest.mark.parametrize("edits", [
    [("motor_torque = 0.0 ", "motor_torque = 1e12 ")],
    [("step = 1e-3 ", "step = 1000.0 "), ("end_time = 3.0", "end_time = 3000.0"),
     ("interval = 1e-3 ", "interval = 1000.0 ")],
], ids=["1e12 N m torque", "1000 s step"])
def test_a_diverging_run_ends_with_one_message(tmp_path, capsys, kernel, edits):
    """A step the solver cannot take, even in 64 parts, ends the run with the reason and
    the partial samples kept, in both engines, and no floating-point warnings on the way."""
    import warnings
    from conftest import scenario_variant
    from flexfmu.cli import main
    path = scenario_variant(tmp_path, "pendulum_free.toml", *edits,
                            ("rho_inf = 0.8", f'rho_inf = 0.8\nkernel = "{kernel}"'))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "non-finite" in err and "marked as partial" in err and len(err.splitlines()) == 2, err
    assert [str(w.message) for w in caught] == []


def test_modes_csv_into_a_folder_and_plot_without_sensors(tmp_path, capsys):
    from conftest import SCENARIOS
    from flexfmu.cli import main
    assert main(["modes", str(SCENARIOS / "beam_static.toml"), "--csv", str(tmp_path)]) == 2
    assert "--csv" in capsys.readouterr().err
    text = (SCENARIOS / "pendulum_free.toml").read_text().replace("end_time = 3.0", "end_time = 0.01")
    bare = tmp_path / "bare.toml"
    bare.write_text(text[:text.index("[[sensors]]")] + text[text.index("[solver]"):])
    assert main(["run", str(bare), "--out", str(tmp_path / "out"), "--plot"]) == 0
    assert "no figures: the scene has no sensors" in capsys.readouterr().out


@pytest.mark.parametrize("scene, edit, message", [
    ("pendulum_free.toml", ("damping = { beta = 1e-3 }", 'damping = { ratio = "a" }'),
     "bodies.pendulum.modes.damping.ratio = 'a'"),
    ("pendulum_free.toml", ("damping = { beta = 1e-3 }", "damping = { ratio = [0.1, 0.2] }"),
     "bodies.pendulum.modes.damping.ratio = (0.1, 0.2): 2 damping ratios for 10 modes"),
    ("pendulum_free.toml", ('interface = ["start", "end"]', 'interface = "start"'),
     "bodies.pendulum.modes.interface = 'start': must be a list"),
    ("beam_static.toml", ('dofs = ["ux", "uy", "uz", "rx"]', "dofs = 3"),
     "bodies.beam.supports[0].dofs = 3: must be DOF names"),
], ids=["ratio a string", "ratio per mode miscounted", "interface a string", "dofs a number"])
def test_wrong_types_in_bodies_name_the_key(tmp_path, capsys, scene, edit, message):
    from conftest import scenario_variant
    from flexfmu.cli import main
    path = scenario_variant(tmp_path, scene, edit)
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert message in err and str(path) in err and len(err.strip().splitlines()) == 1, err
