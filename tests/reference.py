"""Independent reference solutions used by the scene tests."""

import numpy as np
import scipy.sparse.linalg as spla

from flexfmu.fe import node_at


def beam_centre_step(t, F=-100.0, EI=1725.0, rhoA=7.7, L=2.0, n_max=301):
    """Scene B1: y(t) = sum_n odd 2F/(rho A L omega_n^2) (1 - cos omega_n t)."""
    y = np.zeros_like(t)
    for n in range(1, n_max + 1, 2):
        w = (n * np.pi / L) ** 2 * np.sqrt(EI / rhoA)
        y += 2 * F / (rhoA * L * w**2) * (1 - np.cos(w * t))
    return y


def beam_centre_harmonic(t, F0=100.0, w0=10.0, EI=1725.0, rhoA=7.7, L=2.0, n_max=301):
    """Scene B2: y(t) = sum 2F0/(rho A L)/(omega_n^2 - w^2) (sin w t - w/omega_n sin omega_n t)."""
    y = np.zeros_like(t)
    for n in range(1, n_max + 1, 2):
        w = (n * np.pi / L) ** 2 * np.sqrt(EI / rhoA)
        y += 2 * F0 / (rhoA * L) / (w**2 - w0**2) * (np.sin(w0 * t) - w0 / w * np.sin(w * t))
    return y


def plate_full_newmark(model, point_load, *, h=1e-4, t_end=0.1, every=10, g=-9.81):
    """uz at the plate centre from the full (unreduced) FE model under gravity g along Z
    and an optional centre load point_load(t) [N] along Z: average-acceleration Newmark
    on the sparse matrices, sampled every ``every`` steps."""
    free = model.free
    K, M = model.stiffness[free][:, free].tocsc(), model.mass[free][:, free].tocsc()
    uz = np.zeros(model.n_dof)
    uz[model.dof_table[:, 2]] = g
    gravity = (model.mass @ uz)[free]
    row = int(np.searchsorted(free, model.dof_table[node_at(model, [0.5, 0.5, 0.0]), 2]))

    def force(t):
        f = gravity.copy()
        if point_load is not None:
            f[row] += point_load(t)
        return f

    lu = spla.splu((K + 4 / h**2 * M).tocsc())
    u = np.zeros(free.size)
    v = np.zeros_like(u)
    a = spla.spsolve(M, force(0.0))
    out = [0.0]
    for k in range(1, int(round(t_end / h)) + 1):
        u_new = lu.solve(force(k * h) + M @ (4 / h**2 * u + 4 / h * v + a))
        a_new = 4 / h**2 * (u_new - u) - 4 / h * v - a
        v = v + h / 2 * (a + a_new)
        u, a = u_new, a_new
        if k % every == 0:
            out.append(u[row])
    return np.array(out)
