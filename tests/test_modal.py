"""Normal modes, Craig-Bampton reduction, inertia invariants, reduced-body files."""

import numpy as np
import pytest

from flexfmu.errors import InputError
from flexfmu.fe import (BeamSection, PointMassGroup, build_model, fix, node_at,
                        rectangular_plate, solve_static, straight_beam)
from flexfmu.mbs.body import BodyModel
from flexfmu.modal import cache as cache_module
from flexfmu.modal.cache import reduce_cached
from flexfmu.modal.craig_bampton import craig_bampton
from flexfmu.modal.damping import Damping
from flexfmu.modal.eigen import normal_modes, rigid_body_vectors
from flexfmu.modal.reduced_body import FORMAT_VERSION, ReducedBody, Reduction, reduce

SECTION = BeamSection.rectangle(height_y=0.1, width_z=0.01)   # scene P pendulum section


@pytest.fixture
def beam(steel):
    return straight_beam([0, 0, 0], [2, 0, 0], 20, SECTION, steel)


def reduced_static(model, shapes, f):
    Kr = shapes.T @ (model.stiffness @ shapes)
    return shapes @ np.linalg.solve(Kr, shapes.T @ f)


def test_craig_bampton_is_statically_exact_at_the_interface(beam, steel):
    clamped = fix(beam, beam.node_set("start"))
    interface = [node_at(beam, [1.0, 0, 0]), int(beam.node_set("end")[0])]
    modes = craig_bampton(clamped, interface, 3)
    rng = np.random.default_rng(1)
    f = np.zeros(beam.n_dof)
    f[clamped.dofs_of(interface)] = rng.normal(size=12) * np.tile([1e3, 1e2, 1e1, 1e1, 1e1, 1e2], 2)
    full = solve_static(clamped, f)
    red = reduced_static(clamped, modes.shapes, f)
    assert np.linalg.norm(red - full) < 1e-10 * np.linalg.norm(full)
    # a load at an interior node is not reproduced exactly: the check can fail
    g = np.zeros(beam.n_dof)
    g[clamped.dof_table[node_at(beam, [0.5, 0, 0]), 1]] = 1e3
    assert np.linalg.norm(reduced_static(clamped, modes.shapes, g) - solve_static(clamped, g)) \
        > 1e-6 * np.linalg.norm(solve_static(clamped, g))


def test_craig_bampton_free_body_self_equilibrated_loads(beam):
    """Floating body: deformation under self-equilibrated interface loads, rigid part removed."""
    ends = [int(beam.node_set("start")[0]), int(beam.node_set("end")[0])]
    modes = craig_bampton(beam, ends, 2)
    assert modes.n_rigid == 6 and modes.shapes.shape[1] == 12 - 6 + 2
    f = np.zeros(beam.n_dof)
    f[beam.dof_table[ends[0], 1]] = 100.0
    f[beam.dof_table[ends[1], 1]] = -100.0
    f[beam.dof_table[ends[1], 5]] = 200.0                  # closes the moment balance
    R = rigid_body_vectors(beam)
    assert np.abs(R.T @ f).max() < 1e-9
    # full solution: hold the root, then strip the rigid part M-orthogonally
    M = beam.mass
    def elastic(u):
        return u - R @ np.linalg.solve(R.T @ M @ R, R.T @ (M @ u))
    full = elastic(solve_static(fix(beam, [ends[0]]), f))
    red = elastic(reduced_static(beam, modes.shapes, f))
    assert np.linalg.norm(red - full) < 1e-9 * np.linalg.norm(full)


def test_orthonormalised_modes(beam):
    modes = craig_bampton(beam, [0, 20], 6)
    S = modes.shapes
    assert np.abs(S.T @ beam.mass @ S - np.eye(S.shape[1])).max() < 1e-10
    Kr = S.T @ beam.stiffness @ S
    assert np.abs(Kr - np.diag(modes.omega2)).max() < 1e-10 * modes.omega2.max()
    R = rigid_body_vectors(beam)
    assert np.abs(R.T @ beam.mass @ S).max() < 1e-10          # no rigid-body content


