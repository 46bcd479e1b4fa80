/* The equations of the multibody system (flexfmu/mbs): body mass matrices and forces of
 * the floating frame of reference, marker kinematics, joint constraints, loads, signals.
 * Each function mirrors its Python reference, named in its comment. */
#include <math.h>
#include <string.h>

#include "dot.h"
#include "kernel.h"

/* Positions of body b in q: r (3), A (9), a (m). */
static const double *body_q(const fx_plant *p, const double *q, int b)
{
    return q + 12 * b + p->bodies[b].mode_offset;
}

const double *fx_body_modes(const fx_plant *p, const double *q, int b)
{
    return body_q(p, q, b) + 12;
}

/* System.retract: r + dr, A exp(dtheta), a + da (grounded bodies: a only). */
void fx_retract(const fx_plant *p, const double *q, const double *dq, double *out)
{
    for (int b = 0; b < p->n_bodies; ++b) {
        const fx_body *body = &p->bodies[b];
        const double *qb = body_q(p, q, b), *d = dq + body->offset;
        double *ob = out + (qb - q);
        int m = body->n_modes, o = body->grounded ? 0 : 6;
        if (ob != qb) memcpy(ob, qb, 12 * sizeof(double));
        if (!body->grounded) {
            double R[9];
            for (int k = 0; k < 3; ++k) ob[k] = qb[k] + d[k];
            fx_expm_so3(d + 3, R);
            fx_mat3_mul(qb + 3, R, ob + 3);
        }
        for (int k = 0; k < m; ++k) ob[12 + k] = qb[12 + k] + d[o + k];
    }
}

/* The marker point in body axes: its point, plus Phi a on a node (linear FFRF). */
static void marker_point(const fx_marker *mk, int m, const double *a, double *u)
{
    for (int i = 0; i < 3; ++i) {
        u[i] = mk->point[i];
        if (mk->on_node)
            for (int l = 0; l < m; ++l) u[i] += mk->phi[i * m + l] * a[l];
    }
}

/* r + A u, or A u on a grounded body (frame at the origin). */
static void to_global(const fx_body *body, const double *qb, const double *u, double *out)
{
    const double *A = qb + 3;
    for (int i = 0; i < 3; ++i)
        out[i] = (body->grounded ? 0.0 : qb[i]) + A[i * 3] * u[0] + A[i * 3 + 1] * u[1] +
                 A[i * 3 + 2] * u[2];
}

/* MarkerKinematics.position: the global position alone. */
void fx_marker_position(const fx_plant *p, const double *q, int k, double *out)
{
    const fx_marker *mk = &p->markers[k];
    if (mk->body < 0) {
        memcpy(out, mk->point, 3 * sizeof(double));
        return;
    }
    const fx_body *body = &p->bodies[mk->body];
    const double *qb = body_q(p, q, mk->body);
    double u[3];
    marker_point(mk, body->n_modes, qb + 12, u);
    to_global(body, qb, u, out);
}

/* out = A skew(c), row by row: the rows of A crossed with c. */
static void times_skew(const double *A, const double *c, double *out)
{
    for (int i = 0; i < 3; ++i) fx_cross(A + 3 * i, c, out + 3 * i);
}

/* MarkerKinematics.state: position, axes and their Jacobians for the body's velocities
 * (of the axes, those its joints use). A marker always writes the same entries of its
 * Jacobians (set by its body, whether it is on a node and its joints); the others keep the
 * zeros they were allocated with. */
void fx_evaluate_marker(fx_instance *in, const double *q, int k)
{
    const fx_plant *p = in->plant;
    in->markers_at_eval = 0; /* accept() says when they are those of the new state's q_eval */
    const fx_marker *mk = &p->markers[k];
    fx_marker_state *s = &in->ms[k];
    if (mk->body < 0) { /* ground: constant */
        memcpy(s->p, mk->point, sizeof s->p);
        memcpy(s->C, mk->frame, sizeof s->C);
        return;
    }
    const fx_body *body = &p->bodies[mk->body];
    const double *qb = body_q(p, q, mk->body), *A = qb + 3, *a = qb + 12;
    int nb = body->n_dof, m = body->n_modes, o = body->grounded ? 0 : 6;
    double u[3], Cb[9];
    marker_point(mk, m, a, u);
    memcpy(Cb, mk->frame, sizeof Cb);
    if (mk->on_node) {
        double rot[3] = {0, 0, 0}, S[9], SC[9];
        for (int i = 0; i < 3; ++i)
            for (int l = 0; l < m; ++l) rot[i] += mk->psi[i * m + l] * a[l];
        fx_skew(rot, S);
        fx_mat3_mul(S, mk->frame, SC);
        for (int e = 0; e < 9; ++e) Cb[e] += SC[e];
        for (int i = 0; i < 3; ++i)
            for (int l = 0; l < m; ++l) {
                double jp = 0, jr = 0;
                for (int j = 0; j < 3; ++j) {
                    jp += A[i * 3 + j] * mk->phi[j * m + l];
                    jr += A[i * 3 + j] * mk->psi[j * m + l];
                }
                s->Jp[i * nb + o + l] = jp;
                s->Jr[i * nb + o + l] = jr;
            }
        for (int c = 0; c < 3; ++c) {
            if (!(mk->frame_columns >> c & 1)) continue;
            for (int i = 0; i < 3; ++i) {
                double *out = s->Ju + (c * 3 + i) * nb + o;
                const double *f0 = mk->frame_rates + (c * 3) * m, *f1 = f0 + m, *f2 = f1 + m;
                double a0 = A[i * 3], a1 = A[i * 3 + 1], a2 = A[i * 3 + 2];
                for (int l = 0; l < m; ++l) out[l] = a0 * f0[l] + a1 * f1[l] + a2 * f2[l];
            }
        }
    }
    if (!body->grounded) {
        double AS[9];
        times_skew(A, u, AS);
        for (int i = 0; i < 3; ++i) {
            s->Jp[i * nb + i] = 1.0;
            for (int j = 0; j < 3; ++j) {
                s->Jp[i * nb + 3 + j] = -AS[i * 3 + j];
                s->Jr[i * nb + 3 + j] = A[i * 3 + j];
            }
        }
        for (int c = 0; c < 3; ++c) {
            if (!(mk->frame_columns >> c & 1)) continue;
            double col[3] = {Cb[c], Cb[3 + c], Cb[6 + c]};
            times_skew(A, col, AS);
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) s->Ju[(c * 3 + i) * nb + 3 + j] = -AS[i * 3 + j];
        }
    }
    to_global(body, qb, u, s->p);
    fx_mat3_mul(A, Cb, s->C);
}

