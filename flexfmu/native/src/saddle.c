/* The saddle-point systems of the method, [[A, J^T], [J, 0]] [x; y] = [f; g], with A
 * block-diagonal (one block per body) and symmetric positive definite: the mass matrix M
 * (index-1 accelerations) or M + E, E = gamma'/beta' D + K/beta' (the Newton iteration
 * matrix).
 *
 * Factored by blocks: A_b = L_b L_b^T (Cholesky, stored as U_b = L_b^T), W_b = L_b^-1 J_b^T
 * over the constraint rows that touch body b, and the Schur complement
 * S = J A^-1 J^T = sum_b W_b^T W_b = L_S L_S^T. Then u = L^-1 f, y = S^-1 (W^T u - g),
 * x = L^-T (u - W y). The cost grows with the bodies and the constraint rows, not with the
 * cube of all unknowns; no pivoting is needed, since both A and S are positive definite
 * when the constraints are independent.
 *
 * E lies in the modal rows and columns of each body, which come last in its block: the
 * factors of M and M + E share the rows above them. So each factorization keeps the part of
 * the elimination that reaches the modal rows (the trailing Schur complement and the
 * partial W), and fx_saddle_shift factors [[M + E, J^T], [J, 0]] from there. The Newton
 * iteration matrix is always formed so, from the factors of M at the same positions, which
 * the input jump of the next step then uses as they are.
 *
 * Where round-off leaves a pivot of A or S that is not positive (an ill-conditioned step:
 * light bodies, long steps, many constraints), the whole matrix is factored by LU with
 * partial pivoting instead, as the Python path factors it always. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

/* Rows [from, to) of the in-place right-looking Cholesky A = U^T U of the n x n row-major a
 * (upper triangle read and overwritten by U; its diagonal holds 1 / U_kk, so that the
 * solves multiply): row k of U, then its outer product taken from the rows below, two rows
 * at a time along contiguous rows. 0, or 1 if not positive definite. */
static int cholesky_rows(double *a, int n, int from, int to)
{
    for (int k = from; k < to; ++k) {
        double *rk = a + (size_t)k * n;
        if (!(rk[k] > 0.0)) return 1;
        double inv = 1.0 / sqrt(rk[k]);
        rk[k] = inv;
        for (int j = k + 1; j < n; ++j) rk[j] *= inv;
        int i = k + 1;
        for (; i + 1 < n; i += 2) {
            double *ri = a + (size_t)i * n, *rn = ri + n, f = rk[i], g = rk[i + 1];
            ri[i] -= f * rk[i];
            for (int j = i + 1; j < n; ++j) {
                double r = rk[j];
                ri[j] -= f * r;
                rn[j] -= g * r;
            }
        }
        if (i < n) a[(size_t)i * n + i] -= rk[i] * rk[i];
    }
    return 0;
}

/* Columns [from, to) of U^T z = b in place (U upper, n x n, 1 / U_kk on its diagonal),
 * contiguous in U's rows. */
static void forward_rows(const double *U, int n, double *b, int from, int to)
{
    for (int k = from; k < to; ++k) {
        const double *rk = U + (size_t)k * n;
        double z = b[k] * rk[k];
        b[k] = z;
        for (int i = k + 1; i < n; ++i) b[i] -= rk[i] * z;
    }
}

/* The sum of a[i] b[i] in two interleaved partial sums (two addition chains, not one). */
static double dot(const double *a, const double *b, int n)
{
    double s0 = 0, s1 = 0;
    int i = 0;
    for (; i + 1 < n; i += 2) {
        s0 += a[i] * b[i];
        s1 += a[i + 1] * b[i + 1];
    }
    if (i < n) s0 += a[i] * b[i];
    return s0 + s1;
}

/* U z = b in place. */
static void backward(const double *U, int n, double *b)
{
    for (int i = n - 1; i >= 0; --i) {
        const double *ri = U + (size_t)i * n;
        b[i] = (b[i] - dot(ri + i + 1, b + i + 1, n - i - 1)) * ri[i];
    }
}

/* The body of marker k (-1: ground). */
static int marker_body(const fx_plant *p, int k) { return k < 0 ? -1 : p->markers[k].body; }

