/* Generalized-alpha for the index-3 DAE on the Lie group R^3 x SO(3) x R^m, with Newton
 * (the factors kept over iterations, and over steps on request), error-controlled steps and
 * the input jump: the method of flexfmu/integrate/generalized_alpha.py (Arnold & Bruls
 * 2007; Bruls, Cardona & Arnold 2012; Chung & Hulbert 1993), step for step. */
#include <math.h>
#include <string.h>

#include "dot.h"
#include "kernel.h"

#define SLOW_CONTRACTION 0.1  /* |delta_k| / |delta_k-1| above which the factors are renewed */
#define RATE_MAX_AGE     10   /* steps a measured contraction rate is trusted for */
#define MIN_STEP         1e-9 /* s */
#define HALVINGS         6    /* a failed fixed step is split in halves down to h / 2^6 */

static double max_abs(const double *v, int n)
{
    double m0 = 0.0, m1 = 0.0; /* two partial maxima, two chains */
    int i = 0;
    for (; i + 1 < n; i += 2) {
        m0 = fabs(v[i]) > m0 ? fabs(v[i]) : m0;
        m1 = fabs(v[i + 1]) > m1 ? fabs(v[i + 1]) : m1;
    }
    if (i < n) m0 = fabs(v[i]) > m0 ? fabs(v[i]) : m0;
    return m0 > m1 ? m0 : m1;
}

/* coefficients(): alpha_m, alpha_f, gamma, beta for the spectral radius rho_inf. */
void fx_set_coefficients(fx_instance *in)
{
    double r = in->rho_inf;
    in->am = (2 * r - 1) / (r + 1);
    in->af = r / (r + 1);
    in->gamma = 0.5 + in->af - in->am;
    in->beta = 0.25 * (in->gamma + 0.5) * (in->gamma + 0.5);
}

/* solve_index1: [[M, J^T], [J, 0]] [x; y] = [f; g]; the solution overwrites rhs (n + nc). */
static fx_status solve_index1(fx_instance *in, const double *M, const double *J, double *rhs,
                              double t)
{
    int failed = fx_saddle_factor(&in->index1, NULL, M, NULL, J);
    if (failed == 3)
        return fx_fail(in, FX_ERROR_MEMORY, "out of memory factoring [[M, J^T], [J, 0]]");
    if (failed)
        return fx_fail(in, FX_ERROR_SOLVER,
                       "t = %.6g s: singular [[M, J^T], [J, 0]]: redundant "
                       "constraints or a body without mass",
                       t);
    fx_saddle_solve(&in->index1, rhs);
    return FX_OK;
}

/* System.accelerations: w_dot (n) and lambda (nc) of the index-1 form at (q, w, t) into
 * out, with J_dot w by central differences on the group (System.rate_along). */
fx_status fx_index1(fx_instance *in, const double *q, const double *w, double t, double *out)
{
    const fx_plant *p = in->plant;
    int n = p->n, nc = p->n_active;
    fx_marker_states(in, q, 1);
    fx_mass_and_forces(in, q, w, t, in->inputs, in->M, in->f);
    memcpy(out, in->f, (size_t)n * sizeof(double));
    if (nc) {
        double eps = 1e-7 / fmax(1.0, max_abs(w, n)), *dq = in->dq;
        for (int i = 0; i < n; ++i) dq[i] = eps * w[i];
        fx_retract(p, q, dq, in->qtmp);
        fx_marker_states(in, in->qtmp, 1);
        fx_constraints(in, t, in->inputs, NULL, in->Jplus);
        for (int i = 0; i < n; ++i) dq[i] = -eps * w[i];
        fx_retract(p, q, dq, in->qtmp);
        fx_marker_states(in, in->qtmp, 1);
        fx_constraints(in, t, in->inputs, NULL, in->Jminus);
        fx_constraint_time_derivatives(p, t, out + n);
        for (int r = 0; r < nc; ++r) {
            double jdot_w = 0;
            for (int c = 0; c < n; ++c)
                jdot_w += (in->Jplus[(size_t)r * n + c] - in->Jminus[(size_t)r * n + c]) /
                          (2 * eps) * w[c];
            out[n + r] = -(jdot_w + out[n + r]);
        }
        fx_marker_states(in, q, 1);
        fx_constraints(in, t, in->inputs, NULL, in->J);
    }
    if (!p->stiffening) return solve_index1(in, in->M, in->J, out, t);
    /* the stiffening at the accelerations without it: one fixed-point pass */
    memcpy(in->rhs0, out, (size_t)(n + nc) * sizeof(double));
    fx_status st = solve_index1(in, in->M, in->J, out, t);
    if (st) return st;
    fx_add_stiffening(in, q, w, out, out + n, t, 1.0, in->rhs0);
    memcpy(out, in->rhs0, (size_t)(n + nc) * sizeof(double));
    fx_saddle_solve(&in->index1, out);
    return FX_OK;
}

