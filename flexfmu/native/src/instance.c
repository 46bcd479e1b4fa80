/* Instances of a plant: creation, inputs, stepping, sensors, the discrete PID, the state
 * as a flat vector, and errors as messages. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

fx_status fx_fail(fx_instance *in, fx_status status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vsnprintf(in->message, sizeof in->message, format, args);
    va_end(args);
    return status;
}

const char *fx_message(const fx_instance *in) { return in ? in->message : "no instance"; }

static int alloc_state(fx_state *s, const fx_plant *p, size_t q_size)
{
    s->q = calloc(q_size + 1, sizeof(double));
    s->q_eval = calloc(q_size + 1, sizeof(double));
    s->w = calloc((size_t)p->n + 1, sizeof(double));
    s->w_dot = calloc((size_t)p->n + 1, sizeof(double));
    s->acc = calloc((size_t)p->n + 1, sizeof(double));
    s->lam = calloc((size_t)p->n_active + 1, sizeof(double));
    s->held = calloc((size_t)p->n_inputs + 1, sizeof(double));
    return s->q && s->q_eval && s->w && s->w_dot && s->acc && s->lam && s->held;
}

static void free_state(fx_state *s)
{
    free(s->q);
    free(s->q_eval);
    free(s->w);
    free(s->w_dot);
    free(s->acc);
    free(s->lam);
    free(s->held);
}

void fx_instance_free(fx_instance *in)
{
    if (!in) return;
    free_state(&in->state);
    free_state(&in->trial);
    if (in->ms)
        for (int k = 0; k < in->n_ms; ++k) {
            free(in->ms[k].Jp);
            free(in->ms[k].Jr);
            free(in->ms[k].Ju);
        }
    free(in->ms);
    double *buffers[] = {in->inputs,   in->M,      in->f,     in->phi_all, in->J_all,
                         in->phi,      in->J,      in->Meval, in->Jeval,   in->Jplus,
                         in->Jminus,   in->res,    in->rhs,   in->rhs0,    in->dq,
                         in->acc_part, in->dqh,    in->qtmp,  in->Jtmp,    in->vtmp,
                         in->vtmp2,    in->Kstiff, in->Kdamp, in->E,       in->ntmp};
    for (size_t k = 0; k < sizeof buffers / sizeof *buffers; ++k) free(buffers[k]);
    fx_saddle_free(&in->iteration);
    fx_saddle_free(&in->index1);
    free(in);
}

fx_status fx_reset(fx_instance *in)
{
    const fx_plant *p = in->plant;
    fx_state *s = &in->state;
    s->t = 0.0;
    memcpy(s->q, p->q0, in->q_size * sizeof(double));
    memcpy(s->w, p->w0, (size_t)p->n * sizeof(double));
    s->newton_rate = NAN;
    s->rate_age = 0;
    s->has_q_eval = 0;
    memcpy(in->inputs, p->input_start, (size_t)p->n_inputs * sizeof(double));
    in->h = in->h_max = p->step;
    in->rho_inf = p->rho_inf;
    in->newton_tol = p->newton_tol;
    in->tolerance = p->tolerance;
    in->keep_factors = p->keep_factors;
    fx_set_coefficients(in);
    in->pid_integral = 0.0;
    in->pid_previous = 0.0;
    in->pid_has_previous = 0;
    in->factors_valid = 0;
    in->eval_valid = 0;
    in->markers_at_eval = 0;
    memset(&in->counters, 0, sizeof in->counters);
    in->message[0] = '\0';
    return fx_initial_accelerations(in);
}

fx_status fx_instance_new(const fx_plant *p, fx_instance **out, char *message, size_t message_size)
{
    *out = NULL;
    if (!p) {
        snprintf(message, message_size, "no plant");
        return FX_ERROR_ARGUMENT;
    }
    fx_instance *in = calloc(1, sizeof *in);
    if (!in) {
        snprintf(message, message_size, "out of memory");
        return FX_ERROR_MEMORY;
    }
    in->plant = p;
    size_t n = (size_t)p->n, nc = (size_t)p->n_active, N = n + nc;
    int max_m = 0;
    for (int b = 0; b < p->n_bodies; ++b)
        if (p->bodies[b].n_modes > max_m) max_m = p->bodies[b].n_modes;
    in->q_size = 12 * (size_t)p->n_bodies + (size_t)p->n_modes_total;
    int ok = alloc_state(&in->state, p, in->q_size) && alloc_state(&in->trial, p, in->q_size);
    struct {
        double **slot;
        size_t count;
    } buffers[] = {{&in->inputs, (size_t)p->n_inputs},
                   {&in->M, n * n},
                   {&in->f, n},
                   {&in->phi_all, (size_t)p->n_rows},
                   {&in->J_all, (size_t)p->n_rows * n},
                   {&in->phi, nc},
                   {&in->J, nc * n},
                   {&in->Meval, n * n},
                   {&in->Jeval, nc * n},
                   {&in->Jplus, nc * n},
                   {&in->Jminus, nc * n},
                   {&in->res, n},
                   {&in->rhs, N},
                   {&in->rhs0, N},
                   {&in->dq, n},
                   {&in->acc_part, n},
                   {&in->dqh, n},
                   {&in->qtmp, in->q_size},
                   {&in->Jtmp, 3 * n},
                   {&in->vtmp, 3 * (size_t)max_m},
                   {&in->vtmp2, 18 * (size_t)max_m},
                   {&in->ntmp, 6 * (size_t)n + 6 * (size_t)max_m},
                   {&in->Kstiff, n},
                   {&in->Kdamp, n * n},
                   {&in->E, n * n}};
    for (size_t k = 0; k < sizeof buffers / sizeof *buffers && ok; ++k)
        ok = (*buffers[k].slot = calloc(buffers[k].count + 1, sizeof(double))) != NULL;
    if (ok) ok = !fx_saddle_init(&in->iteration, p) && !fx_saddle_init(&in->index1, p);
    if (ok) ok = (in->ms = calloc((size_t)p->n_markers + 1, sizeof *in->ms)) != NULL;
    if (ok) in->n_ms = p->n_markers;
    for (int k = 0; ok && k < p->n_markers; ++k) {
        int body = p->markers[k].body, nb = body >= 0 ? p->bodies[body].n_dof : 0;
        fx_marker_state *s = &in->ms[k];
        s->nb = nb;
        s->Jp = calloc(3 * (size_t)nb + 1, sizeof(double));
        s->Jr = calloc(3 * (size_t)nb + 1, sizeof(double));
        s->Ju = calloc(9 * (size_t)nb + 1, sizeof(double));
        ok = s->Jp && s->Jr && s->Ju;
        if (ok && body < 0) fx_evaluate_marker(in, NULL, k);
    }
    if (!ok) {
        fx_instance_free(in);
        snprintf(message, message_size, "out of memory creating an instance");
        return FX_ERROR_MEMORY;
    }
    for (int b = 0; b < p->n_bodies; ++b) { /* System.modal_matrices */
        const fx_body *B = &p->bodies[b];
        int m = B->n_modes, first = B->offset + B->n_dof - m;
        for (int k = 0; k < m; ++k) {
            in->Kstiff[first + k] = B->K[k];
            for (int l = 0; l < m; ++l)
                in->Kdamp[(size_t)(first + k) * n + first + l] = B->D[k * m + l];
        }
    }
    fx_status st = fx_reset(in);
    if (st) {
        snprintf(message, message_size, "%s", in->message);
        fx_instance_free(in);
        return st;
    }
    *out = in;
    return FX_OK;
}