fx_status fx_saddle_init(fx_saddle *s, const fx_plant *p)
{
    memset(s, 0, sizeof *s);
    s->p = p;
    size_t blocks = 0, modal = 0, nc = (size_t)p->n_active;
    for (int b = 0; b < p->n_bodies; ++b) {
        size_t nb = (size_t)p->bodies[b].n_dof, m = (size_t)p->bodies[b].n_modes;
        blocks += nb * nb;
        modal += m * m;
    }
    s->L = calloc(blocks + 1, sizeof(double));
    s->T = calloc(modal + 1, sizeof(double));
    s->W = calloc((size_t)p->n * nc + 1, sizeof(double));
    s->Wpart = calloc((size_t)p->n * nc + 1, sizeof(double));
    s->S = calloc(nc * nc + 1, sizeof(double));
    s->rows = calloc((size_t)p->n_bodies * nc + 1, sizeof(int));
    s->n_rows = calloc((size_t)p->n_bodies + 1, sizeof(int));
    s->u = calloc((size_t)p->n + nc + 1, sizeof(double));
    if (!(s->L && s->T && s->W && s->Wpart && s->S && s->rows && s->n_rows && s->u))
        return FX_ERROR_MEMORY;
    /* the rows that touch body b: those of the joints with a marker on it */
    for (int r = 0; r < p->n_active; ++r)
        for (int k = 0; k < p->n_joints; ++k) {
            const fx_joint *j = &p->joints[k];
            if (p->active_rows[r] < j->first_row || p->active_rows[r] >= j->first_row + j->n_rows)
                continue;
            int bi = marker_body(p, j->marker_i), bj = marker_body(p, j->marker_j);
            for (int b = 0; b < p->n_bodies; ++b)
                if (b == bi || b == bj) s->rows[(size_t)b * nc + s->n_rows[b]++] = r;
        }
    return FX_OK;
}

void fx_saddle_free(fx_saddle *s)
{
    free(s->lu);
    free(s->piv);
    free(s->L);
    free(s->T);
    free(s->W);
    free(s->Wpart);
    free(s->S);
    free(s->rows);
    free(s->n_rows);
    free(s->u);
}

/* The modal rows of body b's block start at r0 = n_dof - n_modes. */
static int first_modal(const fx_body *B) { return B->n_dof - B->n_modes; }

/* Factor L's block nb from row r0 on, W's rows from column r0 on (W and Wpart at body b),
 * and add the body's W_b^T W_b to S. */
static int finish_body(fx_saddle *s, int b, double *L, double *W)
{
    const fx_plant *p = s->p;
    int nc = p->n_active, nb = p->bodies[b].n_dof, r0 = first_modal(&p->bodies[b]);
    int t = s->n_rows[b];
    const int *rows = s->rows + (size_t)b * nc;
    if (cholesky_rows(L, nb, r0, nb)) return 1;
    for (int j = 0; j < t; ++j) forward_rows(L, nb, W + (size_t)j * nb, r0, nb);
    for (int a = 0; a < t; ++a) /* S += W_b^T W_b (upper triangle) */
        for (int c = a; c < t; ++c)
            s->S[(size_t)rows[a] * nc + rows[c]] += dot(W + (size_t)a * nb, W + (size_t)c * nb, nb);
    return 0;
}

/* [[A + E, J^T], [J, 0]] (the upper triangles of A's and E's body blocks; E NULL: none)
 * factored whole by LU with partial pivoting (Golub & Van Loan, sec. 3.4) into s->lu, s->piv.
 * 0, 2 if singular, 3 if the memory is not there. */
