"""A rigid body lumped into a reduced flexible body at one node.

A rigid body welded to node k with its centre of mass on the node moves with the node:
its translation is the node's, r + A (x_k + Phi_k q), and its angular velocity
omega + Psi_k q_dot (body axes). As a point mass m_p with inertia J_p on node k's DOFs it
adds quadratic forms to the body's kinetic energy (Shabana, Dynamics of Multibody Systems,
3rd ed., ch. 5), so its invariants add to the body's, and the modal mass becomes
I + Phi_k^T m_p Phi_k + Psi_k^T J_p Psi_k. The modes are then re-orthonormalised in the
same span: V solves the reduced eigenproblem diag(omega^2) V = (I + P) V Lambda, and every
modal quantity is written in the coordinates q = V q'. The span, and with it the kinematics,
is unchanged.

Its d'Alembert force joins the body's load cases at the node (see :mod:`.stiffening`). With
stiffening the mass moves with the node to second order instead, foreshortening included
(:class:`NodeMass`): the virtual work of its inertia and weight on the foreshortening is
then its stiffening, so it adds no load cases. Against the same rigid body held by a weld
constraint, the one difference is that the lumped inertia J_p keeps its body-axes
orientation instead of turning with the node's elastic rotation: a term of order
|Psi_k q| |J_p| in the energy.
"""

from __future__ import annotations

import dataclasses
import hashlib
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..fe.model import FEModel
from .invariants import Invariants, inertia_invariants
from .reduced_body import NodeMass, ReducedBody


def point_invariants(coords: np.ndarray, modes: np.ndarray, mass: float,
                     inertia: np.ndarray) -> Invariants:
    """Invariants of a point mass [kg] with inertia (3, 3) [kg m^2] at ``coords`` (3,) [m],
    the node moving with ``modes`` (6, m) (translations, then rotations)."""
    nodal_mass = np.zeros((6, 6))
    nodal_mass[:3, :3] = mass * np.eye(3)
    nodal_mass[3:, 3:] = inertia
    node = FEModel(node_ids=np.array([0]), coords=np.asarray(coords, float)[None, :],
                   dofs=np.column_stack([np.zeros(6, int), np.arange(6)]),
                   stiffness=sp.csr_matrix((6, 6)), mass=sp.csr_matrix(nodal_mass),
                   fixed=np.zeros(6, bool), name="point mass")
    return inertia_invariants(node, modes)


def add_invariants(a: Invariants, b: Invariants) -> Invariants:
    """Invariants of the union of two mass distributions (each is linear in the mass)."""
    return Invariants(**{f.name: getattr(a, f.name) + getattr(b, f.name)
                         for f in dataclasses.fields(Invariants)})


def change_modal_basis(inv: Invariants, V: np.ndarray) -> Invariants:
    """Invariants in the modal coordinates q' with q = V q'."""
    return dataclasses.replace(
        inv,
        translation_coupling=inv.translation_coupling @ V,
        rotation_coupling=inv.rotation_coupling @ V,
        first_moment_q=np.einsum("jk,jab->kab", V, inv.first_moment_q),
        inertia_q=np.einsum("jk,jab->kab", V, inv.inertia_q),
        inertia_qq=np.einsum("ik,jl,ijab->klab", V, V, inv.inertia_qq),
        rotation_coupling_q=np.einsum("jk,jal,lm->kam", V, inv.rotation_coupling_q, V))


def lump_point_mass(body: ReducedBody, node: int, mass: float, inertia: np.ndarray, *,
                    stiffening: bool = False) -> ReducedBody:
    """``body`` with a point mass [kg] and inertia (3, 3) [kg m^2, body axes] on node index
    ``node``, in re-orthonormalised modal coordinates. Where the body has stiffening terms at
    the node, the mass adds its load cases to them; with ``stiffening`` it moves with the
    node's foreshortening instead (a :class:`NodeMass` of the body)."""
    inertia = np.asarray(inertia, float)
    phi, psi = body.modes_t[node], body.modes_r[node]           # (3, m)
    modal_mass = np.eye(body.n_modes) + mass * phi.T @ phi + psi.T @ inertia @ psi
    omega2, V = sla.eigh(np.diag(body.stiffness), modal_mass)   # V^T (I + P) V = I
    omega2 = np.maximum(omega2, 0.0)
    point = point_invariants(body.coords[node], np.vstack([phi, psi]), mass, inertia)
    terms = body.stiffening
    H = terms.node_terms(node) if terms is not None else None
    if stiffening and terms is not None and H is None:
        warnings.warn(f"{body.name}: the {mass:g} kg lumped at node {body.node_ids[node]} "
                      "adds no geometric stiffening: only interface nodes carry it",
                      stacklevel=2)
    node_masses = body.node_masses
    if stiffening and H is not None:
        node_masses += (NodeMass(mass, body.coords[node], phi, H),)
    elif H is not None:         # the mass stresses the body (what the stiffening reads)
        terms = terms.with_point_mass(H, body.coords[node], mass)
    inv = add_invariants(body.invariants, point)
    stiffening_terms = terms.in_basis(V) if terms is not None else None
    digest = hashlib.sha256(f"{body.source_hash} lumped {node} {mass!r} {len(node_masses)} "
                            .encode()
                            + np.ascontiguousarray(inertia).tobytes()).hexdigest()
    return dataclasses.replace(
        body, source_hash=digest, frequencies_hz=np.sqrt(omega2) / (2 * np.pi), stiffness=omega2,
        damping=V.T @ body.damping @ V, modes_t=body.modes_t @ V, modes_r=body.modes_r @ V,
        invariants=change_modal_basis(inv, V),
        stress={k: (v if k.endswith("_centres") else v @ V) for k, v in body.stress.items()},
        stiffening=stiffening_terms,
        node_masses=tuple(dataclasses.replace(nm, phi=nm.phi @ V,
                                              H=np.einsum("jk,ajl,lm->akm", V, nm.H, V))
                          for nm in node_masses))