/* The accelerations of the initial state (GeneralizedAlpha.__init__). */
fx_status fx_initial_accelerations(fx_instance *in)
{
    const fx_plant *p = in->plant;
    fx_state *s = &in->state;
    fx_status st = fx_index1(in, s->q, s->w, s->t, in->rhs);
    if (st) return st;
    memcpy(s->w_dot, in->rhs, (size_t)p->n * sizeof(double));
    memcpy(s->acc, in->rhs, (size_t)p->n * sizeof(double));
    memcpy(s->lam, in->rhs + p->n, (size_t)p->n_active * sizeof(double));
    memcpy(s->held, in->inputs, (size_t)p->n_inputs * sizeof(double));
    in->eval_valid = 0;
    return FX_OK;
}

/* System.input_jump: the change of the index-1 accelerations when the held inputs jump,
 * at the last Newton iterate's positions (or q at the start), added to w_dot, acc, lambda. */
static fx_status input_jump(fx_instance *in)
{
    const fx_plant *p = in->plant;
    int n = p->n, nc = p->n_active;
    fx_state *s = &in->state;
    const double *at = s->has_q_eval ? s->q_eval : s->q;
    if (!(s->has_q_eval && in->markers_at_eval)) fx_marker_states(in, at, 1);
    if (!in->eval_valid) {
        fx_mass_and_forces(in, at, NULL, s->t, in->inputs, in->Meval, NULL);
        fx_constraints(in, s->t, in->inputs, NULL, in->Jeval);
        in->eval_valid = 1;
        in->index1_at_eval = 0;
    }
    double *rhs = in->rhs, *before = in->f;
    memset(rhs, 0, (size_t)(n + nc) * sizeof(double));
    memset(before, 0, (size_t)n * sizeof(double));
    fx_load_forces(in, s->w, s->t, in->inputs, rhs);
    fx_load_forces(in, s->w, s->t, s->held, before);
    for (int i = 0; i < n; ++i) rhs[i] -= before[i];
    if (in->index1_at_eval) /* factored for the iteration matrix of the step just taken */
        fx_saddle_solve(&in->index1, rhs);
    else {
        fx_status st = solve_index1(in, in->Meval, in->Jeval, rhs, s->t);
        if (st) return st;
    }
    for (int i = 0; i < n; ++i) {
        s->w_dot[i] += rhs[i];
        s->acc[i] += rhs[i];
    }
    for (int r = 0; r < nc; ++r) s->lam[r] += rhs[n + r];
    memcpy(s->held, in->inputs, (size_t)p->n_inputs * sizeof(double));
    return FX_OK;
}

/* GeneralizedAlpha._factorize: the scaled iteration matrix
 * [[M + E, Phi_q^T], [Phi_q, 0]], E = gamma'/beta' D + K/beta', factored by bodies from the
 * factors of [[M, Phi_q^T], [Phi_q, 0]] (kept in index1 for the next input jump). */
static fx_status factorize(fx_instance *in, const double *M, const double *J, double h,
                           double bprime, double t)
{
    const fx_plant *p = in->plant;
    int n = p->n;
    double c = (in->gamma / (h * in->beta)) / bprime, per_bprime = 1.0 / bprime;
    for (int b = 0; b < p->n_bodies; ++b) { /* E on the modal blocks, upper triangles */
        const fx_body *B = &p->bodies[b];
        int first = B->offset + B->n_dof - B->n_modes, end = B->offset + B->n_dof;
        for (int i = first; i < end; ++i) {
            double *Ei = in->E + (size_t)i * n;
            for (int j = i; j < end; ++j) Ei[j] = c * in->Kdamp[(size_t)i * n + j];
            Ei[i] += in->Kstiff[i] * per_bprime;
        }
    }
    in->counters.factorizations++;
    in->factors_valid = 0;
    int failed = fx_saddle_factor(&in->index1, &in->iteration, M, in->E, J);
    if (failed == 3)
        return fx_fail(in, FX_ERROR_MEMORY, "out of memory factoring the iteration matrix");
    if (failed)
        return fx_fail(in, FX_ERROR_SOLVER,
                       "t = %.6g s: singular iteration matrix at h = %.3g s (redundant "
                       "or inconsistent constraints)",
                       t, h);
    in->index1_at_eval = 1;
    in->factors_valid = 1;
    in->factors_h = h;
    return FX_OK;
}

/* The step's kinematics from the increment dq: the pseudo-acceleration a_{n+1}, w_{n+1},
 * w_dot_{n+1} and h dq (GeneralizedAlpha._attempt, kinematics). */