/* System.marker_states: the dynamic markers (used by joints and loads), or all. */
void fx_marker_states(fx_instance *in, const double *q, int dynamic_only)
{
    for (int k = 0; k < in->plant->n_markers; ++k)
        if (!dynamic_only || in->plant->markers[k].dynamic) fx_evaluate_marker(in, q, k);
}

/* --- signals (flexfmu/mbs/signals.py) -------------------------------------------------- */

double fx_signal_value(const fx_plant *p, int k, double t, const double *inputs)
{
    const fx_signal *s = &p->signals[k];
    const double *d = s->data;
    switch (s->kind) {
    case FX_CONSTANT:
        return d[0];
    case FX_STEP:
        return t >= d[1] ? d[0] : 0.0;
    case FX_SINE:
        return d[3] + d[0] * sin(d[1] * t + d[2]);
    case FX_INPUT:
        return inputs[s->index];
    case FX_SPINUP: { /* signals.SpinUp */
        double w = d[0], T = d[1];
        if (t <= 0.0) return 0.0;
        if (t >= T) return w * (t - T / 2);
        return w / T *
               (t * t / 2 + (T / (2 * FX_PI)) * (T / (2 * FX_PI)) * (cos(2 * FX_PI * t / T) - 1));
    }
    case FX_TABLE: { /* np.interp: held beyond the ends */
        const double *times = d, *values = d + s->count;
        int n = s->count;
        if (t <= times[0]) return values[0];
        if (t >= times[n - 1]) return values[n - 1];
        int lo = 0, hi = n - 1;
        while (hi - lo > 1) {
            int mid = (lo + hi) / 2;
            if (times[mid] <= t)
                lo = mid;
            else
                hi = mid;
        }
        double slope = (values[lo + 1] - values[lo]) / (times[lo + 1] - times[lo]);
        return slope * (t - times[lo]) + values[lo];
    }
    }
    return 0.0;
}

double fx_signal_curvature(const fx_plant *p, int k, double t)
{
    const fx_signal *s = &p->signals[k];
    const double *d = s->data;
    if (s->kind == FX_SINE) return -d[0] * d[1] * d[1] * sin(d[1] * t + d[2]);
    if (s->kind == FX_SPINUP && t > 0.0 && t < d[1])
        return d[0] / d[1] * (1 - cos(2 * FX_PI * t / d[1]));
    return 0.0;
}

/* --- bodies (flexfmu/mbs/body.py) -------------------------------------------------------- */

/* out[e] += sum_k c_k X_k[e] (e < len) over the tables X_k = X + k len, k < count: the mode
 * sums of the invariants (a @ X_flat in BodyModel). Four tables a pass, so that out is
 * loaded and stored once for four (a last pass short of tables adds zero times the
 * first); the additions in the order of k. */
static void add_mode_sum(double *out, const double *X, const double *c, int count, int len)
{
    for (int k = 0; k < count; k += 4) {
        int tables = count - k < 4 ? count - k : 4;
        const double *X0 = X + (size_t)k * len, *X1 = tables > 1 ? X0 + len : X0;
        const double *X2 = tables > 2 ? X0 + 2 * (size_t)len : X0;
        const double *X3 = tables > 3 ? X0 + 3 * (size_t)len : X0;
        double c0 = c[k], c1 = tables > 1 ? c[k + 1] : 0.0, c2 = tables > 2 ? c[k + 2] : 0.0;
        double c3 = tables > 3 ? c[k + 3] : 0.0;
        for (int e = 0; e < len; ++e)
            out[e] = out[e] + c0 * X0[e] + c1 * X1[e] + c2 * X2[e] + c3 * X3[e];
    }
}