def test_craig_bampton_with_all_modes_equals_full_model(steel):
    small = straight_beam([0, 0, 0], [2, 0, 0], 4, SECTION, steel)
    """30 DOFs, 6 rigid: 24 elastic modes; CB with 12 interface DOFs and all 18 interior
    modes spans the whole space, so it gives the same 24 frequencies."""
    full = normal_modes(small, 24).omega2
    cb = craig_bampton(small, [0, 4], 18).omega2
    assert cb.size == 24 and np.allclose(cb, full, rtol=1e-9)


def test_craig_bampton_converges_to_free_modes_from_above(beam):
    free = normal_modes(beam, 4).omega2
    errs = [(craig_bampton(beam, [0, 20], n).omega2[:4] / free - 1).max() for n in (2, 6, 12, 48)]
    assert min(errs) > -1e-12                                 # Rayleigh-Ritz: upper bounds
    assert errs[0] > errs[1] > errs[2] > errs[3] and errs[3] < 2e-5


def test_interface_that_does_not_hold_the_body(steel):
    """Two unconnected beams with the interface on one: the other floats."""
    a = straight_beam([0, 0, 0], [1, 0, 0], 2, SECTION, steel)
    b = straight_beam([0, 1, 0], [1, 1, 0], 2, SECTION, steel)
    group_b = type(b.elements[0])(b.elements[0].connectivity + a.n_nodes, SECTION, steel,
                                  b.elements[0].orientation)
    both = build_model(np.vstack([a.coords, b.coords]), [a.elements[0], group_b])
    with pytest.raises(InputError, match="does not hold the body"):
        craig_bampton(both, [0], 2)
    with pytest.raises(InputError, match="mechanism"):
        normal_modes(both, 2)                    # 12 zero modes, only 6 rigid-body ones


def test_mode_selection_by_count_and_cutoff(beam):
    all10 = normal_modes(beam, 10).frequencies_hz
    cut = normal_modes(beam, None, max_frequency_hz=100.0).frequencies_hz
    assert np.allclose(cut, all10[all10 <= 100.0], rtol=1e-10) and cut.size >= 3
    both = normal_modes(beam, 2, max_frequency_hz=100.0).frequencies_hz
    assert both.size == 2
    # Craig-Bampton by cut-off: the 12 interface DOFs less the 6 rigid motions, plus the
    # fixed-interface modes up to 150 Hz (those of the beam clamped at both ends: 5 here)
    cb = craig_bampton(beam, [0, 20], None, max_frequency_hz=150.0)
    clamped = normal_modes(fix(beam, [0, 20]), None, max_frequency_hz=150.0).frequencies_hz
    assert clamped.size == 5 and cb.shapes.shape[1] == 6 + clamped.size


def test_more_modes_than_the_body_has_is_an_error_naming_the_count(steel):
    """A one-element beam held at both ends has no interior to take fixed-interface modes
    from; two elements have 6 interior DOFs; a free four-element beam has 24 elastic ones."""
    one = straight_beam([0, 0, 0], [1, 0, 0], 1, SECTION, steel)
    two = straight_beam([0, 0, 0], [1, 0, 0], 2, SECTION, steel)
    for model, nodes, count, left in ((one, [0, 1], 1, 0), (two, [0, 2], 7, 6)):
        with pytest.raises(InputError, match=f"than the {left} elastic") as err:
            craig_bampton(model, nodes, count)
        assert err.value.field == "count" and err.value.value == count
    assert craig_bampton(two, [0, 2], 6).shapes.shape[1] == 6 + 6
    assert craig_bampton(one, [0, 1], None, max_frequency_hz=100.0).shapes.shape[1] == 6
    with pytest.raises(InputError, match="than the 24 elastic"):
        normal_modes(straight_beam([0, 0, 0], [2, 0, 0], 4, SECTION, steel), 25)


