"""Standard Input Data (SID) of a reduced flexible body: write and read.

SID (Wallrapp, "Standardization of flexible body modeling in multibody system codes",
Mech. Struct. Mach. 22, 1994; Schwertassek & Wallrapp, Dynamik flexibler
Mehrkoerpersysteme, 1999, sec. 6.6) describes a body by Taylor expansions in its modal
coordinates q of the terms of its equations of motion. The text format is the one
Simpack's FEMBS and welib's ``yams.sid`` write: ``part / new modal / refmod / new frame /
new node = k ... end node / end frame`` and the blocks ``mdCM J Ct Cr Me Gr Ge Oe ksigma Ke
De``, each with ``order nrow ncol nq nqn structure`` and entries ``m0( i, j) = v``,
``m1( i, j, k) = v`` (1-based). Values are written with 17 significant digits, so a
written body reads back bit for bit.

In the invariants of :mod:`.invariants` (B_k, C_kl, D_k, S0, St, Sr, J0), with
u_k the field of mode k and skew(a) b = a x b:

    mdCM = S0 + St q                    Ct = St^T              Cr = (Sr + sum_k q_k D_k)^T
    J    = J0 + sum_k q_k (B_k + B_k^T)  Me = I                 Ke = diag(omega^2), De = D
    Gr_j = 2 B_j + sum_k q_k 2 C_kj      (3 x 3 block j of 3 x 3m; welib: -2 C4_j, -2 C6_kj)
    Ge_j = 2 D_j^T                       (m x 3 block j of m x 3m)
    Oe_j = the six products xx yy zz xy yz xz of -B_j and, at order 1, of -C_jk

(Schwertassek & Wallrapp (6.403)-(6.407); welib's FEMBeam2SID and shapeIntegrals2SID use
the same signs). Gr carries C to first order, so J's second-order term survives the file;
a SID whose Gr is of order 0 (welib's FEM2SID, first-order SID theory) gives C = 0.

With the body's geometric stiffening (:mod:`.stiffening`), the first-order terms carry
it as SID does: Ct's order 1 the frame acceleration's G_a, Cr's order 1 adds the angular
acceleration's G_alpha to D, Oe's order 1 the centrifugal G_omega to its kinematic terms,
and phi's order 1 at an interface node is -G of a unit force there (the node's
foreshortening, u2 = phi1 q q / 2).

Reading, a flexfmu body is rebuilt from mdCM, J, Ct, Cr, Gr (order 1: C), Ge (D), Me, Ke
and De, and the nodes' origin, phi and psi; Gr is checked against J, and Cr less Ge's part
must be a symmetric stiffening. Modes that are not mass-orthonormal, or a Ke that is not
diagonal, are brought to the orthonormal basis of Ke v = omega^2 Me v. The stiffening terms
are read back as above (Oe's only beside a Gr of order 1, which tells its kinematic part).
Node orientations (AP) and reference stresses (ksigma) are not used.
"""

from __future__ import annotations

import hashlib
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from ..errors import InputError
from .invariants import Invariants, minus_skew
from .lumped import change_modal_basis
from .reduced_body import ReducedBody
from .stiffening import PAIRS, Stiffening    # PAIRS: Oe's columns xx yy zz xy yz xz
STRUCTURES = {1: "diagonal", 2: "symmetric", 3: "full"}
MAX_MODES = 1000
MAX_NODES = 1_000_000
# terms that restate each other (Gr and J, Ge and Cr, Ct and mdCM) must agree to this,
# relative to the larger of 1 and the term's size: files written with 6 decimals pass
AGREEMENT = 1e-5


class SIDWarning(UserWarning):
    """A SID term that flexfmu's bodies do not use was found and left out."""


@dataclass
class Taylor:
    """A Taylor expansion M(q) = M0 + sum_k q_k M1[:, :, k]; ``structure`` 1 diagonal,
    2 symmetric, 3 full (0, as some writers give it, is read as full)."""

    name: str
    M0: np.ndarray
    M1: np.ndarray | None = None
    structure: int = 3

    @property
    def order(self) -> int:
        return 0 if self.M1 is None else 1