/* BodyModel.blocks: Mvw (3, 3), J (3, 3), Mwa (3, m), dJ (m, 9) at modal coordinates a. */
static void body_blocks(const fx_body *B, const double *a, double *Mvw, double *J, double *Mwa,
                        double *dJ)
{
    int m = B->n_modes;
    memcpy(Mvw, B->A0, 9 * sizeof(double));
    memcpy(J, B->J0, 9 * sizeof(double));
    memcpy(Mwa, B->Sr, (size_t)3 * m * sizeof(double));
    double *packed = dJ + 12 * m; /* dJ = B + sum_k a_k C_k, symmetric: six entries each */
    memcpy(packed, B->Bs, (size_t)6 * m * sizeof(double));
    add_mode_sum(packed, B->Cs, a, m, 6 * m);
    for (int k = 0; k < m; ++k) fx_unpack_sym3(packed + 6 * k, dJ + 9 * k);
    add_mode_sum(Mwa, B->Dq, a, m, 3 * m);
    add_mode_sum(Mvw, B->Aq, a, m, 9);
    for (int l = 0; l < m; ++l) /* J = J0 + sum_l a_l (B_l + C(a)_l / 2) */
        for (int e = 0; e < 9; ++e) J[e] += a[l] * (0.5 * (B->Bq[l * 9 + e] + dJ[l * 9 + e]));
}

/* BodyModel.mass_matrix, inertia_forces, gravity_forces and elastic_forces of one body,
 * written into the body's block of M (n, n) and f (n,) (f: generalized forces Q - h). */