def test_invariants_mass_centre_and_inertia(beam, steel):
    """Beam plus a 50 kg tip mass: invariants against rigid-body mechanics by hand."""
    tip = int(beam.node_set("end")[0])
    J_tip = np.diag([0.05, 0.05, 0.05])
    model = build_model(beam.coords, list(beam.elements) + [PointMassGroup([tip], 50.0, J_tip)],
                        node_sets=beam.node_sets)
    body = reduce(model, Reduction(interface=(0, tip), n_modes=4))
    inv = body.invariants
    rho, L, A = steel.density, 2.0, SECTION.area
    m_beam = rho * A * L
    assert inv.mass == pytest.approx(m_beam + 50.0, rel=1e-12)
    assert np.allclose(inv.centre_of_mass, [(m_beam * 1.0 + 50.0 * 2.0) / (m_beam + 50), 0, 0],
                       rtol=1e-12, atol=1e-14)
    Ixx = rho * L * SECTION.polar_moment + 0.05
    Iyy = m_beam * L**2 / 3 + rho * L * SECTION.iy + 50 * L**2 + 0.05
    Izz = m_beam * L**2 / 3 + rho * L * SECTION.iz + 50 * L**2 + 0.05
    assert np.allclose(inv.inertia, np.diag([Ixx, Iyy, Izz]), rtol=1e-12, atol=1e-12)
    # orthonormal elastic modes carry no rigid content: zero modal momentum coupling
    assert np.abs(inv.translation_coupling).max() < 1e-10
    assert np.abs(inv.rotation_coupling).max() < 1e-9


def test_invariants_of_plate_against_independent_route(steel):
    """Thin plate: S and J from the shell mass against the solid-plate integrals, and the
    q-dependent invariants against finite differences of J(q) = R(q)^T M R(q)."""
    a, b, h = 1.0, 0.6, 0.01
    plate = rectangular_plate([0.2, -0.1, 0.05], [a, b], [6, 4], h, steel)
    body = reduce(plate, Reduction(n_modes=3))
    inv = body.invariants
    m = steel.density * a * b * h
    c = np.array([0.2 + a / 2, -0.1 + b / 2, 0.05])
    assert inv.mass == pytest.approx(m, rel=1e-12)
    assert np.allclose(inv.centre_of_mass, c, rtol=1e-12)
    S = inv.first_moment                     # T^T M R0 = -skew(S0): two routes agree
    assert np.allclose(inv.translation_rotation,
                       -np.array([[0, -S[2], S[1]], [S[2], 0, -S[0]], [-S[1], S[0], 0]]), rtol=1e-12)
    Jc = m / 12 * np.diag([b**2 + h**2, a**2 + h**2, a**2 + b**2])     # solid thin plate
    J_origin = Jc + m * (c @ c * np.eye(3) - np.outer(c, c))
    # the drilling rotation carries rho h^3/12 of inertia, which a solid plate lacks
    drilling = np.diag([0, 0, m * h**2 / 12])
    assert np.allclose(inv.inertia, J_origin + drilling, rtol=1e-12, atol=1e-12)
    # q-dependence: compare J(q) assembled directly with the invariant expansion
    from flexfmu.modal.invariants import rotation_field
    q = np.array([1e-3, -2e-3, 5e-4])
    disp = body.modes_t @ q                                          # (N, 3)
    R = rigid_body_vectors(plate, about=np.zeros(3))[:, 3:] + rotation_field(plate, disp[:, :, None])[:, :, 0]
    direct = R.T @ plate.mass @ R
    expanded = inv.inertia + np.einsum("k,kij->ij", q, inv.inertia_q + inv.inertia_q.transpose(0, 2, 1)) \
        + np.einsum("k,l,klij->ij", q, q, inv.inertia_qq)
    assert np.allclose(direct, expanded, rtol=1e-12, atol=1e-12 * np.abs(direct).max())