fx_status fx_set_solver(fx_instance *in, double step, double rho_inf, double newton_tol,
                        double tolerance, int keep_factors)
{
    if (!(isfinite(step) && step > 0))
        return fx_fail(in, FX_ERROR_ARGUMENT, "solver step %g s: it must be finite and > 0", step);
    if (!(rho_inf >= 0 && rho_inf <= 1))
        return fx_fail(in, FX_ERROR_ARGUMENT, "rho_inf %g: it must lie in [0, 1]", rho_inf);
    if (!(isfinite(newton_tol) && newton_tol > 0))
        return fx_fail(in, FX_ERROR_ARGUMENT, "Newton tolerance %g: it must be finite and > 0",
                       newton_tol);
    if (!(isfinite(tolerance) && tolerance >= 0))
        return fx_fail(in, FX_ERROR_ARGUMENT,
                       "error tolerance %g: it must be finite and >= 0 (0: fixed step)", tolerance);
    in->tolerance = tolerance;
    in->keep_factors = keep_factors != 0;
    in->h = in->h_max = step;
    in->rho_inf = rho_inf;
    in->newton_tol = newton_tol;
    fx_set_coefficients(in);
    in->factors_valid = 0;
    return FX_OK;
}

void fx_solver_settings(const fx_instance *in, double *step, double *rho_inf, double *newton_tol,
                        double *tolerance, int *keep_factors)
{
    *step = in->h_max;
    *rho_inf = in->rho_inf;
    *newton_tol = in->newton_tol;
    *tolerance = in->tolerance;
    *keep_factors = in->keep_factors;
}

