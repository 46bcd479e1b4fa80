"""The positions of a run's bodies at its recorded instants: what figures, animations and
ParaView files draw."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..mbs.system import Configuration, System


@dataclass
class Motion:
    """Per system body its frame origin ``r`` (k, nb, 3) [m], rotation ``A`` (k, nb, 3, 3)
    (global = A body) and modal coordinates ``a`` (list of (k, m_b)), at ``t`` (k,) [s]."""

    t: np.ndarray
    r: np.ndarray
    A: np.ndarray
    a: list

    @classmethod
    def from_rows(cls, system: System, t: np.ndarray, rows: np.ndarray) -> "Motion":
        """From rows of the native kernel's positions: r (3), A (9), a (m) per body."""
        rows = np.asarray(rows, float).reshape(len(t), -1)
        nb = len(system.bodies)
        r, A, a, at = np.zeros((len(t), nb, 3)), np.zeros((len(t), nb, 3, 3)), [], 0
        for b, body in enumerate(system.bodies):
            r[:, b] = rows[:, at:at + 3]
            A[:, b] = rows[:, at + 3:at + 12].reshape(-1, 3, 3)
            a.append(rows[:, at + 12:at + 12 + body.n_modes].copy())
            at += 12 + body.n_modes
        return cls(np.asarray(t, float), r, A, a)

    @classmethod
    def from_configurations(cls, t, configurations: list[Configuration], system: System):
        nb = len(system.bodies)
        if not configurations:
            return cls(np.zeros(0), np.zeros((0, nb, 3)), np.zeros((0, nb, 3, 3)),
                       [np.zeros((0, body.n_modes)) for body in system.bodies])
        return cls(np.asarray(t, float), np.array([q.r for q in configurations]),
                   np.array([q.A for q in configurations]),
                   [np.array([q.a[b] for q in configurations]) for b in range(nb)])

    @classmethod
    def joined(cls, parts: list["Motion"], system: System) -> "Motion":
        if not parts:
            return cls.from_configurations([], [], system)
        return cls(np.concatenate([p.t for p in parts]), np.concatenate([p.r for p in parts]),
                   np.concatenate([p.A for p in parts]),
                   [np.concatenate([p.a[b] for p in parts]) for b in range(len(parts[0].a))])

    def at(self, samples) -> "Motion":
        """The motion at the given sample indices only."""
        return Motion(self.t[samples], self.r[samples], self.A[samples],
                      [a[samples] for a in self.a])

    def configuration(self, k: int) -> Configuration:
        """The positions at instant k."""
        return Configuration(self.r[k].copy(), self.A[k].copy(), [a[k].copy() for a in self.a])

    def node_positions(self, system: System, b: int, scale: float = 1.0,
                       nodes=slice(None)) -> np.ndarray:
        """(k, N, 3) [m]: global positions of flexible body b's FE nodes (or of ``nodes``),
        r + A (X + scale Phi a) (linear FFRF: Shabana, Dynamics of Multibody Systems, ch. 5);
        scale > 1 exaggerates the elastic part, 0 leaves the body undeformed."""
        reduced = system.bodies[b].reduced
        local = reduced.coords[nodes][None] + scale * np.einsum(
            "njm,km->knj", reduced.modes_t[nodes], self.a[b])
        return self.r[:, b, None, :] + np.einsum("kij,knj->kni", self.A[:, b], local)

    def rigid_frames(self, plant, scale: float = 1.0) -> dict:
        """Scene rigid body name -> (positions (k, 3) [m], axes (k, 3, 3), columns the body's
        axes in global coordinates): the system's rigid bodies, and those lumped into a
        flexible body, at their node (its translation and small rotation, Phi and Psi; the
        elastic part times ``scale``)."""
        system = plant.system
        frames = {body.name: (self.r[:, b], self.A[:, b]) for b, body in enumerate(system.bodies)
                  if body.reduced is None}
        names = [body.name for body in system.bodies]
        for lump in plant.lumps:
            b = names.index(lump.flexible)
            reduced = system.bodies[b].reduced
            x = self.node_positions(system, b, scale, nodes=[lump.node])[:, 0]
            theta = scale * self.a[b] @ reduced.modes_r[lump.node].T          # (k, 3)
            small = np.eye(3) + np.cross(np.eye(3)[None], theta[:, None, :])  # I + skew(theta)
            frames[lump.rigid] = (x, np.einsum("kij,kjl->kil", self.A[:, b], small))
        return frames
