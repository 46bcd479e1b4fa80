"""Craig-Bampton reduction, orthonormalised for use in a floating frame.

Craig & Bampton, AIAA J. 6 (1968) 1313-1319: the basis is the static constraint modes of
the interface DOFs B, Psi_I = -K_II^-1 K_IB, plus the fixed-interface normal modes of the
interior. It is then orthonormalised by the reduced eigenproblem (as commercial codes do
before exporting a flexible body): the result is M-orthonormal with a diagonal stiffness,
spans the same space minus its rigid-body motions, and still reproduces exactly the static
response to loads on the interface nodes.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ..errors import InputError
from ..fe.model import FEModel
from .eigen import (Modes, check_mass_positive_definite, lowest_modes, normal_modes,
                    rayleigh_ritz, rigid_body_modes, dof_label)


def craig_bampton(model: FEModel, interface_nodes, n_modes: int | None = 10, *,
                  max_frequency_hz: float | None = None) -> Modes:
    """Orthonormalised Craig-Bampton modes of ``model`` under its supports.

    Parameters
    ----------
    interface_nodes : array of node indices whose free DOFs form the interface; empty
        gives the free-interface (normal) modes
    n_modes, max_frequency_hz : selection of the fixed-interface normal modes

    Returns
    -------
    Modes with nB + n_modes - r columns: every free interface DOF contributes one,
    r rigid-body modes are removed.
    """
    nodes = np.atleast_1d(np.asarray(interface_nodes, dtype=np.int64))
    if nodes.size == 0:
        return normal_modes(model, n_modes, max_frequency_hz=max_frequency_hz)
    if nodes.min() < 0 or nodes.max() >= model.n_nodes:
        raise InputError("interface node is not in the model", where=model.source,
                         field="interface", value=nodes.tolist())
    free = model.free
    is_boundary = np.zeros(model.n_dof, bool)
    is_boundary[model.dofs_of(nodes)] = True
    b = np.flatnonzero(is_boundary[free])
    i = np.flatnonzero(~is_boundary[free])
    K = model.stiffness[free][:, free].tocsr()
    M = model.mass[free][:, free].tocsr()
    check_mass_positive_definite(M, model.source, dof_label(model, free))
    Kii = K[i][:, i].tocsc()
    try:
        lu = spla.splu(Kii)
    except RuntimeError:
        raise InputError("the interface (with the supports) does not hold the body: the "
                         "stiffness of the interior is singular", where=model.source,
                         field="interface", value=model.node_ids[nodes].tolist()) from None
    constraint = np.zeros((K.shape[0], b.size))
    constraint[b, np.arange(b.size)] = 1.0
    constraint[i] = -lu.solve(K[i][:, b].toarray())
    _, fixed_modes = lowest_modes(Kii, M[i][:, i], np.zeros((i.size, 0)), n_modes,
                                  max_frequency_hz, model.source or model.name)
    basis = np.hstack([constraint, np.zeros((K.shape[0], fixed_modes.shape[1]))])
    basis[i, b.size:] = fixed_modes
    rigid = rigid_body_modes(model)
    omega2, shapes = rayleigh_ritz(K, M, basis, rigid)
    full = np.zeros((model.n_dof, omega2.size))
    full[free] = shapes
    return Modes(omega2=omega2, shapes=full, n_rigid=rigid.shape[1])