fx_status fx_set_start_time(fx_instance *in, double t0)
{
    if (!isfinite(t0)) return fx_fail(in, FX_ERROR_ARGUMENT, "start time %g s is not finite", t0);
    if (in->state.has_q_eval) /* a state that has stepped (a restored initial one has not) */
        return fx_fail(in, FX_ERROR_ARGUMENT,
                       "the start time can be set only before the first step");
    in->state.t = t0;
    return fx_initial_accelerations(in);
}

fx_status fx_set_input(fx_instance *in, int k, double value)
{
    if (k < 0 || k >= in->plant->n_inputs)
        return fx_fail(in, FX_ERROR_ARGUMENT, "input index %d: the plant has %d inputs", k,
                       in->plant->n_inputs);
    if (!isfinite(value))
        return fx_fail(in, FX_ERROR_ARGUMENT, "input %s = %g rejected: inputs must be finite",
                       in->plant->input_names[k], value);
    in->inputs[k] = value;
    return FX_OK;
}

double fx_get_input(const fx_instance *in, int k)
{
    return k >= 0 && k < in->plant->n_inputs ? in->inputs[k] : NAN;
}

double fx_time(const fx_instance *in) { return in->state.t; }

fx_status fx_advance_to(fx_instance *in, double t_end)
{
    if (!isfinite(t_end))
        return fx_fail(in, FX_ERROR_ARGUMENT, "end time %g s is not finite", t_end);
    return fx_advance(in, t_end);
}

/* --- sensors (flexfmu/sim/plant.py, _sensor) ---------------------------------------------- */

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* System.energy: kinetic, gravitational, elastic (with springs) and total [J]. */
static double energy(fx_instance *in, int component)
{
    const fx_plant *p = in->plant;
    const double *q = in->state.q, *w = in->state.w, *g = p->gravity;
    int n = p->n;
    double kinetic = 0, gravity = 0, elastic = 0;
    fx_marker_states(in, q, 1);
    fx_mass_and_forces(in, q, NULL, in->state.t, in->inputs, in->M, NULL);
    for (int i = 0; i < n; ++i)
        for (int c = 0; c < n; ++c) kinetic += 0.5 * w[i] * in->M[(size_t)i * n + c] * w[c];
    for (int b = 0; b < p->n_bodies; ++b) {
        const fx_body *B = &p->bodies[b];
        const double *r = q + 12 * b + B->mode_offset, *A = r + 3, *a = r + 12;
        int m = B->n_modes;
        double S[3];
        for (int i = 0; i < 3; ++i) {
            S[i] = B->S0[i];
            for (int l = 0; l < m; ++l) S[i] += B->St[i * m + l] * a[l];
        }
        const double *rec = B->node_masses; /* and the node masses' foreshortening */
        for (int k = 0; k < B->n_node_masses; ++k, rec += fx_node_mass_floats((size_t)m)) {
            double u2[3], global[3];
            fx_foreshortening(p, q, b, rec + 4 + 3 * m, u2, global);
            for (int i = 0; i < 3; ++i) S[i] += rec[0] * u2[i];
        }
        for (int i = 0; i < 3; ++i)
            gravity -= g[i] * (B->mass * r[i] + A[i * 3] * S[0] + A[i * 3 + 1] * S[1] +
                               A[i * 3 + 2] * S[2]);
        for (int l = 0; l < m; ++l) elastic += 0.5 * a[l] * B->K[l] * a[l];
    }
    for (int k = 0; k < p->n_loads; ++k) {
        const fx_load *l = &p->loads[k];
        if (l->kind != FX_SPRING_DAMPER) continue;
        const double *pi = in->ms[l->marker_i].p, *pj = in->ms[l->marker_j].p;
        double d = sqrt((pj[0] - pi[0]) * (pj[0] - pi[0]) + (pj[1] - pi[1]) * (pj[1] - pi[1]) +
                        (pj[2] - pi[2]) * (pj[2] - pi[2])) -
                   l->data[2];
        elastic += 0.5 * l->data[0] * d * d;
    }
    double parts[4] = {kinetic, gravity, elastic, kinetic + gravity + elastic};
    return parts[component];
}