def test_damping_matrices():
    w2 = np.array([4.0, 100.0, 2500.0])
    assert np.allclose(Damping(beta=1e-3).matrix(w2), np.diag(1e-3 * w2))
    assert np.allclose(Damping(ratio=0.02).matrix(w2), np.diag(2 * 0.02 * np.sqrt(w2)))
    assert np.allclose(Damping(ratio=(0.01, 0.02, 0.03)).matrix(w2),
                       np.diag(2 * np.array([0.01, 0.02, 0.03]) * np.sqrt(w2)))
    with pytest.raises(InputError, match="3 modes"):
        Damping(ratio=(0.01, 0.02)).matrix(w2)
    with pytest.raises(InputError, match="not both"):
        Damping(beta=1e-3, ratio=0.01)


def test_modal_stress_of_simply_supported_mode(steel):
    """Mode 1 of a simply supported beam is A sin(pi x / L): the midspan fibre stress is
    E c A (pi / L)^2."""
    s = BeamSection.rectangle(height_y=0.01, width_z=0.1)
    b = straight_beam([0, 0, 0], [2, 0, 0], 40, s, steel)
    b = fix(b, b.node_set("all"), ["ux", "uz", "rx", "ry"])
    b = fix(fix(b, b.node_set("start"), ["uy"]), b.node_set("end"), ["uy"])
    body = reduce(b, Reduction(n_modes=1))
    centre = node_at(b, [1.0, 0, 0])
    amplitude = body.modes_t[centre, 1, 0]
    element = 19                                   # ends at the centre node
    sigma = body.stress["beam_stress"][element, 1, 1, 0]
    assert abs(sigma) == pytest.approx(steel.youngs_modulus * s.cy * abs(amplitude) * (np.pi / 2) ** 2,
                                       rel=1e-3)


def test_reduced_body_file_round_trip(beam, tmp_path):
    body = reduce(beam, Reduction(interface=(0, 20), n_modes=3, damping=Damping(beta=1e-3)))
    path = body.save(tmp_path / "pendulum.npz")
    back = ReducedBody.load(path)
    assert back.source_hash == body.source_hash and back.name == body.name
    for name in ("coords", "frequencies_hz", "stiffness", "damping", "modes_t", "modes_r"):
        assert np.array_equal(getattr(back, name), getattr(body, name)), name
    assert np.array_equal(back.invariants.inertia_qq, body.invariants.inertia_qq)
    assert np.array_equal(back.stress["beam_stress"], body.stress["beam_stress"])
    with np.load(path, allow_pickle=False) as data:             # plain arrays only
        assert int(data["format_version"]) == FORMAT_VERSION
        assert all(data[k].dtype != object for k in data.files)


def test_reduced_body_file_errors(beam, tmp_path):
    body = reduce(beam, Reduction(n_modes=2))
    arrays = dict(np.load(body.save(tmp_path / "b.npz")))
    arrays["format_version"] = np.array(99)
    np.savez(tmp_path / "future.npz", **arrays)
    with pytest.raises(InputError, match="format version"):
        ReducedBody.load(tmp_path / "future.npz")
    arrays["format_version"] = np.array(FORMAT_VERSION)
    arrays["modes_t"] = arrays["modes_t"][:, :, :1]
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(InputError, match="modes_t"):
        ReducedBody.load(tmp_path / "bad.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file")
    with pytest.raises(InputError, match="cannot read"):
        ReducedBody.load(tmp_path / "junk.npz")


def test_hash_follows_the_fe_data_and_settings(beam, steel):
    from flexfmu.modal.reduced_body import source_hash
    base = source_hash(beam, Reduction(n_modes=3))
    assert source_hash(beam, Reduction(n_modes=3)) == base
    assert source_hash(beam, Reduction(n_modes=4)) != base
    stiffer = straight_beam([0, 0, 0], [2, 0, 0], 20, SECTION,
                            type(steel)(steel.density, 2 * steel.youngs_modulus, steel.poisson_ratio))
    assert source_hash(stiffer, Reduction(n_modes=3)) != base