static void body_terms(fx_instance *in, int b, const double *q, const double *w, double *M,
                       double *f)
{
    const fx_plant *p = in->plant;
    const fx_body *B = &p->bodies[b];
    int n = p->n, m = B->n_modes, o = B->offset, nd = B->n_dof;
    const double *qb = body_q(p, q, b), *A = qb + 3, *a = qb + 12, *g = p->gravity;
    const double *wb = w ? w + o : NULL;
#define MM(i, j) M[(o + (i)) * n + o + (j)]
    if (B->grounded) {
        for (int k = 0; k < m; ++k) MM(k, k) = 1.0;
        if (!w) return;
        if (p->gravity_on) {
            double gb[3];
            fx_mat3_tvec(A, g, gb);
            for (int k = 0; k < m; ++k)
                f[o + k] += B->St[k] * gb[0] + B->St[m + k] * gb[1] + B->St[2 * m + k] * gb[2];
        }
    } else if (B->at_centre) { /* Euler's equations: h = [0, omega x J omega] */
        for (int i = 0; i < 3; ++i) {
            MM(i, i) = B->mass;
            for (int j = 0; j < 3; ++j) MM(3 + i, 3 + j) = B->J0[i * 3 + j];
        }
        if (!w) return;
        const double *om = wb + 3;
        double Jom[3], h[3];
        for (int i = 0; i < 3; ++i)
            Jom[i] = B->J0[i * 3] * om[0] + B->J0[i * 3 + 1] * om[1] + B->J0[i * 3 + 2] * om[2];
        fx_cross(om, Jom, h);
        for (int i = 0; i < 3; ++i) f[o + 3 + i] -= h[i];
        if (p->gravity_on)
            for (int i = 0; i < 3; ++i) f[o + i] += B->mass * g[i];
        return;
    } else {
        double Mvw[9], J[9], AM[9];
        double *Mwa = in->vtmp, *dJ = in->vtmp2; /* (3, m) and (m, 9) */
        body_blocks(B, a, Mvw, J, Mwa, dJ);
        fx_mat3_mul(A, Mvw, AM);
        for (int i = 0; i < 3; ++i) {
            MM(i, i) = B->mass;
            for (int j = 0; j < 3; ++j) {
                MM(i, 3 + j) = MM(3 + j, i) = AM[i * 3 + j];
                MM(3 + i, 3 + j) = J[i * 3 + j];
            }
            for (int l = 0; l < m; ++l) {
                double ast = A[i * 3] * B->St[l] + A[i * 3 + 1] * B->St[m + l] +
                             A[i * 3 + 2] * B->St[2 * m + l];
                MM(i, 6 + l) = MM(6 + l, i) = ast;
                MM(3 + i, 6 + l) = MM(6 + l, 3 + i) = Mwa[i * m + l];
            }
        }
        for (int l = 0; l < m; ++l) MM(6 + l, 6 + l) = 1.0;
        if (!w) return;
        const double *rd = wb, *om = wb + 3, *ad = wb + 6;
        double vb[3], Mvw_dot[9] = {0}, J_dot[9] = {0}, p_v_rot[3], p_w[3], t1[3], t2[3], t3[3];
        double *Mwa_dot = in->vtmp2 + 9 * m; /* (3, m) */
        fx_mat3_tvec(A, rd, vb);
        for (int e = 0; e < 3 * m; ++e) Mwa_dot[e] = 0.0;
        add_mode_sum(Mvw_dot, B->Aq, ad, m, 9);
        add_mode_sum(J_dot, dJ, ad, m, 9);
        add_mode_sum(Mwa_dot, B->Dq, ad, m, 3 * m);
        for (int i = 0; i < 3; ++i) {
            p_v_rot[i] = Mvw[i * 3] * om[0] + Mvw[i * 3 + 1] * om[1] + Mvw[i * 3 + 2] * om[2];
            p_w[i] = Mvw[i] * vb[0] + Mvw[3 + i] * vb[1] + Mvw[6 + i] * vb[2] + J[i * 3] * om[0] +
                     J[i * 3 + 1] * om[1] + J[i * 3 + 2] * om[2];
            for (int l = 0; l < m; ++l) {
                p_v_rot[i] += B->St[i * m + l] * ad[l];
                p_w[i] += Mwa[i * m + l] * ad[l];
            }
        }
        /* h[:3] = A (Mvw_dot om + om x p_v_rot) */
        fx_cross(om, p_v_rot, t1);
        for (int i = 0; i < 3; ++i)
            t1[i] +=
                Mvw_dot[i * 3] * om[0] + Mvw_dot[i * 3 + 1] * om[1] + Mvw_dot[i * 3 + 2] * om[2];
        for (int i = 0; i < 3; ++i)
            f[o + i] -= A[i * 3] * t1[0] + A[i * 3 + 1] * t1[1] + A[i * 3 + 2] * t1[2];
        /* h[3:6] = -Mvw^T (om x vb) + Mvw_dot^T vb + J_dot om + Mwa_dot ad + om x p_w + vb x p_v_rot */
        double omvb[3];
        fx_cross(om, vb, omvb);
        fx_cross(om, p_w, t2);
        fx_cross(vb, p_v_rot, t3);
        for (int i = 0; i < 3; ++i) {
            double h = t2[i] + t3[i];
            for (int j = 0; j < 3; ++j)
                h += -Mvw[j * 3 + i] * omvb[j] + Mvw_dot[j * 3 + i] * vb[j] +
                     J_dot[i * 3 + j] * om[j];
            for (int l = 0; l < m; ++l) h += Mwa_dot[i * m + l] * ad[l];
            f[o + 3 + i] -= h;
        }
        /* h[6:] = -St^T (om x vb) + Mwa_dot^T om - dT/da, with dT/da_k = Aq_k : (vb om^T)
         * + dJ_k : (om om^T) / 2 + Dq_k : (om ad^T), the first two products formed once */
        double vb_om[9], om_om[9];
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) {
                vb_om[i * 3 + j] = vb[i] * om[j];
                om_om[i * 3 + j] = 0.5 * om[i] * om[j];
            }
        for (int k = 0; k < m; ++k) {
            const double *Aqk = B->Aq + k * 9, *dJk = dJ + k * 9, *Dqk = B->Dq + k * 3 * m;
            double h = 0, dT = 0;
            for (int i = 0; i < 3; ++i)
                h += -B->St[i * m + k] * omvb[i] + Mwa_dot[i * m + k] * om[i];
            for (int e = 0; e < 9; ++e) dT += Aqk[e] * vb_om[e] + dJk[e] * om_om[e];
            for (int i = 0; i < 3; ++i) /* Dq_k : (om ad^T), as three sums over the modes */
                dT += om[i] * fx_dot(Dqk + i * m, ad, m);
            f[o + 6 + k] -= h - dT;
        }
        if (p->gravity_on) { /* V = -g . (m r + A S(a)), S(a) = S0 + St a */
            double gb[3], S[3], c[3];
            fx_mat3_tvec(A, g, gb);
            for (int i = 0; i < 3; ++i) {
                S[i] = B->S0[i];
                for (int l = 0; l < m; ++l) S[i] += B->St[i * m + l] * a[l];
                f[o + i] += B->mass * g[i];
            }
            fx_cross(S, gb, c);
            for (int i = 0; i < 3; ++i) f[o + 3 + i] += c[i];
            for (int k = 0; k < m; ++k)
                f[o + 6 + k] += B->St[k] * gb[0] + B->St[m + k] * gb[1] + B->St[2 * m + k] * gb[2];
        }
    }
#undef MM
    /* elastic forces -K a - D a_dot on the modal rows */
    int om_ = nd - m;
    for (int k = 0; k < m; ++k) {
        double e = -B->K[k] * a[k];
        for (int l = 0; l < m; ++l) e -= B->D[k * m + l] * wb[om_ + l];
        f[o + om_ + k] += e;
    }
}

/* out[k] -= sign sum_c w_c (G_c a)_k over k < m for n stacked (m, m) matrices G: the
 * modal force of a weighted set of stiffening cases. */
static void subtract_weighted(const double *G, const double *weights, int n, int m, const double *a,
                              double sign, double *out)
{
    for (int k = 0; k < m; ++k) {
        double e = 0;
        for (int c = 0; c < n; ++c) {
            const double *row = G + ((size_t)c * m + k) * m;
            double r = 0;
            for (int l = 0; l < m; ++l) r += row[l] * a[l];
            e += weights[c] * r;
        }
        out[k] -= sign * e;
    }
}

