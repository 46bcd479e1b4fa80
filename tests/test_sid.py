"""SID bodies: export and import, round trip, and welib's SID of the same beam."""

import dataclasses
import hashlib
import io
import sys
import tarfile
import urllib.request

import numpy as np
import pytest

from flexfmu.cli import main
from flexfmu.errors import InputError
from flexfmu.fe import BeamSection, Material, straight_beam
from flexfmu.modal.cache import default_cache_dir
from flexfmu.modal.reduced_body import Reduction, reduce
from flexfmu.modal.sid import SIDWarning, body_to_sid, parse_sid, read_sid, sid_to_body
from flexfmu.scene import load_scene
from flexfmu.sim.plant import build_plant, reduce_body
from flexfmu.sim.run import simulate
from conftest import SCENARIOS

# welib 4.2.1 from its source release on PyPI: the release does not install with pip (its
# setup.py reads a requirements.txt it does not ship), so its pure-Python package is put
# on the path; pinned by its SHA-256.
WELIB_URL = ("https://files.pythonhosted.org/packages/04/ed/a5c1ff01a16191d0177b87c8f3b23822"
             "c984723dfbf047e79b629bc4a3df/welib-4.2.1.tar.gz")
WELIB_SHA256 = "d28f4efd9a0415d78edd0aa12cddfc30e0cbd0d4765a7ec13fe7925e6061183e"

L = 2.0
SECTION = BeamSection.rectangle(height_y=0.1, width_z=0.01)
STEEL = Material(7700.0, 207e9, 0.3)


def sid_scene(tmp_path, sid_file, source="pendulum_free.toml", kernel=None):
    """``source`` with its pendulum's FE model and modes replaced by ``sid_file``."""
    text = (SCENARIOS / source).read_text()
    text = text[:text.index("[bodies.pendulum.fe]")] + text[text.index("[bodies.tip_mass]"):]
    text = text.replace('[bodies.pendulum]\ntype = "flexible"\n',
                        f'[bodies.pendulum]\ntype = "flexible"\nsid = "{sid_file.name}"\n')
    if kernel:
        text = text.replace("rho_inf = 0.8", f'rho_inf = 0.8\nkernel = "{kernel}"')
    path = tmp_path / f"from_sid_{kernel or 'default'}.toml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def pendulum_sid(tmp_path_factory):
    """P1's pendulum body, exported with the command line; and the body it came from."""
    path = tmp_path_factory.mktemp("sid") / "pendulum.sid"
    assert main(["export-sid", str(SCENARIOS / "pendulum_free.toml"), "pendulum", "-o",
                 str(path)]) == 0
    scene = load_scene(SCENARIOS / "pendulum_free.toml")
    return path, reduce_body(scene, scene.flexible_bodies[0])


def test_round_trip_is_bit_exact(pendulum_sid):
    path, body = pendulum_sid
    back = read_sid(path, "pendulum")
    for f in dataclasses.fields(body.invariants):
        assert np.array_equal(getattr(back.invariants, f.name), getattr(body.invariants, f.name)), f.name
    for name in ("node_ids", "coords", "modes_t", "modes_r", "stiffness", "damping",
                 "frequencies_hz"):
        assert np.array_equal(getattr(back, name), getattr(body, name)), name


@pytest.mark.parametrize("kernel", ["native", "python"])
def test_a_scene_built_from_the_exported_sid_runs_p1_like_the_original(tmp_path, pendulum_sid,
                                                                      kernel):
    path, _ = pendulum_sid
    (tmp_path / path.name).write_bytes(path.read_bytes())
    end = "end_time = 3.0" if kernel == "native" else "end_time = 0.5"
    original = tmp_path / "original.toml"
    text = (SCENARIOS / "pendulum_free.toml").read_text().replace("end_time = 3.0", end)
    original.write_text(text.replace("rho_inf = 0.8", f'rho_inf = 0.8\nkernel = "{kernel}"'))
    imported = sid_scene(tmp_path, path, kernel=kernel)
    imported.write_text(imported.read_text().replace("end_time = 3.0", end))
    a, b = simulate(load_scene(original)), simulate(load_scene(imported))
    assert a.t.size == b.t.size and a.t.size > 400
    for name in ("tip_x", "tip_y"):
        assert np.abs(a.values[name] - b.values[name]).max() <= 1e-12


