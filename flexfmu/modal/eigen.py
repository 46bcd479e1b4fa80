"""Generalized symmetric eigenproblem K phi = omega^2 M phi with rigid-body deflation.

Rigid-body modes are known exactly (rigid translations and rotations of the nodes), so
they are removed by M-orthogonal projection instead of being guessed from near-zero
eigenvalues: that stays right for imported matrices whose rigid modes carry round-off.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..errors import InputError, SolverError
from ..fe.model import DOF_NAMES, FEModel

DENSE_LIMIT = 1500          # free DOFs up to which LAPACK on dense matrices is used
MECHANISM_TOL = 1e-12       # eigenvalue / typical diag(K)/diag(M) below this: zero-energy
RIGID_TOL = 1e-8            # |K R| / |K| below this: a rigid motion is strain-free


def rigid_body_vectors(model: FEModel, about=None) -> np.ndarray:
    """Rigid translations and small rotations about ``about`` (default: centroid).

    Returns
    -------
    ndarray, shape (n, 6): columns are unit translations along x, y, z and unit rotations
    about x, y, z (translation DOFs move by e_i x (p - about), rotation DOFs by e_i).
    """
    p = model.coords - (model.coords.mean(axis=0) if about is None else np.asarray(about))
    node, comp = model.dofs[:, 0], model.dofs[:, 1]
    R = np.zeros((model.n_dof, 6))
    trans = comp < 3
    R[trans, comp[trans]] = 1.0
    eye = np.eye(3)
    for i in range(3):
        moved = np.cross(eye[i], p)                      # (N, 3)
        R[trans, 3 + i] = moved[node[trans], comp[trans]]
        R[~trans, 3 + i] = eye[i][comp[~trans] - 3]
    return R


def rigid_body_modes(model: FEModel) -> np.ndarray:
    """Orthonormal basis (n_free, r) of the rigid-body modes on the free DOFs.

    A rigid motion counts only where the stiffness leaves it strain-free: K_ff R c = 0.
    That one test covers supports, DOFs an export left out (which act as fixed) and
    nodes without rotational DOFs, without trusting a support mask.
    """
    free = model.free
    R = rigid_body_vectors(model)[free]
    scale = max(float(np.ptp(model.coords, axis=0).max()), 1e-12)
    R[:, 3:] /= scale                                     # balance rotations and translations
    u, s, _ = np.linalg.svd(R, full_matrices=False)
    Q = u[:, s > 1e-9 * s.max()] if s.size and s.max() > 0 else u[:, :0]
    K = model.stiffness[free][:, free]
    norm = float(abs(K).sum(axis=1).max()) if K.nnz else 0.0
    if Q.shape[1] == 0 or norm == 0.0:
        return Q
    # right singular vectors of K Q (r x r) from its small Gram matrix
    s2, vecs = np.linalg.eigh((K @ Q).T @ (K @ Q))
    return Q @ vecs[:, np.sqrt(np.maximum(s2, 0.0)) <= RIGID_TOL * norm]


@dataclass(frozen=True)
class Modes:
    """Elastic normal modes of an FE model under its supports.

    Attributes
    ----------
    omega2 : ndarray, shape (m,) [rad^2/s^2]  eigenvalues, ascending
    shapes : ndarray, shape (n, m)  M-orthonormal, zero on fixed DOFs
    n_rigid : number of rigid-body modes removed
    """

    omega2: np.ndarray
    shapes: np.ndarray
    n_rigid: int

    @property
    def frequencies_hz(self) -> np.ndarray:
        return np.sqrt(np.maximum(self.omega2, 0.0)) / (2.0 * np.pi)


def _stiffness_scale(K, M) -> float:
    dk, dm = K.diagonal(), M.diagonal()
    ok = (dm > 0) & (dk > 0)
    return float(np.median(dk[ok] / dm[ok])) if ok.any() else 1.0


def check_mass_positive_definite(M: sp.spmatrix, where: str, labels) -> None:
    """Raise if M (free DOFs) has a negative pivot in a symmetric LDL^T (Sylvester)."""
    massive = np.flatnonzero(abs(M).sum(axis=1).A1 > 0)
    Mm = M[massive][:, massive].tocsc()
    try:
        lu = spla.splu(Mm, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:
        raise InputError("mass matrix is singular on DOFs that carry mass", where=where,
                         field="mass", value=int(Mm.shape[0])) from None
    d = lu.U.diagonal()
    if np.any(d <= 0):
        row = massive[lu.perm_c[int(np.argmin(d))]]
        raise InputError("mass matrix is not positive definite (negative pivot)", where=where,
                         field=f"mass at {labels(row)}", value=float(d.min()))


def dof_label(model: FEModel, free: np.ndarray):
    def label(i):
        node, comp = model.dofs[free[i]]
        return f"node {model.node_ids[node]} {DOF_NAMES[comp]}"
    return label


def _solve(K, M, k: int, scale: float, where: str):
    """k lowest eigenpairs of (K, M) on the given (free) matrices."""
    n = K.shape[0]
    k = min(k, n)
    if n <= DENSE_LIMIT:
        try:
            w, v = sla.eigh(K.toarray(), M.toarray(), subset_by_index=[0, k - 1])
            return w, v
        except np.linalg.LinAlgError:
            pass                       # singular mass (massless DOFs): the sparse path copes
    sigma = -1e-10 * scale
    try:
        w, v = spla.eigsh(K.tocsc(), k=min(k, n - 1), M=M.tocsc(), sigma=sigma, which="LM")
    except (RuntimeError, spla.ArpackNoConvergence) as exc:
        raise SolverError(f"{where}: eigenvalue solver failed ({exc})") from None
    order = np.argsort(w)
    return w[order], v[:, order]


def normal_modes(model: FEModel, n_modes: int | None = 10, *,
                 max_frequency_hz: float | None = None) -> Modes:
    """Lowest elastic modes of ``model`` under its supports, rigid-body modes removed.

    Give ``n_modes``, ``max_frequency_hz``, or both (the stricter wins).
    """
    free = model.free
    K = model.stiffness[free][:, free]
    M = model.mass[free][:, free]
    check_mass_positive_definite(M, model.source, dof_label(model, free))
    rigid = rigid_body_modes(model)
    omega2, shapes = lowest_modes(K, M, rigid, n_modes, max_frequency_hz,
                                  model.source or model.name)
    full = np.zeros((model.n_dof, omega2.size))
    full[free] = shapes
    return Modes(omega2=omega2, shapes=full, n_rigid=rigid.shape[1])


def lowest_modes(K, M, rigid, n_modes, max_frequency_hz, where: str):
    """Lowest elastic eigenpairs of (K, M), with the rigid subspace ``rigid`` (n, r) removed.

    Returns omega^2 (m,) ascending and M-orthonormal shapes (n, m).
    """
    if n_modes is None and max_frequency_hz is None:
        raise InputError("give a mode count or a frequency cut-off", where=where,
                         field="modes", value=None)
    if n_modes is not None and (isinstance(n_modes, bool) or int(n_modes) != n_modes or n_modes < 1):
        raise InputError("mode count must be a whole number >= 1", where=where,
                         field="count", value=n_modes)
    r = rigid.shape[1]
    if n_modes is not None and n_modes > K.shape[0] - r:
        raise InputError(f"more modes than the {K.shape[0] - r} elastic degrees of freedom "
                         "there are to find them in (of the interior, where the body is held at "
                         "an interface): refine the mesh or ask for fewer",
                         where=where, field="count", value=n_modes)
    if K.shape[0] - r == 0:
        return np.zeros(0), np.zeros((K.shape[0], 0))
    scale = _stiffness_scale(K, M)
    cutoff = None if max_frequency_hz is None else (2 * np.pi * max_frequency_hz) ** 2
    want = n_modes if n_modes is not None else 10
    while True:
        w, v = _solve(K, M, r + want, scale, where)
        omega2, shapes = rayleigh_ritz(K, M, v, rigid)
        # with a count the first solve already holds the lowest n_modes; with a
        # cut-off only, widen the search until it passes the cut-off or runs out
        exhausted = v.shape[1] >= K.shape[0] - 1
        if n_modes is not None or exhausted or omega2[-1] > cutoff:
            break
        want *= 2
    keep = np.ones(omega2.size, bool)
    if cutoff is not None:
        keep &= omega2 <= cutoff
    if n_modes is not None:
        keep &= np.arange(omega2.size) < n_modes
    omega2, shapes = omega2[keep], shapes[:, keep]
    if omega2.size and omega2[0] < -MECHANISM_TOL * scale:
        raise InputError("negative eigenvalue: stiffness or mass is indefinite",
                         where=where, field="omega^2", value=float(omega2[0]))
    if omega2.size and omega2[0] < MECHANISM_TOL * scale:
        raise InputError("zero-energy mode that is not a rigid-body motion: the model has a "
                         "mechanism (unconnected node, missing stiffness, or a support missing), "
                         "or its stiffness is too ill-conditioned for double precision to "
                         "resolve the lowest mode (a beam's condition number grows as the "
                         "fourth power of its element count)",
                         where=where, field="omega^2", value=float(omega2[0]))
    return omega2, shapes


def rayleigh_ritz(K, M, v, rigid):
    """Eigenpairs of (K, M) in span(v) with the rigid-body subspace removed.

    Used on eigenvectors (to strip rigid modes exactly) and on a Craig-Bampton basis (its
    orthonormalisation). Returns omega^2 (m,) ascending and M-orthonormal shapes (n, m),
    m = rank of v minus the rigid modes it contains.
    """
    # unit M-norm columns first, so that what the rigid projection leaves of a rigid
    # eigenvector is round-off and falls below the rank threshold
    v = v / np.sqrt(np.einsum("ij,ij->j", v, M @ v))[None, :]
    if rigid.shape[1]:
        Mr = M @ rigid
        v = v - rigid @ np.linalg.solve(rigid.T @ Mr, Mr.T @ v)
    gram = v.T @ (M @ v)
    s, q = np.linalg.eigh(0.5 * (gram + gram.T))
    keep = s > 1e-10 * s.max()
    basis = v @ (q[:, keep] / np.sqrt(s[keep]))           # M-orthonormal
    kr = basis.T @ (K @ basis)
    w, x = np.linalg.eigh(0.5 * (kr + kr.T))
    return w, basis @ x