/* BodyModel.stiffening_forces, times sign, added to the modal rows of out (n): the
 * intensities s (12) of the unit load cases (frame acceleration minus gravity and angular
 * acceleration in body axes, the products omega_i omega_j) weigh G, and the force is
 * -(sum_c s_c G_c) a (flexfmu/modal/stiffening.py). */
void fx_add_stiffening(const fx_instance *in, const double *q, const double *w, const double *w_dot,
                       const double *lam, double t, double sign, double *out)
{
    const fx_plant *p = in->plant;
    const double *g = p->gravity;
    for (int b = 0; b < p->n_bodies; ++b) {
        const fx_body *B = &p->bodies[b];
        if (!B->G) continue;
        const double *qb = body_q(p, q, b), *A = qb + 3, *a = qb + 12;
        int m = B->n_modes, o = B->offset, first = o + B->n_dof - m;
        double s[12] = {0}, acc[3];
        if (B->grounded)
            for (int i = 0; i < 3; ++i) acc[i] = -g[i];
        else {
            const double *wb = w + o, *wd = w_dot + o, *om = wb + 3;
            for (int i = 0; i < 3; ++i) {
                acc[i] = wd[i] - g[i];
                s[3 + i] = wd[3 + i];
            }
            s[6] = om[0] * om[0];
            s[7] = om[1] * om[1];
            s[8] = om[2] * om[2];
            s[9] = om[0] * om[1];
            s[10] = om[1] * om[2];
            s[11] = om[0] * om[2];
        }
        fx_mat3_tvec(A, acc, s);
        subtract_weighted(B->G, s, 12, m, a, sign, out + first);
    }
    for (int k = 0; k < p->n_stress_points; ++k) { /* forces at interface nodes */
        const fx_stress_point *pt = &p->stress_points[k];
        const fx_body *B = &p->bodies[pt->body];
        const double *qb = body_q(p, q, pt->body), *A = qb + 3, *a = qb + 12;
        int m = B->n_modes, first = B->offset + B->n_dof - m;
        double F[3] = {0}, Fb[3];
        if (pt->load >= 0) {
            const fx_load *l = &p->loads[pt->load];
            double value = fx_signal_value(p, l->signal, t, in->inputs);
            for (int i = 0; i < 3; ++i) F[i] = value * l->data[i];
        } else
            for (int i = 0; i < 3; ++i) F[i] = pt->rows[i] >= 0 ? pt->sign * lam[pt->rows[i]] : 0.0;
        fx_mat3_tvec(A, F, Fb);
        subtract_weighted(pt->H, Fb, 3, m, a, sign, out + first);
    }
}

/* The second-order displacement of a node of body b at q, u2_i = -a^T H_i a / 2, in body
 * axes (u2) and global axes (A u2, into global). */
void fx_foreshortening(const fx_plant *p, const double *q, int b, const double *H, double *u2,
                       double *global)
{
    const double *qb = body_q(p, q, b), *A = qb + 3, *a = qb + 12;
    int m = p->bodies[b].n_modes;
    for (int i = 0; i < 3; ++i) {
        double v = 0;
        for (int k = 0; k < m; ++k) {
            double r = 0;
            for (int l = 0; l < m; ++l) r += H[((size_t)i * m + k) * m + l] * a[l];
            v += a[k] * r;
        }
        u2[i] = -0.5 * v;
    }
    fx_mat3_vec(A, u2, global);
}

/* Loads: add J^T force of marker k's body into f. */
static void add_generalized(fx_instance *in, int k, const double *J, const double *force,
                            double sign, double *f)
{
    const fx_plant *p = in->plant;
    int body = p->markers[k].body;
    if (body < 0) return;
    int nb = p->bodies[body].n_dof, o = p->bodies[body].offset;
    for (int c = 0; c < nb; ++c)
        f[o + c] += sign * (J[c] * force[0] + J[nb + c] * force[1] + J[2 * nb + c] * force[2]);
}

/* System.load_forces: the loads' generalized forces, added into f; marker states current. */
void fx_load_forces(fx_instance *in, const double *w, double t, const double *inputs, double *f)
{
    const fx_plant *p = in->plant;
    for (int k = 0; k < p->n_loads; ++k) {
        const fx_load *l = &p->loads[k];
        fx_marker_state *si = &in->ms[l->marker_i];
        if (l->kind == FX_FORCE || l->kind == FX_TORQUE) {
            double s = fx_signal_value(p, l->signal, t, inputs), F[3];
            for (int i = 0; i < 3; ++i) F[i] = s * l->data[i];
            add_generalized(in, l->marker_i, l->kind == FX_FORCE ? si->Jp : si->Jr, F, 1.0, f);
        } else if (l->kind == FX_JOINT_MOTOR) {
            fx_marker_state *sj = &in->ms[l->marker_j];
            double s = fx_signal_value(p, l->signal, t, inputs);
            double tau[3] = {s * si->C[2], s * si->C[5], s * si->C[8]};
            add_generalized(in, l->marker_j, sj->Jr, tau, 1.0, f);
            add_generalized(in, l->marker_i, si->Jr, tau, -1.0, f);
        } else { /* SpringDamper.force */
            fx_marker_state *sj = &in->ms[l->marker_j];
            double d[3], e[3], L = 0, rate = 0;
            for (int i = 0; i < 3; ++i) {
                d[i] = sj->p[i] - si->p[i];
                L += d[i] * d[i];
            }
            L = sqrt(L);
            for (int i = 0; i < 3; ++i) e[i] = L > 0 ? d[i] / L : 0.0;
            int bi = p->markers[l->marker_i].body, bj = p->markers[l->marker_j].body;
            for (int i = 0; i < 3; ++i) {
                if (bj >= 0)
                    for (int c = 0; c < sj->nb; ++c)
                        rate += e[i] * sj->Jp[i * sj->nb + c] * w[p->bodies[bj].offset + c];
                if (bi >= 0)
                    for (int c = 0; c < si->nb; ++c)
                        rate -= e[i] * si->Jp[i * si->nb + c] * w[p->bodies[bi].offset + c];
            }
            double size = l->data[0] * (L - l->data[2]) + l->data[1] * rate, F[3];
            for (int i = 0; i < 3; ++i) F[i] = size * e[i];
            add_generalized(in, l->marker_i, si->Jp, F, 1.0, f);
            add_generalized(in, l->marker_j, sj->Jp, F, -1.0, f);
        }
    }
}