static void kinematics(const fx_instance *in, double h, const double *dq, const double *acc_part,
                       double *acc, double *w, double *w_dot, double *dqh)
{
    const fx_state *s = &in->state;
    double am = in->am, af = in->af, gamma = in->gamma, beta = in->beta;
    double per_hb = 1.0 / (h * beta), per_af = 1.0 / (1 - af); /* divisions taken once */
    for (int i = 0; i < in->plant->n; ++i) {
        acc[i] = (dq[i] - acc_part[i]) * per_hb;
        w[i] = s->w[i] + h * (1 - gamma) * s->acc[i] + h * gamma * acc[i];
        w_dot[i] = ((1 - am) * acc[i] + am * s->acc[i] - af * s->w_dot[i]) * per_af;
        dqh[i] = h * dq[i];
    }
}

/* GeneralizedAlpha._attempt: one step of size h from the state into in->trial; *err is
 * the error estimate relative to the tolerance (0 without one). */
static fx_status attempt(fx_instance *in, double h, double *err)
{
    const fx_plant *p = in->plant;
    int n = p->n, nc = p->n_active;
    const fx_state *s = &in->state;
    fx_state *tr = &in->trial;
    double am = in->am, af = in->af, beta = in->beta;
    double t1 = s->t + h, bprime = (1 - am) / (h * h * beta * (1 - af));
    double *dq = in->dq, *acc_part = in->acc_part, *rhs = in->rhs, *dqh = in->dqh;
    double *acc = tr->acc, *w = tr->w, *w_dot = tr->w_dot, *lam = tr->lam;
    double *M = in->Meval, *J = in->Jeval;
    double per_am = 1.0 / (1 - am), per_bprime = 1.0 / bprime, per_h = 1.0 / h;
    for (int i = 0; i < n; ++i) {
        acc_part[i] = s->w[i] + h * (0.5 - beta) * s->acc[i];
        dq[i] = acc_part[i] + h * beta * ((s->w_dot[i] - am * s->acc[i]) * per_am);
    }
    memcpy(lam, s->lam, (size_t)nc * sizeof(double));
    double scale = h * max_abs(dq, n) + 1.0;
    int use_rate = !in->keep_factors, trusted = use_rate && s->rate_age < RATE_MAX_AGE;
    double rate = trusted ? s->newton_rate : NAN, previous = -1.0;
    int age = trusted ? s->rate_age + 1 : 0, converged = 0;
    if (!in->keep_factors) in->factors_valid = 0;
    in->eval_valid = 0;
    for (int it = 0; it < p->max_iterations; ++it) {
        kinematics(in, h, dq, acc_part, acc, w, w_dot, dqh);
        fx_retract(p, s->q, dqh, tr->q_eval);
        fx_marker_states(in, tr->q_eval, 1);
        fx_mass_and_forces(in, tr->q_eval, w, t1, in->inputs, M, in->f);
        fx_constraints(in, t1, in->inputs, in->phi, J);
        in->index1_at_eval = 0;
        double check = 0;
        for (int b = 0; b < p->n_bodies; ++b) { /* M w_dot - f + J^T lambda; M by blocks */
            int o = p->bodies[b].offset, nb = p->bodies[b].n_dof;
            for (int i = o; i < o + nb; ++i)
                in->res[i] = fx_dot(M + (size_t)i * n + o, w_dot + o, nb) - in->f[i];
        }
        for (int k = 0; k < nc; ++k) {
            const double *Jk = J + (size_t)k * n;
            for (int i = 0; i < n; ++i) in->res[i] += Jk[i] * lam[k];
        }
        if (p->stiffening) /* in the residual, not in the iteration matrix */
            fx_add_stiffening(in, tr->q_eval, w, w_dot, lam, t1, -1.0, in->res);
        for (int i = 0; i < n; ++i) check += in->res[i];
        for (int k = 0; k < nc; ++k) check += in->phi[k];
        if (!isfinite(check)) {
            in->factors_valid = 0;
            return fx_fail(in, FX_ERROR_SOLVER,
                           "t = %.6g s: non-finite residual in Newton iteration %d", t1, it);
        }
        if (!in->factors_valid || in->factors_h != h) {
            fx_status st = factorize(in, M, J, h, bprime, t1);
            if (st) return st;
        }
        for (int i = 0; i < n; ++i) rhs[i] = -(in->res[i] * per_bprime);
        for (int k = 0; k < nc; ++k) rhs[n + k] = -in->phi[k];
        fx_saddle_solve(&in->iteration, rhs);
        in->counters.iterations++;
        for (int i = 0; i < n; ++i) dq[i] += rhs[i] * per_h;
        for (int k = 0; k < nc; ++k) lam[k] += bprime * rhs[n + k];
        double size = max_abs(rhs, n);
        if (previous >= 0 && use_rate) {
            rate = size / previous;
            age = 0;
        }
        /* remaining error about rate / (1 - rate) |delta| (Hairer & Wanner II, IV.8) */
        double tol = in->newton_tol * scale;
        if (size <= tol || (rate < SLOW_CONTRACTION && rate / (1 - rate) * size <= tol)) {
            converged = 1;
            break;
        }
        if (previous >= 0 && size > SLOW_CONTRACTION * previous) in->factors_valid = 0;
        previous = size;
    }
    if (!converged) {
        in->factors_valid = 0;
        return fx_fail(in, FX_ERROR_SOLVER,
                       "t = %.6g s: Newton did not converge in %d iterations "
                       "(step %.3g s)",
                       t1, p->max_iterations, h);
    }
    kinematics(in, h, dq, acc_part, acc, w, w_dot, dqh);
    double check = 0;
    for (int i = 0; i < n; ++i) check += w[i] + w_dot[i];
    for (int k = 0; k < nc; ++k) check += lam[k];
    if (!isfinite(check))
        return fx_fail(in, FX_ERROR_SOLVER, "t = %.6g s: the step produced non-finite values", t1);
    *err = 0.0;
    if (in->tolerance > 0) {
        double e = 0;
        for (int i = 0; i < n; ++i)
            e = fmax(e, fabs(h * h * fabs(beta - 1.0 / 6.0) * (w_dot[i] - s->w_dot[i])));
        *err = e / (in->tolerance * (1.0 + max_abs(dqh, n)));
    }
    fx_retract(p, s->q, dqh, tr->q);
    tr->t = t1;
    memcpy(tr->held, s->held, (size_t)p->n_inputs * sizeof(double));
    tr->newton_rate = rate;
    tr->rate_age = age;
    tr->has_q_eval = 1;
    return FX_OK;
}