/* The acceleration of marker k along axis c: Jp w_dot + J_dot_p w, with J_dot_p by central
 * differences along w (plant.py, _acceleration); NAN if the index-1 solve fails. */
static double acceleration(fx_instance *in, int k, int c)
{
    const fx_plant *p = in->plant;
    int body = p->markers[k].body, n = p->n;
    if (body < 0) return 0.0;
    const double *q = in->state.q, *w = in->state.w;
    if (fx_index1(in, q, w, in->state.t, in->rhs)) return NAN;
    fx_marker_state *s = &in->ms[k];
    int nb = s->nb, o = p->bodies[body].offset;
    double eps = 1e-7, wmax = 1.0, a = 0;
    for (int i = 0; i < n; ++i) wmax = fmax(wmax, fabs(w[i]));
    eps /= wmax;
    for (int sign = 1; sign >= -1; sign -= 2) {
        for (int i = 0; i < n; ++i) in->dq[i] = sign * eps * w[i];
        fx_retract(p, q, in->dq, in->qtmp);
        fx_evaluate_marker(in, in->qtmp, k);
        for (int j = 0; j < nb; ++j) a += sign * s->Jp[c * nb + j] / (2 * eps) * w[o + j];
    }
    fx_evaluate_marker(in, q, k);
    for (int j = 0; j < nb; ++j) a += s->Jp[c * nb + j] * in->rhs[o + j];
    return a;
}

static double sensor_value(fx_instance *in, int k)
{
    const fx_plant *p = in->plant;
    const fx_sensor *s = &p->sensors[k];
    const double *q = in->state.q, *w = in->state.w;
    double pos[3];
    switch (s->kind) {
    case FX_S_POSITION:
    case FX_S_DISPLACEMENT: {
        fx_marker_position(p, q, s->a, pos);
        double value = pos[s->b] - (s->kind == FX_S_DISPLACEMENT ? s->data[0] : 0.0), u2[3], g[3];
        if (s->H) { /* the node's foreshortening, with stiffening */
            fx_foreshortening(p, q, p->markers[s->a].body, s->H, u2, g);
            value += g[s->b];
        }
        return value;
    }
    case FX_S_VELOCITY: {
        int body = p->markers[s->a].body;
        if (body < 0) return 0.0;
        fx_evaluate_marker(in, q, s->a);
        const fx_marker_state *ms = &in->ms[s->a];
        double v = 0;
        for (int c = 0; c < ms->nb; ++c)
            v += ms->Jp[s->b * ms->nb + c] * w[p->bodies[body].offset + c];
        return v;
    }
    case FX_S_NODE_DISPLACEMENT:
    case FX_S_MODAL:
    case FX_S_BEAM_STRESS:
    case FX_S_SHELL_STRESS:
    case FX_S_SOLID_STRESS: {
        const double *a = fx_body_modes(p, q, s->a);
        int m = p->bodies[s->a].n_modes;
        if (s->kind == FX_S_MODAL) return a[s->b];
        if (s->kind == FX_S_NODE_DISPLACEMENT) {
            double v = 0, u2[3], g[3];
            for (int l = 0; l < m; ++l) v += s->data[l] * a[l];
            if (s->H) {
                fx_foreshortening(p, q, s->a, s->H, u2, g);
                v += u2[s->b];
            }
            return v;
        }
        double sig[6]; /* (2 ends, 3) beam, (3) shell or (6) solid components */
        int rows = s->kind == FX_S_SHELL_STRESS ? 3 : 6;
        for (int r = 0; r < rows; ++r) {
            sig[r] = 0;
            for (int l = 0; l < m; ++l) sig[r] += s->data[r * m + l] * a[l];
        }
        if (s->kind == FX_S_SHELL_STRESS) /* plane-stress von Mises */
            return sqrt(sig[0] * sig[0] - sig[0] * sig[1] + sig[1] * sig[1] + 3 * sig[2] * sig[2]);
        if (s->kind == FX_S_SOLID_STRESS) { /* von Mises, Voigt xx yy zz xy yz xz */
            double d0 = sig[0] - sig[1], d1 = sig[1] - sig[2], d2 = sig[2] - sig[0];
            return sqrt((d0 * d0 + d1 * d1 + d2 * d2) / 2 +
                        3 * (sig[3] * sig[3] + sig[4] * sig[4] + sig[5] * sig[5]));
        }
        double e0 = fabs(sig[0]) + fabs(sig[1]) + fabs(sig[2]),
               e1 = fabs(sig[3]) + fabs(sig[4]) + fabs(sig[5]);
        return e0 > e1 ? e0 : e1;
    }
    case FX_S_JOINT_ANGLE:
    case FX_S_JOINT_RATE: {
        fx_evaluate_marker(in, q, s->a);
        fx_evaluate_marker(in, q, s->b);
        const fx_marker_state *si = &in->ms[s->a], *sj = &in->ms[s->b];
        if (s->kind == FX_S_JOINT_ANGLE) {
            double xi[3] = {si->C[0], si->C[3], si->C[6]}, yi[3] = {si->C[1], si->C[4], si->C[7]};
            double xj[3] = {sj->C[0], sj->C[3], sj->C[6]};
            return atan2(dot3(yi, xj), dot3(xi, xj));
        }
        double rel[3] = {0, 0, 0};
        int bi = p->markers[s->a].body, bj = p->markers[s->b].body;
        for (int r = 0; r < 3; ++r) {
            if (bj >= 0)
                for (int c = 0; c < sj->nb; ++c)
                    rel[r] += sj->Jr[r * sj->nb + c] * w[p->bodies[bj].offset + c];
            if (bi >= 0)
                for (int c = 0; c < si->nb; ++c)
                    rel[r] -= si->Jr[r * si->nb + c] * w[p->bodies[bi].offset + c];
        }
        double zi[3] = {si->C[2], si->C[5], si->C[8]};
        return dot3(zi, rel);
    }
    case FX_S_INPUT:
        return in->inputs[s->a];
    case FX_S_ENERGY:
        return energy(in, s->b);
    case FX_S_REACTION:
        return fx_index1(in, q, w, in->state.t, in->rhs) ? NAN : in->rhs[p->n + s->a];
    case FX_S_ACCELERATION:
        return acceleration(in, s->a, s->b);
    }
    return NAN;
}