/* The floats of one node mass record of a body with m modes: mass, x, phi, H. */
size_t fx_node_mass_floats(size_t m) { return 4 + 3 * m + 3 * m * m; }

/* The NodeMass records of body b (flexfmu/modal/reduced_body.py): each point mass's
 * second-order kinematics less the linear ones its invariants hold
 * (BodyModel._node_mass_maps): with G = [A^T, -skew(p), dp/da] at p = x + phi a + u2 and G0
 * the same at x + phi a, M += m (G^T G - G0^T G0), f -= m (G^T c - G0^T c0) and
 * f += m (G - G0)^T A^T g; c = omega x (omega x p) + 2 omega x (dp/da a_dot) - (H a_dot) a_dot,
 * c0 = omega x (omega x p0) + 2 omega x (phi a_dot). w NULL: M alone. */
static void node_mass_terms(fx_instance *in, int b, const double *q, const double *w, double *M,
                            double *f)
{
    const fx_plant *p = in->plant;
    const fx_body *B = &p->bodies[b];
    int n = p->n, m = B->n_modes, nd = B->n_dof, o = B->offset, r0 = nd - m;
    const double *qb = body_q(p, q, b), *A = qb + 3, *a = qb + 12;
    const double *om = w && !B->grounded ? w + o + 3 : NULL, *ad = w ? w + o + r0 : NULL;
    double *G = in->ntmp, *G0 = G + 3 * nd, *dp = G0 + 3 * nd, *Had = dp + 3 * m;
    const double *rec = B->node_masses;
    for (int k = 0; k < B->n_node_masses; ++k, rec += fx_node_mass_floats((size_t)m)) {
        double mass = rec[0], p2[3], p1[3], c[3] = {0, 0, 0}, c0[3] = {0, 0, 0};
        const double *x = rec + 1, *phi = rec + 4, *H = phi + 3 * m;
        for (int i = 0; i < 3; ++i) { /* dp/da = phi - H a; p1 = x + phi a; p2 = p1 + u2 */
            double u2 = 0;
            p1[i] = x[i];
            for (int l = 0; l < m; ++l) {
                double ha = 0, hd = 0;
                for (int j = 0; j < m; ++j) {
                    ha += H[((size_t)i * m + l) * m + j] * a[j];
                    if (ad) hd += H[((size_t)i * m + l) * m + j] * ad[j];
                }
                dp[i * m + l] = phi[i * m + l] - ha;
                Had[i * m + l] = hd;
                p1[i] += phi[i * m + l] * a[l];
                u2 -= 0.5 * a[l] * ha;
            }
            p2[i] = p1[i] + u2;
        }
        memset(G, 0, 6 * (size_t)nd * sizeof(double));
        for (int i = 0; i < 3; ++i) {
            if (!B->grounded) {
                for (int j = 0; j < 3; ++j) G[i * nd + j] = G0[i * nd + j] = A[j * 3 + i];
            }
            for (int l = 0; l < m; ++l) {
                G[i * nd + r0 + l] = dp[i * m + l];
                G0[i * nd + r0 + l] = phi[i * m + l];
            }
        }
        if (!B->grounded) { /* -skew(p) */
            double S[9], S0[9];
            fx_skew(p2, S);
            fx_skew(p1, S0);
            for (int i = 0; i < 3; ++i)
                for (int j = 0; j < 3; ++j) {
                    G[i * nd + 3 + j] = -S[i * 3 + j];
                    G0[i * nd + 3 + j] = -S0[i * 3 + j];
                }
        }
        for (int i = 0; i < nd; ++i)
            for (int j = 0; j < nd; ++j) {
                double s = 0;
                for (int r = 0; r < 3; ++r)
                    s += G[r * nd + i] * G[r * nd + j] - G0[r * nd + i] * G0[r * nd + j];
                M[(size_t)(o + i) * n + o + j] += mass * s;
            }
        if (!w) continue;
        double v[3] = {0, 0, 0}, v0[3] = {0, 0, 0}, t[3], t0[3], gb[3] = {0, 0, 0};
        for (int i = 0; i < 3; ++i)
            for (int l = 0; l < m; ++l) {
                v[i] += dp[i * m + l] * ad[l];
                v0[i] += phi[i * m + l] * ad[l];
                c[i] -= Had[i * m + l] * ad[l];
            }
        if (om) { /* omega x (omega x p + 2 v) */
            double e[3], e0[3];
            fx_cross(om, p2, t);
            fx_cross(om, p1, t0);
            for (int i = 0; i < 3; ++i) {
                t[i] += 2 * v[i];
                t0[i] += 2 * v0[i];
            }
            fx_cross(om, t, e);
            fx_cross(om, t0, e0);
            for (int i = 0; i < 3; ++i) {
                c[i] += e[i];
                c0[i] += e0[i];
            }
        }
        if (p->gravity_on) fx_mat3_tvec(A, p->gravity, gb);
        for (int i = 0; i < nd; ++i) {
            double s = 0;
            for (int r = 0; r < 3; ++r)
                s += -(G[r * nd + i] * c[r] - G0[r * nd + i] * c0[r]) +
                     (G[r * nd + i] - G0[r * nd + i]) * gb[r];
            f[o + i] += mass * s;
        }
    }
}