static void accept(fx_instance *in)
{
    fx_state t = in->state;
    in->state = in->trial;
    in->trial = t;
    in->eval_valid = 1;      /* Meval, Jeval were formed at the new state's q_eval */
    in->markers_at_eval = 1; /* and so were the dynamic markers, last */
    in->counters.steps++;
}

/* GeneralizedAlpha._controlled_step */
static fx_status controlled_step(fx_instance *in, double remaining)
{
    for (;;) {
        double h = fmin(in->h, remaining), err;
        fx_status st = attempt(in, h, &err);
        if (st == FX_ERROR_MEMORY) return st;
        if (st) err = INFINITY;
        if (err <= 1.0) {
            accept(in);
            double grow = err == 0 ? 2.0 : fmin(2.0, 0.9 * pow(err, -1.0 / 3.0));
            if (h == in->h) in->h = fmin(in->h_max, h * fmax(1.0, grow));
            return FX_OK;
        }
        in->counters.rejected++;
        in->h = h * (isfinite(err) ? fmax(0.2, 0.9 * pow(err, -1.0 / 3.0)) : 0.25);
        if (in->h < MIN_STEP)
            return fx_fail(in, FX_ERROR_SOLVER,
                           "t = %.6g s: step size fell below %g s (error "
                           "%.3g times the tolerance)",
                           in->state.t, MIN_STEP, err);
    }
}

/* GeneralizedAlpha._fixed_step: a step of size h, or where it fails (not for want of
 * memory) its two halves, each split again where it fails, up to HALVINGS times. */
static fx_status fixed_step(fx_instance *in, double h, int halvings)
{
    double err;
    fx_status st = attempt(in, h, &err);
    if (!st) {
        accept(in);
        return FX_OK;
    }
    if (st == FX_ERROR_MEMORY || halvings == HALVINGS) return st;
    in->counters.rejected++;
    st = fixed_step(in, 0.5 * h, halvings + 1);
    return st ? st : fixed_step(in, 0.5 * h, halvings + 1);
}

/* GeneralizedAlpha.advance_to */
fx_status fx_advance(fx_instance *in, double t_end)
{
    const fx_plant *p = in->plant;
    for (int k = 0; k < p->n_inputs; ++k)
        if (in->inputs[k] != in->state.held[k]) {
            fx_status st = input_jump(in);
            if (st) return st;
            break;
        }
    while (in->state.t < t_end - 1e-12 * fmax(1.0, fabs(t_end))) {
        double remaining = t_end - in->state.t;
        fx_status st;
        if (in->tolerance > 0)
            st = controlled_step(in, remaining);
        else
            st = fixed_step(in, fmin(in->h, remaining), 0);
        if (st) {
            in->eval_valid = 0;
            return st;
        }
    }
    return FX_OK;
}