def test_cache_computes_once(beam, tmp_path, monkeypatch):
    calls = []
    real = cache_module.reduce
    monkeypatch.setattr(cache_module, "reduce", lambda *a, **k: calls.append(1) or real(*a, **k))
    first = reduce_cached(beam, Reduction(n_modes=3), cache_dir=tmp_path)
    second = reduce_cached(beam, Reduction(n_modes=3), cache_dir=tmp_path)
    assert len(calls) == 1 and np.array_equal(first.modes_t, second.modes_t)
    reduce_cached(beam, Reduction(n_modes=4), cache_dir=tmp_path)
    assert len(calls) == 2 and len(list(tmp_path.glob("*.npz"))) == 2


@pytest.mark.parametrize("damage", [lambda b: b[:100], lambda b: b""], ids=["truncated", "empty"])
def test_a_damaged_cache_file_is_computed_again_with_a_warning(beam, tmp_path, damage):
    first = reduce_cached(beam, Reduction(n_modes=3), cache_dir=tmp_path)
    (path,) = tmp_path.glob("*.npz")
    path.write_bytes(damage(path.read_bytes()))
    with pytest.warns(cache_module.CacheWarning, match="cannot read reduced body"):
        again = reduce_cached(beam, Reduction(n_modes=3), cache_dir=tmp_path)
    assert np.array_equal(first.modes_t, again.modes_t)
    assert np.array_equal(ReducedBody.load(path).modes_t, first.modes_t)   # written anew


def test_a_cache_folder_that_cannot_be_written_is_left_alone_with_a_warning(beam, tmp_path):
    blocker = tmp_path / "cache"
    blocker.write_text("a file, not a folder")
    with pytest.warns(cache_module.CacheWarning, match="not cached: cannot write"):
        body = reduce_cached(beam, Reduction(n_modes=3), cache_dir=blocker)
    assert body.stiffness.size == 3
    assert blocker.read_text() == "a file, not a folder"


def test_no_dense_square_matrices_on_large_models(steel):
    """Modes of a 5766-DOF plate stay far below one dense n x n array (266 MB)."""
    import tracemalloc
    plate = rectangular_plate([0, 0, 0], [1, 1], [30, 30], 0.01, steel)
    tracemalloc.start()
    normal_modes(plate, 5)                                  # free: rigid-body modes deflated
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 0.25 * 8 * plate.n_dof**2


def test_frame_on_a_node_makes_the_modes_vanish_there_and_keeps_the_natural_frequencies(beam):
    """The two frames span the same motions with the rigid ones: the free-floating
    frequencies of the coupled (6 + m) problem agree, while every mode of the attached
    frame is zero at its node."""
    ends = (int(beam.node_set("start")[0]), int(beam.node_set("end")[0]))
    mean_axis = reduce(beam, Reduction(interface=ends, n_modes=4))
    attached = reduce(beam, Reduction(interface=ends, n_modes=4, frame=ends[0]))
    assert attached.n_modes == mean_axis.n_modes == 10
    assert not np.any(attached.modes_t[ends[0]]) and not np.any(attached.modes_r[ends[0]])
    assert np.abs(mean_axis.modes_t[ends[0]]).max() > 0.1
    f_mean, _ = BodyModel.flexible(mean_axis).natural_modes()
    f_attached, _ = BodyModel.flexible(attached).natural_modes()
    assert np.allclose(f_attached, f_mean, rtol=1e-9)
    assert not np.allclose(attached.frequencies_hz, mean_axis.frequencies_hz, rtol=1e-3)


def test_frame_must_be_a_node_of_the_interface_of_a_floating_body(beam):
    ends = (int(beam.node_set("start")[0]), int(beam.node_set("end")[0]))
    with pytest.raises(InputError, match="frame node must be one of the interface"):
        reduce(beam, Reduction(interface=ends[1:], n_modes=4, frame=ends[0]))
    with pytest.raises(InputError, match="no floating frame"):
        reduce(fix(beam, [5]), Reduction(interface=ends, n_modes=4, frame=ends[0]))