/* System.mass_and_forces: M (n, n) and Q - h (n,) (f NULL: M alone); marker states current. */
void fx_mass_and_forces(fx_instance *in, const double *q, const double *w, double t,
                        const double *inputs, double *M, double *f)
{
    const fx_plant *p = in->plant;
    memset(M, 0, (size_t)p->n * p->n * sizeof(double));
    if (f) memset(f, 0, (size_t)p->n * sizeof(double));
    for (int b = 0; b < p->n_bodies; ++b) {
        body_terms(in, b, q, f ? w : NULL, M, f);
        if (p->bodies[b].n_node_masses) node_mass_terms(in, b, q, f ? w : NULL, M, f);
    }
    if (f) fx_load_forces(in, w, t, inputs, f);
}

/* --- joints (flexfmu/mbs/joints.py) ------------------------------------------------------ */

/* One constraint row: value, and the blocks for the two markers' bodies. */
static void put_row(fx_instance *in, int row, double value, const fx_joint *j, const double *Ji,
                    const double *Jj)
{
    const fx_plant *p = in->plant;
    int n = p->n;
    in->phi_all[row] = value;
    double *Jrow = in->J_all + (size_t)row * n;
    int bi = p->markers[j->marker_i].body, bj = p->markers[j->marker_j].body;
    if (bi >= 0)
        for (int c = 0; c < p->bodies[bi].n_dof; ++c) Jrow[p->bodies[bi].offset + c] += Ji[c];
    if (bj >= 0)
        for (int c = 0; c < p->bodies[bj].n_dof; ++c) Jrow[p->bodies[bj].offset + c] += Jj[c];
}

/* u . (3, nb) matrix (a row vector of nb) */
static void vec_mat(const double *u, const double *Mx, int nb, double *out)
{
    for (int c = 0; c < nb; ++c) out[c] = u[0] * Mx[c] + u[1] * Mx[nb + c] + u[2] * Mx[2 * nb + c];
}

static void column(const double *C, int a, double *out)
{
    out[0] = C[a];
    out[1] = C[3 + a];
    out[2] = C[6 + a];
}

/* The perpendicular axis pairs (axis of marker i, axis of marker j) of a joint's orientation
 * rows: revolute the first two, fixed and prismatic all three, spherical none. */
static const int AXIS_PAIRS[3][2] = {{2, 0}, {2, 1}, {0, 1}};

static int perpendicular_pairs(int kind)
{
    return kind == FX_REVOLUTE ? 2 : kind == FX_SPHERICAL ? 0 : 3;
}

/* The axes of a joint's marker i (on_marker_i) or j whose rates fx_constraints reads, as bits
 * (1 << c for axis c): those of the perpendicular pairs, of the prismatic slide rows (x, y
 * of marker i) and of the prescribed coordinate (revolute: x, y of i and x of j; prismatic:
 * z of i). */
int fx_frame_columns(const fx_joint *j, int on_marker_i)
{
    enum { X = 1, Y = 2, Z = 4 };
    int axes = 0, motion = j->motion >= 0;
    for (int e = 0; e < perpendicular_pairs(j->kind); ++e)
        axes |= 1 << AXIS_PAIRS[e][on_marker_i ? 0 : 1];
    if (j->kind == FX_PRISMATIC && on_marker_i) axes |= X | Y | (motion ? Z : 0);
    if (j->kind == FX_REVOLUTE && motion) axes |= on_marker_i ? X | Y : X;
    return axes;
}

/* System.constraints: Phi (n_rows) and Phi_q (n_rows, n) of all joints into the instance's
 * phi_all, J_all, then the active rows into phi, J; marker states current. */
