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