def test_a_spin_up_beam_read_from_its_sid_carries_its_stiffening(tmp_path):
    """A body read from a SID file (as one reduced elsewhere, an ANSYS body through a SID
    writer among them) carries the first-order terms it holds: R4's beam exported and read
    back, with stiffening left to "auto", turns it on for the hub's spin and runs R4's
    20 s like the scene's own body (v_tip and u_tip within 1e-9 of their peaks)."""
    sid = tmp_path / "beam.sid"
    assert main(["export-sid", str(SCENARIOS / "spinup_4.toml"), "beam", "-o", str(sid)]) == 0
    text = (SCENARIOS / "spinup_4.toml").read_text()
    text = (text[:text.index("[bodies.beam.fe]")] + text[text.index("[[joints]]"):])
    text = text.replace('[bodies.beam]\ntype = "flexible"\n',
                        f'[bodies.beam]\ntype = "flexible"\nsid = "{sid.name}"\n')
    path = tmp_path / "from_sid.toml"
    path.write_text(text.replace("stiffening = true ", 'stiffening = "auto" '))
    plant = build_plant(load_scene(path))
    assert plant.stiffening.startswith("stiffening on: joint 'hub' spins up to 4 rad/s")
    a, b = simulate(load_scene(SCENARIOS / "spinup_4.toml")), simulate(load_scene(path))
    for name in ("v_tip", "u_tip"):
        peak = np.abs(a.values[name]).max()
        assert np.abs(a.values[name] - b.values[name]).max() <= 1e-9 * peak, name


def test_the_file_holds_the_sid_blocks_in_order(pendulum_sid):
    path, body = pendulum_sid
    text = path.read_text()
    heads = [line for line in text.splitlines() if line in (
        "refmod", "new frame", "mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe", "ksigma", "Ke",
        "De")]
    assert heads == ["refmod", "new frame", "mdCM", "J", "Ct", "Cr", "Me", "Gr", "Ge", "Oe",
                     "ksigma", "Ke", "De"]
    assert text.count("new node = ") == body.node_ids.size
    sid = parse_sid(text)
    assert sid.mass == pytest.approx(7700 * SECTION.area * L, rel=1e-12)
    # the uniform beam's centre of mass is at mid-length; J and Me are written as lower
    # triangles (structure 2) and read back symmetric
    assert np.allclose(sid.blocks["mdCM"].M0[:, 0] / sid.mass, [1.0, 0, 0], atol=1e-12)
    assert "    m0( 1, 2)    =" not in text.split("\nJ\n")[1].split("end J")[0]
    assert np.array_equal(sid.blocks["Me"].M0, np.eye(body.n_modes))