fx_status fx_sensors(fx_instance *in, double *out)
{
    for (int k = 0; k < in->plant->n_sensors; ++k) out[k] = sensor_value(in, k);
    return FX_OK;
}

fx_status fx_sensor_value(fx_instance *in, int k, double *value)
{
    if (k < 0 || k >= in->plant->n_sensors)
        return fx_fail(in, FX_ERROR_ARGUMENT, "no sensor %d: the plant has %d", k,
                       in->plant->n_sensors);
    *value = sensor_value(in, k);
    return FX_OK;
}

double fx_constraint_residual(fx_instance *in)
{
    if (!in->plant->n_active) return 0.0;
    fx_marker_states(in, in->state.q, 1);
    fx_constraints(in, in->state.t, in->inputs, in->phi, NULL);
    double r = 0;
    for (int k = 0; k < in->plant->n_active; ++k) r = fmax(r, fabs(in->phi[k]));
    return r;
}

void fx_positions(const fx_instance *in, double *out)
{
    memcpy(out, in->state.q, in->q_size * sizeof(double));
}

void fx_velocities(const fx_instance *in, double *out)
{
    memcpy(out, in->state.w, (size_t)in->plant->n * sizeof(double));
}

/* DiscretePID.update (flexfmu/sim/pid.py): e_k, I_k = I_k-1 + h e_k, D_k with e_-1 = e_0. */
static double pid_update(fx_instance *in, double measurement)
{
    const fx_plant *p = in->plant;
    double e = p->reference - measurement;
    in->pid_integral += p->period * e;
    double previous = in->pid_has_previous ? in->pid_previous : e;
    in->pid_previous = e;
    in->pid_has_previous = 1;
    return p->kp * e + p->ki * in->pid_integral + p->kd * (e - previous) / p->period;
}

fx_status fx_run_events(fx_instance *in, const double *times, const int *flags, size_t n,
                        double *values, double *residuals, double *positions, size_t *rows)
{
    const fx_plant *p = in->plant;
    for (size_t k = 0; k < n; ++k) {
        fx_status st = fx_advance_to(in, times[k]);
        if (st) return st;
        if ((flags[k] & FX_EVENT_CONTROL) && p->has_controller)
            in->inputs[p->controller_output] =
                pid_update(in, sensor_value(in, p->controller_sensor));
        if (!(flags[k] & FX_EVENT_RECORD)) continue;
        size_t row = (*rows)++;
        fx_sensors(in, values + row * (size_t)p->n_sensors);
        if (residuals) residuals[row] = fx_constraint_residual(in);
        if (positions) fx_positions(in, positions + row * in->q_size);
    }
    return FX_OK;
}