static int dense_factor(fx_saddle *s, const double *A, const double *E, const double *J)
{
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active, N = n + nc;
    if (!s->lu) s->lu = malloc((size_t)N * N * sizeof(double));
    if (!s->piv) s->piv = malloc((size_t)N * sizeof(int));
    if (!s->lu || !s->piv) return 3;
    double *a = s->lu;
    memset(a, 0, (size_t)N * N * sizeof(double));
    for (int b = 0; b < p->n_bodies; ++b) {
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof;
        for (int i = o; i < o + nb; ++i)
            for (int j = i; j < o + nb; ++j) {
                double v = A[(size_t)i * n + j] + (E ? E[(size_t)i * n + j] : 0.0);
                a[(size_t)i * N + j] = a[(size_t)j * N + i] = v;
            }
    }
    for (int r = 0; r < nc; ++r)
        for (int c = 0; c < n; ++c)
            a[(size_t)(n + r) * N + c] = a[(size_t)c * N + n + r] = J[(size_t)r * n + c];
    for (int k = 0; k < N; ++k) {
        int m = k;
        for (int i = k + 1; i < N; ++i)
            if (fabs(a[(size_t)i * N + k]) > fabs(a[(size_t)m * N + k])) m = i;
        s->piv[k] = m;
        if (a[(size_t)m * N + k] == 0.0) return 2;
        if (m != k)
            for (int j = 0; j < N; ++j) {
                double t = a[(size_t)k * N + j];
                a[(size_t)k * N + j] = a[(size_t)m * N + j];
                a[(size_t)m * N + j] = t;
            }
        double *rk = a + (size_t)k * N;
        for (int i = k + 1; i < N; ++i) {
            double *ri = a + (size_t)i * N, f = ri[k] /= rk[k];
            if (f != 0.0)
                for (int j = k + 1; j < N; ++j) ri[j] -= f * rk[j];
        }
    }
    s->dense = 1;
    return 0;
}

/* Solve with the whole matrix's LU factors; rhs (n + nc) overwritten. */
static void dense_solve(const fx_saddle *s, double *rhs)
{
    int N = s->p->n + s->p->n_active;
    const double *a = s->lu;
    for (int k = 0; k < N; ++k) {
        int m = s->piv[k];
        double t = rhs[k];
        rhs[k] = rhs[m];
        rhs[m] = t;
    }
    for (int i = 0; i < N; ++i) rhs[i] -= dot(a + (size_t)i * N, rhs, i);
    for (int i = N - 1; i >= 0; --i)
        rhs[i] = (rhs[i] - dot(a + (size_t)i * N + i + 1, rhs + i + 1, N - i - 1)) /
                 a[(size_t)i * N + i];
}

/* The block factorization: 0, or 1 if a block of A, 2 if S, is not positive definite. */
static int block_factor(fx_saddle *s, const double *A, const double *J)
{
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active;
    double *L = s->L, *W = s->W, *T = s->T, *Wpart = s->Wpart;
    memset(s->S, 0, (size_t)nc * nc * sizeof(double));
    for (int b = 0; b < p->n_bodies; ++b) {
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, m = p->bodies[b].n_modes;
        int r0 = nb - m, t = s->n_rows[b];
        const int *rows = s->rows + (size_t)b * nc;
        for (int i = 0; i < nb; ++i)
            memcpy(L + (size_t)i * nb, A + (size_t)(o + i) * n + o, (size_t)nb * sizeof(double));
        if (cholesky_rows(L, nb, 0, r0)) return 1;
        for (int i = 0; i < m; ++i) /* the Schur complement the modal rows are left with */
            memcpy(T + (size_t)i * m, L + (size_t)(r0 + i) * nb + r0, (size_t)m * sizeof(double));
        for (int j = 0; j < t; ++j) { /* W_b^T (t, nb): rows L_b^-1 J_r^T */
            double *Wj = W + (size_t)j * nb;
            memcpy(Wj, J + (size_t)rows[j] * n + o, (size_t)nb * sizeof(double));
            forward_rows(L, nb, Wj, 0, r0);
            memcpy(Wpart + (size_t)j * m, Wj + r0, (size_t)m * sizeof(double));
        }
        if (finish_body(s, b, L, W)) return 1;
        L += (size_t)nb * nb;
        W += (size_t)nb * t;
        T += (size_t)m * m;
        Wpart += (size_t)m * t;
    }
    return nc && cholesky_rows(s->S, nc, 0, nc) ? 2 : 0;
}

/* Factor with A (n, n), of which the upper triangles of the bodies' diagonal blocks are
 * read, and J (nc, n): by blocks, or where a pivot is not positive, whole.
 * Returns 0, 2 if the matrix is singular (dependent rows), 3 if memory is short. */