@dataclass
class SIDNode:
    """A node: its number, origin (3,) [m], phi and psi (3, m) per unit q, and phi's
    first-order terms phi1 (3, m, m) or None: the node's foreshortening, u2 = phi1 q q / 2."""

    number: int
    origin: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    phi1: np.ndarray | None = None


@dataclass
class SID:
    """The blocks of a SID file, by name, and its nodes and mode names."""

    mass: float
    mode_names: list
    nodes: list
    blocks: dict = field(default_factory=dict)

    @property
    def n_modes(self) -> int:
        return len(self.mode_names)


def _number(x: float) -> str:
    return repr(float(x)) if x != 0 else "0.0"


def _write_taylor(lines: list, t: Taylor, nq: int) -> None:
    M0 = np.atleast_2d(t.M0)
    nrow, ncol = M0.shape
    lines += [t.name, f"    order        = {t.order}", f"    nrow         = {nrow}",
              f"    ncol         = {ncol}", f"    nq           = {nq if t.order else 0}",
              "    nqn          = 0", f"    structure    = {t.structure}"]
    for i in range(nrow):
        for j in range(ncol):
            if (t.structure == 2 and j > i) or (t.structure == 1 and j != i):
                continue
            lines.append(f"    m0( {i + 1}, {j + 1})    = {_number(M0[i, j])}")
    if t.order:
        for i in range(nrow):
            for j in range(ncol):
                for k in range(nq):
                    lines.append(f"    m1( {i + 1}, {j + 1}, {k + 1})    = "
                                 f"{_number(t.M1[i, j, k])}")
    lines.append(f"end {t.name}")


def body_to_sid(body: ReducedBody) -> SID:
    """The SID terms of a reduced body (see the module docstring)."""
    inv, m = body.invariants, body.n_modes
    B, C, D = inv.inertia_q, inv.inertia_qq, inv.rotation_coupling_q
    st = body.stiffening
    nodes = [SIDNode(int(n), body.coords[k], body.modes_t[k], body.modes_r[k])
             for k, n in enumerate(body.node_ids)]
    Ct1, Cr1 = np.zeros((m, 3, m)), D.transpose(2, 1, 0).copy()
    if st is not None:          # first-order stiffening: Ct, Cr, Oe and phi of order 1
        for a in range(3):
            Ct1[:, a, :] = st.inertial[a]
            Cr1[:, a, :] += st.inertial[3 + a]
        for k, node in enumerate(st.nodes):
            nodes[node].phi1 = -st.nodal[k]
    Gr0 = np.concatenate([2 * B[j] for j in range(m)], axis=1) if m else np.zeros((3, 0))
    Gr1 = np.zeros((3, 3 * m, m))
    Ge0 = np.zeros((m, 3 * m))
    Oe0, Oe1 = np.zeros((m, 6)), centrifugal_terms(C)
    for j in range(m):
        Ge0[:, 3 * j:3 * j + 3] = 2 * D[j].T
        for c, (a, b) in enumerate(PAIRS):
            Oe0[j, c] = -(B[j][a, b] + B[j][b, a]) / (2 if a == b else 1)
        for k in range(m):
            Gr1[:, 3 * j:3 * j + 3, k] = 2 * C[k, j]
    if st is not None:
        Oe1 += st.inertial[6:].transpose(1, 0, 2)
    blocks = [
        Taylor("mdCM", inv.first_moment[:, None], inv.translation_coupling[:, None, :]),
        Taylor("J", inv.inertia, (B + B.transpose(0, 2, 1)).transpose(1, 2, 0), structure=2),
        Taylor("Ct", inv.translation_coupling.T, Ct1 if st is not None else None),
        Taylor("Cr", inv.rotation_coupling.T, Cr1),
        Taylor("Me", np.eye(m), structure=2),
        Taylor("Gr", Gr0, Gr1),
        Taylor("Ge", Ge0),
        Taylor("Oe", Oe0, Oe1),
        Taylor("ksigma", np.zeros((m, 1))),
        Taylor("Ke", np.diag(body.stiffness), structure=2),
        Taylor("De", body.damping),
    ]
    names = [f"mode {k + 1}: {f:.9g} Hz" for k, f in enumerate(body.frequencies_hz)]
    return SID(inv.mass, names, nodes, {t.name: t for t in blocks})