void fx_constraints(fx_instance *in, double t, const double *inputs, double *phi, double *J)
{
    const fx_plant *p = in->plant;
    int n = p->n;
    double *Ji = in->Jtmp, *Jj = in->Jtmp + n;
    memset(in->J_all, 0, (size_t)p->n_rows * n * sizeof(double));
    for (int k = 0; k < p->n_joints; ++k) {
        const fx_joint *j = &p->joints[k];
        const fx_marker_state *si = &in->ms[j->marker_i], *sj = &in->ms[j->marker_j];
        int ni = si->nb, nj = sj->nb, row = j->first_row;
        if (j->kind != FX_PRISMATIC) { /* coincident points: p_i - p_j */
            for (int i = 0; i < 3; ++i) {
                for (int c = 0; c < ni; ++c) Ji[c] = si->Jp[i * ni + c];
                for (int c = 0; c < nj; ++c) Jj[c] = -sj->Jp[i * nj + c];
                put_row(in, row++, si->p[i] - sj->p[i], j, Ji, Jj);
            }
        } else { /* u_i[a] . (p_j - p_i) = 0, a = x, y */
            double d[3];
            for (int i = 0; i < 3; ++i) d[i] = sj->p[i] - si->p[i];
            for (int a = 0; a < 2; ++a) {
                double ua[3];
                column(si->C, a, ua);
                vec_mat(d, si->Ju + a * 3 * ni, ni, Ji);
                double *tmp = in->Jtmp + 2 * n;
                vec_mat(ua, si->Jp, ni, tmp);
                for (int c = 0; c < ni; ++c) Ji[c] -= tmp[c];
                vec_mat(ua, sj->Jp, nj, Jj);
                put_row(in, row++, ua[0] * d[0] + ua[1] * d[1] + ua[2] * d[2], j, Ji, Jj);
            }
        }
        /* perpendicular axes u_i[a] . u_j[b] = 0 */
        for (int e = 0; e < perpendicular_pairs(j->kind); ++e) {
            double ua[3], ub[3];
            column(si->C, AXIS_PAIRS[e][0], ua);
            column(sj->C, AXIS_PAIRS[e][1], ub);
            vec_mat(ub, si->Ju + AXIS_PAIRS[e][0] * 3 * ni, ni, Ji);
            vec_mat(ua, sj->Ju + AXIS_PAIRS[e][1] * 3 * nj, nj, Jj);
            put_row(in, row++, ua[0] * ub[0] + ua[1] * ub[1] + ua[2] * ub[2], j, Ji, Jj);
        }
        if (j->motion >= 0) { /* joints.coordinate - motion(t) */
            double value;
            if (j->kind == FX_REVOLUTE) {
                double xi[3], yi[3], xj[3], *tmp = in->Jtmp + 2 * n;
                column(si->C, 0, xi);
                column(si->C, 1, yi);
                column(sj->C, 0, xj);
                double c = xi[0] * xj[0] + xi[1] * xj[1] + xi[2] * xj[2];
                double s = yi[0] * xj[0] + yi[1] * xj[1] + yi[2] * xj[2], r2 = c * c + s * s;
                vec_mat(xj, si->Ju + 1 * 3 * ni, ni, Ji);
                vec_mat(xj, si->Ju, ni, tmp);
                for (int k2 = 0; k2 < ni; ++k2) Ji[k2] = (c * Ji[k2] - s * tmp[k2]) / r2;
                vec_mat(yi, sj->Ju, nj, Jj);
                vec_mat(xi, sj->Ju, nj, tmp);
                for (int k2 = 0; k2 < nj; ++k2) Jj[k2] = (c * Jj[k2] - s * tmp[k2]) / r2;
                value = atan2(s, c);
            } else {
                double zi[3], d[3], *tmp = in->Jtmp + 2 * n;
                column(si->C, 2, zi);
                for (int i = 0; i < 3; ++i) d[i] = sj->p[i] - si->p[i];
                vec_mat(d, si->Ju + 2 * 3 * ni, ni, Ji);
                vec_mat(zi, si->Jp, ni, tmp);
                for (int c = 0; c < ni; ++c) Ji[c] -= tmp[c];
                vec_mat(zi, sj->Jp, nj, Jj);
                value = zi[0] * d[0] + zi[1] * d[1] + zi[2] * d[2];
            }
            double error = value - fx_signal_value(p, j->motion, t, inputs);
            if (j->kind == FX_REVOLUTE) error = remainder(error, 2 * FX_PI); /* modulo 2 pi */
            put_row(in, row++, error, j, Ji, Jj);
        }
    }
    for (int k = 0; k < p->n_active; ++k) {
        int row = p->active_rows[k];
        if (phi) phi[k] = in->phi_all[row];
        if (J) memcpy(J + (size_t)k * n, in->J_all + (size_t)row * n, (size_t)n * sizeof(double));
    }
}

/* System.constraint_time_derivatives, second derivative: Phi_tt (active rows). */
void fx_constraint_time_derivatives(const fx_plant *p, double t, double *dtt)
{
    for (int k = 0; k < p->n_active; ++k) {
        dtt[k] = 0.0;
        for (int jj = 0; jj < p->n_joints; ++jj) {
            const fx_joint *j = &p->joints[jj];
            if (j->motion >= 0 && p->active_rows[k] == j->first_row + j->n_rows - 1)
                dtt[k] = -fx_signal_curvature(p, j->motion, t);
        }
    }
}