int fx_saddle_factor(fx_saddle *s, const double *A, const double *J)
{
    s->dense = 0;
    return block_factor(s, A, J) ? dense_factor(s, A, NULL, J) : 0;
}

/* The block factors of [[A + E, J^T], [J, 0]] into d from those of [[A, J^T], [J, 0]] in
 * s, as block_factor returns. */
static int block_shift(fx_saddle *d, const fx_saddle *s, const double *E)
{
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active;
    double *L = d->L, *W = d->W;
    const double *T = s->T, *Wpart = s->Wpart;
    memset(d->S, 0, (size_t)nc * nc * sizeof(double));
    for (int b = 0; b < p->n_bodies; ++b) {
        int nb = p->bodies[b].n_dof, m = p->bodies[b].n_modes, r0 = nb - m, t = s->n_rows[b];
        int first = p->bodies[b].offset + r0;
        size_t block = (size_t)nb * nb, offset = (size_t)(L - d->L);
        memcpy(L, s->L + offset, block * sizeof(double));
        for (int i = 0; i < m; ++i)
            for (int j = i; j < m; ++j)
                L[(size_t)(r0 + i) * nb + r0 + j] =
                    T[(size_t)i * m + j] + E[(size_t)(first + i) * n + first + j];
        for (int j = 0; j < t; ++j) {
            double *Wj = W + (size_t)j * nb;
            memcpy(Wj, s->W + (size_t)(W - d->W) + (size_t)j * nb, (size_t)r0 * sizeof(double));
            memcpy(Wj + r0, Wpart + (size_t)j * m, (size_t)m * sizeof(double));
        }
        if (finish_body(d, b, L, W)) return 1;
        L += block;
        W += (size_t)nb * t;
        T += (size_t)m * m;
        Wpart += (size_t)m * t;
    }
    return nc && cholesky_rows(d->S, nc, 0, nc) ? 2 : 0;
}

/* The factors of [[A + E, J^T], [J, 0]] into d, from those of [[A, J^T], [J, 0]] in s (or,
 * where those are whole or a pivot is not positive, from A, E and J); E (n, n) is read in
 * the modal blocks of the bodies only (it is zero elsewhere). Returns as fx_saddle_factor. */
int fx_saddle_shift(fx_saddle *d, const fx_saddle *s, const double *A, const double *E,
                    const double *J)
{
    d->dense = 0;
    return s->dense || block_shift(d, s, E) ? dense_factor(d, A, E, J) : 0;
}

/* Solve with the factors; rhs = [f (n); g (nc)] is overwritten by [x; y]. */
void fx_saddle_solve(const fx_saddle *s, double *rhs)
{
    if (s->dense) {
        dense_solve(s, rhs);
        return;
    }
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active;
    double *y = s->u, *g = rhs + n;
    const double *L = s->L, *W = s->W;
    for (int r = 0; r < nc; ++r) y[r] = -g[r];
    for (int b = 0; b < p->n_bodies; ++b) { /* u = L^-1 f; y = W^T u - g */
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = s->n_rows[b];
        const int *rows = s->rows + (size_t)b * nc;
        forward_rows(L, nb, rhs + o, 0, nb);
        for (int j = 0; j < t; ++j) y[rows[j]] += dot(W + (size_t)j * nb, rhs + o, nb);
        L += (size_t)nb * nb;
        W += (size_t)nb * t;
    }
    if (nc) {
        forward_rows(s->S, nc, y, 0, nc);
        backward(s->S, nc, y);
    }
    L = s->L;
    W = s->W;
    for (int b = 0; b < p->n_bodies; ++b) { /* x = L^-T (u - W y) */
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = s->n_rows[b];
        const int *rows = s->rows + (size_t)b * nc;
        for (int j = 0; j < t; ++j) {
            const double *Wj = W + (size_t)j * nb;
            double yj = y[rows[j]];
            for (int i = 0; i < nb; ++i) rhs[o + i] -= Wj[i] * yj;
        }
        backward(L, nb, rhs + o);
        L += (size_t)nb * nb;
        W += (size_t)nb * t;
    }
    memcpy(g, y, (size_t)nc * sizeof(double));
}