def sid_text(sid: SID) -> str:
    """The SID file's text."""
    nq = sid.n_modes
    lines = ["part", "new modal", "refmod", f"    mass           = {_number(sid.mass)}",
             f"    nelastq        = {nq}"]
    lines += [f"    ielastq({k + 1}) = {name}" for k, name in enumerate(sid.mode_names)]
    lines += ["end refmod", "new frame"]
    for node in sid.nodes:
        lines += [f"new node = {node.number}", "rframe = body ref"]
        _write_taylor(lines, Taylor("origin", node.origin[:, None], node.phi[:, None, :]), nq)
        _write_taylor(lines, Taylor("phi", node.phi, node.phi1), nq)
        _write_taylor(lines, Taylor("psi", node.psi), nq)
        # node frame orientation, turned by the node's rotation: skew(psi_k) per mode
        _write_taylor(lines, Taylor("AP", np.eye(3), -minus_skew(node.psi).transpose(1, 2, 0)),
                      nq)
        lines.append("end node")
    lines.append("end frame")
    for t in sid.blocks.values():
        _write_taylor(lines, t, nq)
    lines += ["end modal", "end part", ""]
    return "\n".join(lines)


def write_sid(body: ReducedBody, path) -> Path:
    """Write ``body`` as a SID text file; a body on supports has no floating frame a
    receiver could join, and is refused."""
    if body.supported:
        raise InputError("a body on supports has no floating reference frame to export; "
                         "model its supports as joints to ground", field="supports")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(sid_text(body_to_sid(body)))
    return path


# --- reading ---------------------------------------------------------------------------

ASSIGNMENT = re.compile(r"^\s*([A-Za-z_][\w]*)\s*(?:\(([^)]*)\))?\s*=\s*(.*?)\s*$")


class _Lines:
    """The file's lines with their numbers, for errors that name them."""

    def __init__(self, text: str, path: str):
        self.items = [(n, line.strip()) for n, line in enumerate(text.splitlines(), start=1)
                      if line.strip() and not line.strip().startswith(("#", "!"))]
        self.pos, self.path = 0, path

    def error(self, reason: str, value=None, line: int | None = None) -> InputError:
        if line is None:
            line = self.items[min(self.pos, len(self.items) - 1)][0] if self.items else 0
        return InputError(reason, where=self.path, field=f"line {line}", value=value)

    def peek(self) -> str | None:
        return self.items[self.pos][1] if self.pos < len(self.items) else None

    def take(self) -> tuple[int, str]:
        if self.pos >= len(self.items):
            raise self.error("the file ends early", line=self.items[-1][0] if self.items else 0)
        self.pos += 1
        return self.items[self.pos - 1]

    def expect(self, word: str) -> None:
        n, line = self.take()
        if line.lower() != word:
            raise self.error(f"expected '{word}'", line, n)


def _value(lines: _Lines, n: int, text: str) -> float:
    try:
        v = float(text.replace("D", "e").replace("d", "e"))
    except ValueError:
        raise lines.error("not a number", text, n) from None
    if not np.isfinite(v):
        raise lines.error("must be finite", text, n)
    return v


