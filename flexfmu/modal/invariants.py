"""Inertia invariants of a reduced flexible body in the floating frame of reference.

Shabana, Dynamics of Multibody Systems (3rd ed.), ch. 5. Every invariant here is a
quadratic form of the FE mass matrix M, so the FE model's own (consistent or lumped)
mass is used without approximation. In body axes the FE DOF velocities are

    v = T v_O + R(q) omega + Phi q_dot,     R(q) = R0 + sum_k q_k R1_k,

with T the rigid translations, R0 the rigid rotations about the body origin, Phi the
modes, and R1_k the rotation field of mode k (translation DOFs e_i x phi_k, rotation DOFs
0). The kinetic energy v^T M v / 2 then holds these blocks:

    mass          m        = tr(T^T M T) / 3
    first moment  S0       = T^T M x                (x: node positions; m * centre of mass)
    inertia       J0       = R0^T M R0              (about the body origin)
    coupling      St       = T^T M Phi,  Sr = R0^T M Phi
    q-dependent   B_k      = R0^T M R1_k,  C_kl = R1_k^T M R1_l,  D_k = R1_k^T M Phi

so S(q) = S0 + St q and J(q) = J0 + sum_k q_k (B_k + B_k^T) + sum_kl q_k q_l C_kl.

The translation-rotation block is the exact integral of the velocity field over the
mass, -skew(S(q)) = A0 + sum_k q_k A_k with A0 = -skew(S0) and A_k = -skew(St e_k):
St = T^T M Phi is exactly the integral of the FE displacement field (the rigid
translations T are exact in the interpolation). T^T M R1_k would differ from it where
the elements interpolate translations from rotation DOFs (beams, shells), since R1 puts
nothing on those; with the exact block, gravity S(q) x g and the inertial coupling cancel
in free fall (the equivalence principle holds for the deformed body too).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..fe.model import FEModel


@dataclass(frozen=True)
class Invariants:
    """See the module docstring; m modes, SI units (kg, kg m, kg m^2)."""

    mass: float
    first_moment: np.ndarray        # S0 (3,)
    translation_rotation: np.ndarray  # A0 = -skew(S0) (3, 3)
    inertia: np.ndarray             # J0 (3, 3)
    translation_coupling: np.ndarray  # St (3, m)
    rotation_coupling: np.ndarray     # Sr (3, m)
    first_moment_q: np.ndarray      # A_k = -skew(St e_k) (m, 3, 3)
    inertia_q: np.ndarray           # B (m, 3, 3)
    inertia_qq: np.ndarray          # C (m, m, 3, 3)
    rotation_coupling_q: np.ndarray   # D (m, 3, m)

    @property
    def centre_of_mass(self) -> np.ndarray:
        return self.first_moment / self.mass

    def as_arrays(self, prefix: str) -> dict:
        return {prefix + f.name: np.asarray(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_arrays(cls, data, prefix: str) -> "Invariants":
        values = {f.name: data[prefix + f.name] for f in fields(cls)}
        values["mass"] = float(values["mass"])
        return cls(**values)


# Levi-Civita symbol: -skew(v)[i, j] = sum_l EPSILON[i, j, l] v[l]
EPSILON = np.zeros((3, 3, 3))
EPSILON[0, 1, 2] = EPSILON[1, 2, 0] = EPSILON[2, 0, 1] = 1.0
EPSILON[0, 2, 1] = EPSILON[2, 1, 0] = EPSILON[1, 0, 2] = -1.0


def minus_skew(vectors: np.ndarray) -> np.ndarray:
    """(k, 3, 3): -skew(v) for each column v of ``vectors`` (3, k)."""
    return np.einsum("ijl,lk->kij", EPSILON, vectors)


def translation_vectors(model: FEModel) -> np.ndarray:
    """T (n, 3): unit rigid translations."""
    T = np.zeros((model.n_dof, 3))
    t = model.dofs[:, 1] < 3
    T[t, model.dofs[t, 1]] = 1.0
    return T


def rotation_field(model: FEModel, displacement: np.ndarray) -> np.ndarray:
    """(n, 3, k) field of e_i x d at the translation DOFs, for nodal vectors d (N, 3, k)."""
    node, comp = model.dofs[:, 0], model.dofs[:, 1]
    t = comp < 3
    out = np.zeros((model.n_dof, 3, displacement.shape[2]))
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        moved = np.cross(e[None, :, None], displacement, axisa=1, axisb=1, axisc=1)
        out[t, i, :] = moved[node[t], comp[t], :]
    return out


def nodal_translations(model: FEModel, vectors: np.ndarray) -> np.ndarray:
    """(N, 3, k) translations of the nodes for DOF vectors (n, k); 0 where absent."""
    out = np.zeros((model.n_nodes, 3, vectors.shape[1]))
    t = model.dofs[:, 1] < 3
    out[model.dofs[t, 0], model.dofs[t, 1], :] = vectors[t]
    return out


def at_translations(model: FEModel, vectors: np.ndarray) -> np.ndarray:
    """(n, k) DOF vectors of nodal vectors (N, 3, k): their components at the translation
    DOFs, 0 at the rotations."""
    t = model.dofs[:, 1] < 3
    out = np.zeros((model.n_dof, vectors.shape[2]))
    out[t] = vectors[model.dofs[t, 0], model.dofs[t, 1]]
    return out


def rigid_rotations(model: FEModel) -> np.ndarray:
    """R0 (n, 3): the DOF vectors of unit rigid rotations about the body axes through the
    origin, e_i x x at the translations and e_i at the rotations."""
    R0 = rotation_field(model, model.coords[:, :, None])[:, :, 0]
    rot = model.dofs[:, 1] >= 3
    R0[rot, model.dofs[rot, 1] - 3] = 1.0
    return R0


def inertia_invariants(model: FEModel, modes: np.ndarray) -> Invariants:
    """Invariants of ``model`` with mode shapes ``modes`` (n, m), body origin at the FE origin."""
    M = model.mass
    m = modes.shape[1]
    T = translation_vectors(model)
    positions = at_translations(model, model.coords[:, :, None])[:, 0]
    R0 = rigid_rotations(model)
    R1 = rotation_field(model, nodal_translations(model, modes))   # (n, 3, m)
    MT, MR0, MPhi = M @ T, M @ R0, M @ modes
    MR1 = (M @ R1.reshape(model.n_dof, 3 * m)).reshape(model.n_dof, 3, m)
    first_moment, translation_coupling = MT.T @ positions, MT.T @ modes
    return Invariants(
        mass=float(np.trace(T.T @ MT) / 3.0),
        first_moment=first_moment,
        translation_rotation=minus_skew(first_moment[:, None])[0],
        inertia=R0.T @ MR0,
        translation_coupling=translation_coupling,
        rotation_coupling=MR0.T @ modes,
        first_moment_q=minus_skew(translation_coupling),
        inertia_q=np.einsum("ni,njk->kij", R0, MR1),
        inertia_qq=np.einsum("nik,njl->klij", R1, MR1),
        rotation_coupling_q=np.einsum("nik,nl->kil", R1, MPhi),
    )