def test_modes_that_are_not_orthonormal_are_brought_to_the_orthonormal_basis(pendulum_sid):
    """The same body with its modes scaled and mixed (q = V q'): the imported body has the
    same frequencies, and in the orthonormal basis the same invariants up to mode signs."""
    path, body = pendulum_sid
    sid = parse_sid(path.read_text())
    m = body.n_modes
    rng = np.random.default_rng(3)
    V = np.eye(m) * rng.uniform(0.5, 2.0, m) + 0.1 * rng.standard_normal((m, m))
    def linear(x, axis):            # a term linear in the modes along ``axis``
        return np.moveaxis(np.tensordot(np.moveaxis(x, axis, -1), V, axes=1), -1, axis)
    b = sid.blocks
    b["Me"].M0, b["Ke"].M0, b["De"].M0 = (V.T @ b[k].M0 @ V for k in ("Me", "Ke", "De"))
    b["mdCM"].M1 = linear(b["mdCM"].M1, 2)
    b["J"].M1 = linear(b["J"].M1, 2)
    b["Ct"].M0 = linear(b["Ct"].M0, 0)
    b["Cr"].M0 = linear(b["Cr"].M0, 0)
    b["Cr"].M1 = linear(linear(b["Cr"].M1, 0), 2)
    for k in ("Gr", "Ge", "Oe"):
        del b[k]
    for node in sid.nodes:
        node.phi, node.psi = node.phi @ V, node.psi @ V
    mixed = sid_to_body(sid, "pendulum")
    assert np.allclose(mixed.frequencies_hz, body.frequencies_hz, rtol=1e-9)
    signs = np.sign(np.einsum("nik,nik->k", mixed.modes_t, body.modes_t))
    assert np.allclose(mixed.modes_t * signs, body.modes_t, atol=1e-9)
    inv, ref = mixed.invariants, body.invariants
    assert np.allclose(inv.translation_coupling * signs, ref.translation_coupling, atol=1e-9)
    assert np.allclose(inv.rotation_coupling * signs, ref.rotation_coupling, atol=1e-9)
    sym = lambda B: B + B.transpose(0, 2, 1)
    assert np.allclose(sym(inv.inertia_q) * signs[:, None, None], sym(ref.inertia_q), atol=1e-9)
    assert np.allclose(inv.rotation_coupling_q * np.outer(signs, signs)[:, None, :],
                       ref.rotation_coupling_q, atol=1e-9)
    assert not inv.inertia_qq.any()                 # Gr left out: J to first order


def corrupt(text: str, old: str, new: str, count: int = 1) -> str:
    assert old in text
    return text.replace(old, new, count)