def _integer(lines: _Lines, n: int, text: str, low: int, high: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise lines.error("not an integer", text, n) from None
    if not low <= v <= high:
        raise lines.error(f"must be in [{low}, {high}]", v, n)
    return v


def _read_taylor(lines: _Lines, name: str, nq: int) -> Taylor:
    """A Taylor block whose header line ``name`` is next."""
    head_n, head = lines.take()
    header = {}
    for key in ("order", "nrow", "ncol", "nq", "nqn", "structure"):
        n, line = lines.take()
        match = ASSIGNMENT.match(line)
        if not match or match.group(1).lower() != key:
            raise lines.error(f"{name}: expected '{key} = ...'", line, n)
        header[key] = _integer(lines, n, match.group(3), 0, 10 * MAX_NODES)
    order, nrow, ncol = header["order"], header["nrow"], header["ncol"]
    if order > 1:
        raise lines.error(f"{name}: Taylor order {order} is not supported (0 or 1)", order,
                          head_n)
    if order == 1 and header["nq"] != nq:
        raise lines.error(f"{name}: nq must equal nelastq = {nq}", header["nq"], head_n)
    if nrow * ncol * max(1, order * nq) > 100_000_000:
        raise lines.error(f"{name}: too large", [nrow, ncol], head_n)
    structure = header["structure"] if header["structure"] in STRUCTURES else 3
    if structure != 3 and nrow != ncol:
        raise lines.error(f"{name}: a {STRUCTURES[structure]} block must be square",
                          [nrow, ncol], head_n)
    M0 = np.zeros((nrow, ncol))
    M1 = np.zeros((nrow, ncol, nq)) if order == 1 else None
    while True:
        n, line = lines.take()
        if line.lower() == f"end {name.lower()}":
            break
        match = ASSIGNMENT.match(line)
        if not match or match.group(1).lower() not in ("m0", "m1") or match.group(2) is None:
            raise lines.error(f"{name}: expected 'm0( i, j) = value' or 'end {name}'", line, n)
        kind = match.group(1).lower()
        index = [s.strip() for s in match.group(2).split(",")]
        shape = (nrow, ncol) if kind == "m0" else (nrow, ncol, nq)
        if kind == "m1" and M1 is None:
            raise lines.error(f"{name}: m1 entry in a block of order 0", line, n)
        if len(index) != len(shape):
            raise lines.error(f"{name}: {kind} takes {len(shape)} indices", line, n)
        ijk = tuple(_integer(lines, n, s, 1, size) - 1 for s, size in zip(index, shape))
        (M0 if kind == "m0" else M1)[ijk] = _value(lines, n, match.group(3))
    if structure == 2:                  # the lower triangle is given: mirror it
        M0 = _mirrored(M0)
        if M1 is not None:
            M1 = np.stack([_mirrored(M1[:, :, k]) for k in range(nq)], axis=2)
    return Taylor(name, M0, M1, structure)


def _mirrored(M: np.ndarray) -> np.ndarray:
    return np.tril(M) + np.tril(M, -1).T


def _read_node(lines: _Lines, nq: int) -> SIDNode:
    n, line = lines.take()
    match = re.fullmatch(r"new\s+node\s*=\s*(\S+)", line, re.IGNORECASE)
    if not match:
        raise lines.error("expected 'new node = number'", line, n)
    number = _integer(lines, n, match.group(1), -2**31, 2**31 - 1)
    parts = {}
    while (line := lines.peek()) is not None and line.lower() != "end node":
        match = ASSIGNMENT.match(line)
        if match:                                   # rframe = ... and the like
            lines.take()
            continue
        parts[line.lower()] = _read_taylor(lines, line, nq)
    lines.expect("end node")
    for key, rows in (("origin", 1), ("phi", nq), ("psi", nq)):
        if key not in parts:
            raise lines.error(f"node {number} has no {key}", None, n)
        if parts[key].M0.shape != (3, rows):
            raise lines.error(f"node {number}: {key} must be 3 x {rows}",
                              list(parts[key].M0.shape), n)
    phi = parts["phi"]
    return SIDNode(number, parts["origin"].M0[:, 0], phi.M0, parts["psi"].M0, phi1=phi.M1)


def parse_sid(text: str, path: str = "") -> SID:
    """The terms of a SID text (see the module docstring); errors name the line."""
    lines = _Lines(text, path)
    lines.expect("part")
    lines.expect("new modal")
    lines.expect("refmod")
    mass, nq, names = None, None, {}
    while (line := lines.peek()) is not None and line.lower() != "end refmod":
        n, line = lines.take()
        match = ASSIGNMENT.match(line)
        if not match:
            raise lines.error("expected 'key = value' in refmod", line, n)
        key = match.group(1).lower()
        if key == "mass":
            mass = _value(lines, n, match.group(3))
            if mass <= 0:
                raise lines.error("refmod mass must be > 0", mass, n)
        elif key == "nelastq":
            nq = _integer(lines, n, match.group(3), 0, MAX_MODES)
        elif key == "ielastq" and match.group(2) is not None:
            names[_integer(lines, n, match.group(2), 1, MAX_MODES) - 1] = match.group(3)
    lines.expect("end refmod")
    if mass is None or nq is None:
        raise lines.error("refmod must give mass and nelastq")
    lines.expect("new frame")
    nodes = []
    while lines.peek() is not None and lines.peek().lower() != "end frame":
        nodes.append(_read_node(lines, nq))
        if len(nodes) > MAX_NODES:
            raise lines.error(f"more than {MAX_NODES} nodes")
    lines.expect("end frame")
    if not nodes:
        raise lines.error("the frame has no nodes")
    numbers = [node.number for node in nodes]
    if len(set(numbers)) != len(numbers):
        raise lines.error("node numbers repeat", sorted({k for k in numbers
                                                         if numbers.count(k) > 1})[:5])
    blocks = {}
    while (line := lines.peek()) is not None and line.lower() != "end modal":
        blocks[line] = _read_taylor(lines, line, nq)
    lines.expect("end modal")
    lines.expect("end part")
    return SID(mass, [names.get(k, f"mode {k + 1}") for k in range(nq)], nodes, blocks)


SHAPES = {"mdCM": lambda m: (3, 1), "J": lambda m: (3, 3), "Ct": lambda m: (m, 3),
          "Cr": lambda m: (m, 3), "Me": lambda m: (m, m), "Ke": lambda m: (m, m),
          "De": lambda m: (m, m), "Gr": lambda m: (3, 3 * m), "Ge": lambda m: (m, 3 * m),
          "Oe": lambda m: (m, 6), "ksigma": lambda m: (m, 1)}
REQUIRED = ("mdCM", "J", "Ct", "Cr", "Me", "Ke")


def sid_to_body(sid: SID, name: str, source: str = "", digest: str = "") -> ReducedBody:
    """A flexfmu reduced body from SID terms; errors name ``source`` and the block;
    ``digest`` identifies the file (the body's source hash)."""
    m = sid.n_modes
    def error(block, reason, value=None):
        return InputError(reason, where=source, field=block, value=value)
    blocks = {}
    for key, shape in SHAPES.items():
        t = sid.blocks.get(key)
        if t is None:
            if key in REQUIRED:
                raise error(key, "missing block")
            continue
        if t.M0.shape != shape(m):
            raise error(key, f"has {t.M0.shape[0]} x {t.M0.shape[1]} terms, expected "
                        f"{shape(m)[0]} x {shape(m)[1]} ({m} modes)")
        blocks[key] = t
    Me, Ke = blocks["Me"].M0, blocks["Ke"].M0
    De = blocks["De"].M0 if "De" in blocks else np.zeros((m, m))
    for key, matrix in (("Me", Me), ("Ke", Ke)):
        if np.abs(matrix - matrix.T).max(initial=0.0) > 1e-9 * np.abs(matrix).max(initial=0.0):
            raise error(key, "must be symmetric")
    St = blocks["Ct"].M0.T
    mdcm = blocks["mdCM"]
    def disagree(x, y):
        return np.abs(x - y).max(initial=0.0) > AGREEMENT * max(1.0, np.abs(y).max(initial=0.0))
    if mdcm.M1 is not None and disagree(mdcm.M1[:, 0, :], St):
        raise error("mdCM", "its first-order terms differ from Ct (both are the modal "
                    "first moments)")
    J = blocks["J"]
    Bsym = np.zeros((m, 3, 3)) if J.M1 is None else J.M1.transpose(2, 0, 1)
    Cr, Ge = blocks["Cr"], blocks.get("Ge")
    Cr1 = np.zeros((m, 3, m)) if Cr.M1 is None else Cr.M1
    if Ge is not None:          # Ge_j = 2 D_j^T: D from it, and Cr's rest is stiffening
        D = np.stack([Ge.M0[:, 3 * j:3 * j + 3].T / 2 for j in range(m)]) if m else \
            np.zeros((0, 3, 0))
    else:
        D = Cr1.transpose(2, 1, 0)
    G_alpha = (Cr1 - D.transpose(2, 1, 0)).transpose(1, 0, 2)        # (3, m, m)
    if disagree(G_alpha, G_alpha.transpose(0, 2, 1)):
        raise error("Ge", "does not match Cr's first-order terms: Cr less Ge's part "
                    "(Ge_j = 2 dCr/dq_j^T) must be a symmetric stiffening")
    B, C = Bsym / 2, np.zeros((m, m, 3, 3))     # J gives B + B^T; Gr gives B itself
    Gr = blocks.get("Gr")
    if Gr is not None:
        B = np.stack([Gr.M0[:, 3 * j:3 * j + 3] / 2 for j in range(m)]) if m else B
        if disagree(B + B.transpose(0, 2, 1), Bsym):
            raise error("Gr", "its order-0 terms do not match J's first-order terms "
                        "(Gr_j + Gr_j^T = 2 dJ/dq_j)")
        if Gr.M1 is not None:
            for j in range(m):
                C[:, j] = Gr.M1[:, 3 * j:3 * j + 3, :].transpose(2, 0, 1) / 2
    stiffening = _stiffening(sid, blocks, C, G_alpha, source)
    S0 = mdcm.M0[:, 0]
    inv = Invariants(
        mass=float(sid.mass), first_moment=S0, translation_rotation=minus_skew(S0[:, None])[0],
        inertia=J.M0, translation_coupling=St, rotation_coupling=Cr.M0.T,
        first_moment_q=minus_skew(St), inertia_q=B, inertia_qq=C,
        rotation_coupling_q=D)
    coords = np.array([node.origin for node in sid.nodes]).reshape(-1, 3)
    modes_t = np.array([node.phi for node in sid.nodes]).reshape(-1, 3, m)
    modes_r = np.array([node.psi for node in sid.nodes]).reshape(-1, 3, m)
    stiffness, damping = np.diag(Ke).copy(), De
    if not (np.array_equal(Me, np.eye(m)) and np.array_equal(Ke, np.diag(stiffness))):
        try:
            omega2, V = sla.eigh(Ke, Me)                  # V^T Me V = I, V^T Ke V = diag
        except (np.linalg.LinAlgError, ValueError):
            raise error("Me", "must be positive definite") from None
        if omega2.min(initial=0.0) < -1e-8 * max(1.0, omega2.max(initial=0.0)):
            raise error("Ke", "must be positive semi-definite", float(omega2.min()))
        stiffness, damping = np.maximum(omega2, 0.0), V.T @ De @ V
        inv = change_modal_basis(inv, V)
        modes_t, modes_r = modes_t @ V, modes_r @ V
        stiffening = stiffening.in_basis(V) if stiffening is not None else None
    elif np.any(stiffness < 0):
        raise error("Ke", "must be positive semi-definite", float(stiffness.min()))
    if np.linalg.eigvalsh(frame_and_modal_mass(inv))[0] <= 1e-12 * max(inv.mass, 1.0):
        raise error("Me", "the modes hold rigid-body motions: with the frame's they make the "
                    "body's mass matrix singular (give elastic modes only)")
    return ReducedBody(
        name=name, source_hash=digest, node_ids=np.array([node.number for node in sid.nodes]),
        coords=coords, interface_nodes=np.zeros(0, np.int64),
        frequencies_hz=np.sqrt(stiffness) / (2 * np.pi), stiffness=stiffness, damping=damping,
        modes_t=modes_t, modes_r=modes_r, has_rotation=np.ones(len(sid.nodes), bool),
        supported=False, invariants=inv, stress={}, stiffening=stiffening)


def _stiffening(sid: SID, blocks: dict, C: np.ndarray, G_alpha: np.ndarray,
                source: str) -> Stiffening | None:
    """The first-order stiffening terms of a SID, or None: Ct's order 1 (the frame's
    acceleration), Cr's beyond Ge's (its angular acceleration), Oe's beyond those of Gr's
    order 1 (the centrifugal products) and phi's order 1 (the nodes' unit forces, as their
    foreshortening). Oe's cannot be told from its kinematic part without Gr of order 1:
    they are then left out, with a warning."""
    m = sid.n_modes
    inertial = np.zeros((12, m, m))
    Ct = blocks["Ct"]
    if Ct.M1 is not None:
        inertial[:3] = Ct.M1.transpose(1, 0, 2)
    inertial[3:6] = G_alpha
    Oe, Gr = blocks.get("Oe"), blocks.get("Gr")
    if Oe is not None and Oe.M1 is not None:
        if Gr is not None and Gr.M1 is not None:
            inertial[6:] = (Oe.M1 - centrifugal_terms(C)).transpose(1, 0, 2)
        elif np.any(Oe.M1):
            warnings.warn(SIDWarning(f"{source}: Oe's first-order terms hold centrifugal "
                                     "stiffening and kinematic terms together, which only Gr "
                                     "of order 1 tells apart: its stiffening is left out"),
                          stacklevel=4)
    inertial = 0.5 * (inertial + inertial.transpose(0, 2, 1))
    with_phi1 = [k for k, node in enumerate(sid.nodes) if node.phi1 is not None]
    if not with_phi1 and not np.any(inertial):
        return None
    nodal = np.stack([-sid.nodes[k].phi1 for k in with_phi1]) if with_phi1 else \
        np.zeros((0, 3, m, m))
    return Stiffening(inertial, nodal, np.array(with_phi1, dtype=np.int64))


def centrifugal_terms(C: np.ndarray) -> np.ndarray:
    """(m, 6, m): Oe's kinematic first-order terms, the products xx yy zz xy yz xz of -C_jk."""
    m = C.shape[0]
    out = np.zeros((m, 6, m))
    for c, (a, b) in enumerate(PAIRS):
        out[:, c, :] = -(C[:, :, a, b] + C[:, :, b, a]) / (2 if a == b else 1)
    return out


def frame_and_modal_mass(inv: Invariants) -> np.ndarray:
    """The body's mass matrix at q = 0 for [frame translation, rotation, q] in body axes
    (orthonormal modes)."""
    m = inv.translation_coupling.shape[1]
    St, Sr = inv.translation_coupling, inv.rotation_coupling
    return np.block([[inv.mass * np.eye(3), inv.translation_rotation, St],
                     [inv.translation_rotation.T, inv.inertia, Sr],
                     [St.T, Sr.T, np.eye(m)]])


def read_sid(path, name: str | None = None) -> ReducedBody:
    """The reduced body of a SID text file (see :func:`sid_to_body`)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read SID file ({type(exc).__name__}: {exc})",
                         where=str(path)) from None
    return sid_to_body(parse_sid(text, str(path)), name or path.stem, str(path),
                       hashlib.sha256(text.encode()).hexdigest())