/* --- state as a flat vector: t, h, q, w, w_dot, acc, lambda, held inputs, Newton rate and
 * age, q_eval flag and q_eval, inputs, PID integral, previous error and its flag ---------- */

size_t fx_state_size(const fx_instance *in)
{
    const fx_plant *p = in->plant;
    return 8 + 2 * in->q_size + 3 * (size_t)p->n + (size_t)p->n_active + 2 * (size_t)p->n_inputs;
}

typedef struct {
    double *at;
    size_t pos;
} cursor;

static void put(cursor *c, const double *v, size_t n)
{
    memcpy(c->at + c->pos, v, n * sizeof(double));
    c->pos += n;
}
static void take(cursor *c, double *v, size_t n)
{
    memcpy(v, c->at + c->pos, n * sizeof(double));
    c->pos += n;
}

fx_status fx_get_state(const fx_instance *in, double *out, size_t size)
{
    const fx_plant *p = in->plant;
    if (size != fx_state_size(in)) return FX_ERROR_ARGUMENT;
    const fx_state *s = &in->state;
    size_t n = (size_t)p->n;
    double scalars[] = {s->t, in->h};
    cursor c = {out, 0};
    put(&c, scalars, 2);
    put(&c, s->q, in->q_size);
    put(&c, s->w, n);
    put(&c, s->w_dot, n);
    put(&c, s->acc, n);
    put(&c, s->lam, (size_t)p->n_active);
    put(&c, s->held, (size_t)p->n_inputs);
    double newton[] = {s->newton_rate, (double)s->rate_age, (double)s->has_q_eval};
    put(&c, newton, 3);
    put(&c, s->q_eval, in->q_size);
    put(&c, in->inputs, (size_t)p->n_inputs);
    double pid[] = {in->pid_integral, in->pid_previous, (double)in->pid_has_previous};
    put(&c, pid, 3);
    (void)c;
    return FX_OK;
}

fx_status fx_set_state(fx_instance *in, const double *v, size_t size)
{
    const fx_plant *p = in->plant;
    if (size != fx_state_size(in))
        return fx_fail(in, FX_ERROR_ARGUMENT, "state of %zu values; this plant's has %zu", size,
                       fx_state_size(in));
    size_t n = (size_t)p->n,
           newton = 2 + in->q_size + 3 * n + (size_t)p->n_active + (size_t)p->n_inputs;
    for (size_t k = 0; k < size; ++k)
        if (k != newton && !isfinite(v[k])) /* the Newton rate may be NaN: not measured */
            return fx_fail(in, FX_ERROR_ARGUMENT, "state value %zu is not finite", k);
    if (!(v[1] > 0) || v[newton + 1] < 0 || v[newton + 1] != floor(v[newton + 1]) ||
        (v[newton + 2] != 0 && v[newton + 2] != 1) || (v[size - 1] != 0 && v[size - 1] != 1))
        return fx_fail(in, FX_ERROR_ARGUMENT,
                       "the state's step, counters or flags are out of range");
    fx_state *s = &in->state;
    cursor c = {(double *)v, 2};
    s->t = v[0];
    in->h = v[1];
    take(&c, s->q, in->q_size);
    take(&c, s->w, n);
    take(&c, s->w_dot, n);
    take(&c, s->acc, n);
    take(&c, s->lam, (size_t)p->n_active);
    take(&c, s->held, (size_t)p->n_inputs);
    s->newton_rate = v[c.pos];
    s->rate_age = (int)v[c.pos + 1];
    s->has_q_eval = v[c.pos + 2] != 0;
    c.pos += 3;
    take(&c, s->q_eval, in->q_size);
    take(&c, in->inputs, (size_t)p->n_inputs);
    in->pid_integral = v[c.pos];
    in->pid_previous = v[c.pos + 1];
    in->pid_has_previous = v[c.pos + 2] != 0;
    in->factors_valid = 0;
    in->eval_valid = 0;
    in->markers_at_eval = 0;
    return FX_OK;
}

void fx_get_counters(const fx_instance *in, fx_counters *counters) { *counters = in->counters; }