@pytest.mark.parametrize("change, message", [
    (lambda t: t[:len(t) // 2], "the file ends early"),
    (lambda t: corrupt(t, "    m0( 1, 1)    = 0.0", "    m0( 1, 1)    = nan"), "must be finite"),
    (lambda t: corrupt(t, "    m0( 1, 1)    = 0.0", "    m0( 1, 1)    = 1.2.3"), "not a number"),
    (lambda t: corrupt(t, "    m0( 1, 1)    = 0.0", "    m0( 4, 1)    = 0.0"), "must be in [1, 3]"),
    (lambda t: corrupt(t, "new frame", "new frames"), "expected 'new frame'"),
    (lambda t: corrupt(t, "    mass           = ", "    mass           = -"), "mass must be > 0"),
    (lambda t: corrupt(t, "\nksigma\n    order        = 0\n    nrow         = 10",
                       "\nksigma\n    order        = 0\n    nrow         = 11"), "ksigma = None: has 11 x 1"),
    (lambda t: corrupt(t, "\nKe\n", "\nKx\n").replace("end Ke", "end Kx"), "Ke = None: missing block"),
    (lambda t: corrupt(t, "new node = 2", "new node = 1"), "node numbers repeat"),
    (lambda t: corrupt(t, "\nMe\n    order        = 0\n    nrow         = 10",
                       "\nMe\n    order        = 0\n    nrow         = 11"), "must be square"),
])
def test_a_damaged_sid_file_is_an_error_naming_file_and_place(tmp_path, pendulum_sid, change,
                                                              message):
    path, _ = pendulum_sid
    bad = tmp_path / "bad.sid"
    bad.write_text(change(path.read_text()))
    with pytest.raises(InputError) as err:
        read_sid(bad)
    assert str(bad) in str(err.value) and message in str(err.value)


def test_terms_that_contradict_each_other_are_an_error(tmp_path, pendulum_sid):
    """Gr's and Ge's terms restate J's and Cr's: a file whose two do not match is refused."""
    path, body = pendulum_sid
    for block, name in (("Gr", "Gr"), ("Ge", "Ge")):
        sid = parse_sid(path.read_text())
        sid.blocks[block].M0 *= -1.0
        with pytest.raises(InputError, match=f"{name} = None: .*match"):
            sid_to_body(sid, "pendulum", "f.sid")


def test_modes_holding_a_rigid_motion_are_an_error(pendulum_sid):
    """A mode that is a rigid translation duplicates the frame's: refused, not run."""
    path, body = pendulum_sid
    sid = parse_sid(path.read_text())
    mass = sid.mass
    for node in sid.nodes:                  # mode 1 becomes a unit translation along y ...
        node.phi[:, 0], node.psi[:, 0] = [0.0, 1.0 / np.sqrt(mass), 0.0], 0.0
    b = sid.blocks                          # ... with the invariants that go with it
    b["Ct"].M0[0] = b["mdCM"].M1[:, 0, 0] = [0.0, np.sqrt(mass), 0.0]
    b["Cr"].M0[0] = np.cross(b["mdCM"].M0[:, 0], [0.0, 1.0, 0.0]) / np.sqrt(mass)
    b["Ke"].M0[0, 0] = 0.0
    with pytest.raises(InputError, match="rigid-body motions"):
        sid_to_body(sid, "pendulum", "f.sid")


def test_geometric_stiffening_terms_round_trip_and_need_gr_to_tell_oe_apart(pendulum_sid):
    """The stiffening of the unit load cases travels in Ct, Cr, Oe and phi of order 1 and
    reads back to round-off; without Gr of order 1, Oe's centrifugal part cannot be told
    from its kinematic part and is left out, with a warning."""
    path, body = pendulum_sid
    back = read_sid(path, "pendulum").stiffening
    st = body.stiffening
    assert np.array_equal(back.nodes, st.nodes)
    scale = np.abs(st.inertial).max()
    assert np.abs(back.inertial - st.inertial).max() < 1e-12 * scale
    assert np.abs(back.nodal - st.nodal).max() < 1e-12 * np.abs(st.nodal).max()
    sid = parse_sid(path.read_text())
    sid.blocks["Gr"].M1 = None
    with pytest.warns(SIDWarning, match="Oe's first-order terms hold centrifugal stiffening"):
        partial = sid_to_body(sid, "pendulum", "f.sid").stiffening
    assert not partial.inertial[6:].any()
    assert np.abs(partial.inertial[:6] - st.inertial[:6]).max() < 1e-12 * scale


def test_scene_and_command_errors(tmp_path, pendulum_sid, capsys):
    path, _ = pendulum_sid
    scene = sid_scene(tmp_path, path)
    with pytest.raises(InputError, match=r"bodies\.pendulum\.sid = .*file not found"):
        load_scene(scene)                                  # the SID file is not beside it
    (tmp_path / path.name).write_bytes(path.read_bytes())
    both = scene.read_text().replace('sid = "pendulum.sid"\n',
                                     'sid = "pendulum.sid"\nmodes = { count = 2 }\n')
    scene.write_text(both)
    with pytest.raises(InputError, match=r"bodies\.pendulum\.modes = None: a body read from a SID"):
        load_scene(scene)
    capsys.readouterr()
    out = str(tmp_path / "x.sid")
    assert main(["export-sid", str(SCENARIOS / "pendulum_free.toml"), "tip_mass", "-o", out]) == 2
    assert "no such flexible body" in capsys.readouterr().err
    assert main(["export-sid", str(SCENARIOS / "plate_gravity.toml"), "plate", "-o", out]) == 2
    assert "plate_gravity.toml: bodies.plate.supports" in capsys.readouterr().err
    assert not (tmp_path / "x.sid").exists()


# --- welib ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def welib_sid_module():
    """welib.yams.sid, from the pinned source release (downloaded once into the cache)."""
    root = default_cache_dir() / "welib-4.2.1"
    if not (root / "welib" / "yams" / "sid.py").is_file():
        with urllib.request.urlopen(WELIB_URL, timeout=120) as response:
            data = response.read()
        assert hashlib.sha256(data).hexdigest() == WELIB_SHA256
        with tarfile.open(fileobj=io.BytesIO(data)) as tar:
            members = [m for m in tar.getmembers() if m.name.startswith("welib-4.2.1/welib/")]
            tar.extractall(default_cache_dir(), members=members, filter="data")
    sys.path.insert(0, str(root))
    try:
        import welib.yams.sid as module
    finally:
        sys.path.remove(str(root))
    return module


def welib_and_ours(welib, elements: int, n_modes: int = 4):
    """welib's Beam2SID and flexfmu's reduction of the same uniform cantilever (Euler-
    Bernoulli, consistent mass, no rotary inertia, clamped at the root, which is the frame):
    the same bending modes, picked from welib's by frequency."""
    fe = straight_beam([0, 0, 0], [L, 0, 0], elements, SECTION, STEEL, rotary_inertia=False)
    ours = reduce(fe, Reduction(interface=(0,), n_modes=n_modes, frame=0))
    x = np.zeros((3, elements + 1))
    x[0] = np.linspace(0, L, elements + 1)
    each = lambda v: np.full(elements + 1, float(v))
    args = dict(m=each(STEEL.density * SECTION.area), Iy=each(SECTION.iy), Iz=each(SECTION.iz),
                G=STEEL.youngs_modulus / 2 / 1.3, Kv=each(SECTION.torsion_constant),
                A=each(SECTION.area), E=STEEL.youngs_modulus)
    with np.errstate(all="ignore"):
        every = welib.Beam2SID(x, [], **args)
        pick = [int(np.argmin(np.abs(every.freq - f))) for f in ours.frequencies_hz]
        return welib.Beam2SID(x, pick, **args), ours


def test_welib_sid_of_the_same_beam_agrees_each_difference_explained(tmp_path, welib_sid_module):
    """welib's SID text (6 decimals), read by flexfmu, against flexfmu's own reduction:
    - frequencies, mass, centre of mass, bending inertia, modal first moments, node shapes:
      the same FE matrices, equal to the file's 6 decimals;
    - J about the beam axis: welib's element puts its translational mass on the torsion
      DOFs (J_xx = m numerically), flexfmu the polar moment rho L Ip;
    - the q-dependent terms (J and Cr of order 1): welib integrates the shape products
      over each element, flexfmu takes the nodal rotation field of the modes; the two
      differ at O(h^2): under 1 % at 20 elements, 4x less at 40;
    - J's second-order term: welib's FEM SID has Gr of order 0 (first-order theory), so the
      imported body has none;
    - the stiffening of a frame acceleration along the beam (welib's Ct of order 1) is
      flexfmu's own, to the file's decimals; welib's Oe of order 1 holds its centrifugal
      stiffening with the kinematic terms, which its Gr of order 0 cannot tell apart: left
      out, with a warning."""
    welib_sid, ours = welib_and_ours(welib_sid_module, 20)
    path = tmp_path / "welib_beam.sid"
    path.write_text(str(welib_sid))
    with pytest.warns(SIDWarning, match="Oe's first-order terms hold centrifugal stiffening"):
        read = read_sid(path, "beam")
    assert np.allclose(read.frequencies_hz, ours.frequencies_hz, rtol=1e-6)
    signs = np.sign(np.einsum("ik,ik->k", read.modes_t[-1], ours.modes_t[-1]))
    a, b = read.invariants, ours.invariants
    assert a.mass == pytest.approx(b.mass, rel=1e-6)
    assert np.allclose(a.first_moment, b.first_moment, rtol=1e-6, atol=1e-6)
    assert np.allclose(a.inertia[1:, 1:], b.inertia[1:, 1:], rtol=1e-6)
    assert a.inertia[0, 0] == pytest.approx(a.mass, rel=1e-5)
    assert b.inertia[0, 0] == pytest.approx(STEEL.density * L * SECTION.polar_moment, rel=1e-9)
    assert np.allclose(read.modes_t * signs, ours.modes_t, atol=2e-5)
    assert np.allclose(read.modes_r * signs, ours.modes_r, atol=2e-5)
    assert np.allclose(a.translation_coupling * signs, b.translation_coupling, atol=1e-5)
    assert np.allclose(a.rotation_coupling * signs, b.rotation_coupling, atol=1e-5)
    assert not a.inertia_qq.any()
    G_ax = read.stiffening.inertial[0] * np.outer(signs, signs)
    assert np.abs(G_ax - ours.stiffening.inertial[0]).max() < 1e-5 * np.abs(G_ax).max()

    def q_terms_difference(read, ours):
        signs = np.sign(np.einsum("ik,ik->k", read.modes_t[-1], ours.modes_t[-1]))
        a, b = read.invariants, ours.invariants
        sym = lambda B: B + B.transpose(0, 2, 1)
        dJ = np.abs(sym(a.inertia_q) * signs[:, None, None] - sym(b.inertia_q)).max() \
            / np.abs(sym(b.inertia_q)).max()
        dCr = np.abs(a.rotation_coupling_q * np.outer(signs, signs)[:, None, :]
                     - b.rotation_coupling_q).max() / np.abs(b.rotation_coupling_q).max()
        return dJ, dCr

    coarse = q_terms_difference(read, ours)
    fine_sid, fine_ours = welib_and_ours(welib_sid_module, 40)
    with pytest.warns(SIDWarning):
        fine = q_terms_difference(sid_to_body(parse_sid(str(fine_sid)), "beam"), fine_ours)
    for c, f in zip(coarse, fine):
        assert 1e-3 < c < 1e-2
        assert 3.5 < c / f < 4.5


def test_welib_writes_what_flexfmu_writes(welib_sid_module):
    """The other direction: welib's SID terms of the beam, in flexfmu's orthonormal basis,
    against flexfmu's own for the terms both compute alike (to the eigen-solver's
    precision), so a welib user reading flexfmu's file sees the same numbers."""
    welib_sid, ours = welib_and_ours(welib_sid_module, 20)
    mine = body_to_sid(ours)
    c = np.array([welib_sid.frame[-1].phi.M0[:, k] @ ours.modes_t[-1][:, k]
                  / (ours.modes_t[-1][:, k] @ ours.modes_t[-1][:, k]) for k in range(4)])
    rel = lambda x, y: np.abs(x - y).max() / np.abs(y).max()
    assert rel(welib_sid.Me.M0 / np.outer(c, c), mine.blocks["Me"].M0) < 1e-9
    assert rel(welib_sid.Ke.M0 / np.outer(c, c), mine.blocks["Ke"].M0) < 1e-9
    assert rel(welib_sid.Ct.M0 / c[:, None], mine.blocks["Ct"].M0) < 1e-9
    assert rel(welib_sid.Cr.M0 / c[:, None], mine.blocks["Cr"].M0) < 1e-9
    assert rel(welib_sid.mdCM.M0, mine.blocks["mdCM"].M0) < 1e-12
    # the q-dependent ones: the same O(h^2) difference as above, under 1 %, in each block
    # that restates them (J, Gr, Oe from B; Cr, Ge from D)
    assert rel(welib_sid.Gr.M0 / np.repeat(c, 3), mine.blocks["Gr"].M0) < 1e-2
    assert rel(welib_sid.Ge.M0 / np.outer(c, np.repeat(c, 3)), mine.blocks["Ge"].M0) < 1e-2
    assert rel(welib_sid.Oe.M0 / c[:, None], mine.blocks["Oe"].M0) < 1e-2


def test_stiffening_cases_against_welibs_geometrical_stiffening(welib_sid_module):
    """The unit load cases of flexfmu.modal.stiffening against welib's own
    geometricalStiffening of the same cantilever, in flexfmu's mode basis: the acceleration
    along the beam (welib t_ax) and the centrifugal products about the two transverse axes
    (om_zz, om_yy), to the eigen-solver's precision; both take the axial forces of the
    d'Alembert loads with the beam held at its root, and the same element geometric
    stiffness."""
    from flexfmu.modal.stiffening import CASES
    welib_sid, ours = welib_and_ours(welib_sid_module, 20)
    c = np.array([welib_sid.frame[-1].phi.M0[:, k] @ ours.modes_t[-1][:, k]
                  / (ours.modes_t[-1][:, k] @ ours.modes_t[-1][:, k]) for k in range(4)])
    for key, case in (("t_ax", "a_x"), ("omzz", "omega_zz"), ("omyy", "omega_yy")):
        theirs = welib_sid.GKg[key] / np.outer(c, c)
        mine = ours.stiffening.inertial[CASES.index(case)]
        assert np.abs(theirs - mine).max() < 1e-9 * np.abs(mine).max(), key
