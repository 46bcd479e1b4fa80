/* The saddle-point systems of the method, [[A, J^T], [J, 0]] [x; y] = [f; g], with A
 * block-diagonal (one block per body) and symmetric positive definite: the mass matrix M
 * (index-1 accelerations) or M + E, E = gamma'/beta' D + K/beta' (the Newton iteration
 * matrix).
 *
 * Factored body by body. The bordered block K_b = [[A_b, J_b^T], [J_b, 0]] over the
 * constraint rows that touch body b is eliminated on A_b's pivots without square roots,
 * A_b = L_b D_b L_b^T: its rows then hold L_b^T and, beside it, D_b^-1 L_b^-1 J_b^T, and its
 * corner holds -J_b A_b^-1 J_b^T (the LDL^T factorization of a quasi-definite matrix:
 * Vanderbei, SIAM J. Optim. 5 (1995) 100-113). The corners add up to the constraints'
 * Schur complement S = J A^-1 J^T = L_S D_S L_S^T. Then y = S^-1 (J A^-1 f - g) and
 * x = A^-1 (f - J^T y), both through the bodies' factors. The cost grows with the bodies
 * and the constraint rows, not with the cube of all unknowns; no pivoting is needed, since
 * both A and S are positive definite when the constraints are independent.
 *
 * E lies in the modal rows and columns of each body, which come last in its block: the
 * factors of M and M + E share the rows above them. So the two are factored together:
 * K_b's rigid pivots once, then the modal pivots of K_b and of a copy with E added. The
 * Newton iteration matrix is always formed so, beside the factors of M at the same
 * positions, which the input jump of the next step then uses as they are.
 *
 * Where round-off leaves a pivot of A or S that is not positive (an ill-conditioned step:
 * light bodies, long steps, many constraints), the whole matrix is factored by LU with
 * partial pivoting instead, as the Python path factors it always. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "dot.h"
#include "kernel.h"

/* Pivots [from, to) of the square-root-free Cholesky elimination (A = L D L^T, Golub &
 * Van Loan, sec. 4.1.2) of the symmetric order x order matrix a, whose rows lie `stride`
 * apart (stride even; the upper triangle is read, the entries left of the diagonal are
 * scratch). The rows below a pivot are updated with its row as it stands,
 * a_ij -= (a_ki / d_k) a_kj; then the row is divided by d_k and 1 / d_k is kept on the
 * diagonal, so that the solves multiply. Without square roots a pivot waits on one
 * division only. The pivots are taken two at a time: the second one's row is updated by
 * the first, and then both update the rows below in one pass, two rows and two columns at
 * a time from an even column, so that no loop has a remainder (the same operations in the
 * same order as one pivot after the other, with half the loads and stores). The rows after
 * `to` are left with the Schur complement of the pivots taken. 0, or 1 if a pivot is not
 * positive. */
static int eliminate(double *a, int order, int stride, int from, int to)
{
    for (int k = from; k < to; k += 2) {
        int pair = k + 1 < to;
        double *rk = a + (size_t)k * stride, *rl = pair ? rk + stride : rk; /* il = 0: no part */
        if (!(rk[k] > 0.0)) return 1;
        double ik = 1.0 / rk[k], il = 0.0;
        if (pair) { /* row k + 1 by pivot k, then pivot k + 1 */
            double f = rk[k + 1] * ik;
            for (int j = k & ~1; j < stride; j += 2) {
                rl[j] -= f * rk[j];
                rl[j + 1] -= f * rk[j + 1];
            }
            if (!(rl[k + 1] > 0.0)) return 1;
            il = 1.0 / rl[k + 1];
        }
        int i = k + 1 + pair;
        for (; i + 1 < order; i += 2) {
            double *ri = a + (size_t)i * stride, *rn = ri + stride;
            double fi = rk[i] * ik, fn = rk[i + 1] * ik, gi = rl[i] * il, gn = rl[i + 1] * il;
            for (int j = i & ~1; j < stride; j += 2) {
                double a0 = rk[j], a1 = rk[j + 1], b0 = rl[j], b1 = rl[j + 1];
                ri[j] = ri[j] - fi * a0 - gi * b0;
                ri[j + 1] = ri[j + 1] - fi * a1 - gi * b1;
                rn[j] = rn[j] - fn * a0 - gn * b0;
                rn[j + 1] = rn[j + 1] - fn * a1 - gn * b1;
            }
        }
        if (i < order) {
            double *ri = a + (size_t)i * stride;
            ri[i] = ri[i] - (rk[i] * ik) * rk[i] - (rl[i] * il) * rl[i];
        }
        for (int j = k & ~1; j < stride; ++j) rk[j] *= ik; /* the rows divided by their pivots */
        rk[k] = ik;
        if (pair) {
            for (int j = k & ~1; j < stride; ++j) rl[j] *= il;
            rl[k + 1] = il;
        }
    }
    return 0;
}

/* L z = v over the pivots [0, to) of eliminate()'s factor (L unit lower, its rows those
 * of U = L^T), then z divided by D: into v[0, to); the products with z are taken from
 * v[to, order). v has `stride` entries, zero past the order. Two pivots a pass, as
 * eliminate() takes them: z_k, then z_k+1 from it, then both off the entries below in
 * pairs from the even index k (v[k], v[k + 1] among them are set after). */
static void forward(const double *U, int stride, int to, double *v)
{
    for (int k = 0; k < to; k += 2) {
        int pair = k + 1 < to;
        const double *rk = U + (size_t)k * stride, *rl = pair ? rk + stride : rk;
        double z0 = v[k], z1 = pair ? v[k + 1] - rk[k + 1] * z0 : 0.0;
        for (int i = k; i < stride; i += 2) {
            v[i] = v[i] - rk[i] * z0 - rl[i] * z1;
            v[i + 1] = v[i + 1] - rk[i + 1] * z0 - rl[i + 1] * z1;
        }
        v[k] = z0 * rk[k];
        if (pair) v[k + 1] = z1 * rl[k + 1];
    }
}

/* U z = v over the pivots [0, to) (U = L^T, unit upper), with v[to, order) given: z into
 * v[0, to). First every row's products with the given entries, then the triangle by
 * columns, two at a time (z_k, z_k-1 from it, then both off the rows above): so no load
 * of v waits on a store of it just made, as a sum along a row over the newest z would. */
static void backward(const double *U, int order, int stride, int to, double *v)
{
    for (int k = 0; k < to; ++k) v[k] -= fx_dot(U + (size_t)k * stride + to, v + to, order - to);
    for (int k = to - 1; k > 0; k -= 2) {
        double z1 = v[k], z0 = v[k - 1] - U[(size_t)(k - 1) * stride + k] * z1;
        v[k - 1] = z0;
        for (int i = 0; i < k - 1; ++i) {
            const double *ri = U + (size_t)i * stride;
            v[i] = v[i] - ri[k] * z1 - ri[k - 1] * z0;
        }
    }
}

/* The body of marker k (-1: ground). */
static int marker_body(const fx_plant *p, int k) { return k < 0 ? -1 : p->markers[k].body; }

/* The modal rows of body b's block start at r0 = n_dof - n_modes. */
static int first_modal(const fx_body *B) { return B->n_dof - B->n_modes; }

fx_status fx_saddle_init(fx_saddle *s, const fx_plant *p)
{
    memset(s, 0, sizeof *s);
    s->p = p;
    size_t nc = (size_t)p->n_active;
    s->rows = calloc((size_t)p->n_bodies * nc + 1, sizeof(int));
    s->n_rows = calloc((size_t)p->n_bodies + 1, sizeof(int));
    s->blocks = calloc((size_t)p->n_bodies + 1, sizeof(fx_bordered));
    if (!(s->rows && s->n_rows && s->blocks)) return FX_ERROR_MEMORY;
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
    size_t U = 0;
    int widest = 0;
    for (int b = 0; b < p->n_bodies; ++b) {
        fx_bordered *B = &s->blocks[b];
        B->order = p->bodies[b].n_dof + s->n_rows[b];
        B->stride = B->order + (B->order & 1);
        B->U = U;
        U += (size_t)B->order * B->stride;
        if (B->stride > widest) widest = B->stride;
    }
    s->stride_S = (int)nc + (int)(nc & 1);
    s->U = calloc(U + 1, sizeof(double));
    s->S = calloc(nc * (size_t)s->stride_S + 1, sizeof(double));
    s->v = calloc((size_t)widest + nc + 2, sizeof(double));
    if (!(s->U && s->S && s->v)) return FX_ERROR_MEMORY;
    s->y = s->v + widest;
    return FX_OK;
}

void fx_saddle_free(fx_saddle *s)
{
    free(s->lu);
    free(s->piv);
    free(s->U);
    free(s->S);
    free(s->v);
    free(s->rows);
    free(s->n_rows);
    free(s->blocks);
}

/* K_b from A's block of body b (its rows whole: the part left of the diagonal lands in
 * the scratch) and J's columns of it. */
static void border(const fx_saddle *s, int b, const double *A, const double *J, double *K)
{
    const fx_plant *p = s->p;
    const fx_bordered *B = &s->blocks[b];
    int n = p->n, o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = s->n_rows[b];
    const int *rows = s->rows + (size_t)b * p->n_active;
    memset(K, 0, (size_t)B->order * B->stride * sizeof(double));
    for (int i = 0; i < nb; ++i) {
        double *Ki = K + (size_t)i * B->stride;
        const double *Ai = A + (size_t)(o + i) * n + o;
        for (int j = 0; j < nb; ++j) Ki[j] = Ai[j];
    }
    for (int j = 0; j < t; ++j) {
        const double *Jj = J + (size_t)rows[j] * n + o;
        for (int i = 0; i < nb; ++i) K[(size_t)i * B->stride + nb + j] = Jj[i];
    }
}

/* Add K_b's corner, -J_b A_b^-1 J_b^T once its pivots are taken, to S (upper triangle). */
static void add_corner(fx_saddle *s, int b, const double *K)
{
    const fx_bordered *B = &s->blocks[b];
    int nb = s->p->bodies[b].n_dof, t = s->n_rows[b];
    const int *rows = s->rows + (size_t)b * s->p->n_active;
    for (int a = 0; a < t; ++a)
        for (int c = a; c < t; ++c)
            s->S[(size_t)rows[a] * s->stride_S + rows[c]] -=
                K[(size_t)(nb + a) * B->stride + nb + c];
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
    for (int i = 0; i < N; ++i) rhs[i] -= fx_dot(a + (size_t)i * N, rhs, i);
    for (int i = N - 1; i >= 0; --i)
        rhs[i] = (rhs[i] - fx_dot(a + (size_t)i * N + i + 1, rhs + i + 1, N - i - 1)) /
                 a[(size_t)i * N + i];
}

/* The block factors of [[A, J^T], [J, 0]] into s and, given d, of [[A + E, J^T], [J, 0]]
 * into d: K_b's rigid pivots once, then the modal pivots of K_b and of a copy with E added
 * to its modal rows, and the factors of each S. 0, or 1 if a pivot is not positive. */
static int block_factor(fx_saddle *s, fx_saddle *d, const double *A, const double *E,
                        const double *J)
{
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active, count = d ? 2 : 1;
    double *S[2] = {s->S, d ? d->S : NULL};
    for (int c = 0; c < count; ++c) memset(S[c], 0, (size_t)nc * s->stride_S * sizeof(double));
    for (int b = 0; b < p->n_bodies; ++b) {
        const fx_bordered *B = &s->blocks[b];
        int m = p->bodies[b].n_modes, r0 = first_modal(&p->bodies[b]);
        int nb = p->bodies[b].n_dof, first = p->bodies[b].offset + r0;
        double *K[2] = {s->U + B->U, d ? d->U + B->U : NULL};
        border(s, b, A, J, K[0]);
        if (eliminate(K[0], B->order, B->stride, 0, r0)) return 1;
        if (d) {
            memcpy(K[1], K[0], (size_t)B->order * B->stride * sizeof(double));
            for (int i = 0; i < m; ++i)
                for (int j = i; j < m; ++j)
                    K[1][(size_t)(r0 + i) * B->stride + r0 + j] +=
                        E[(size_t)(first + i) * n + first + j];
        }
        for (int c = 0; c < count; ++c)
            if (eliminate(K[c], B->order, B->stride, r0, nb)) return 1;
        add_corner(s, b, K[0]);
        if (d) add_corner(d, b, K[1]);
    }
    for (int c = 0; c < count && nc; ++c)
        if (eliminate(S[c], nc, s->stride_S, 0, nc)) return 1;
    return 0;
}

/* Factor [[A, J^T], [J, 0]] into s and, given d, [[A + E, J^T], [J, 0]] into d (the Newton
 * iteration matrix beside the index-1 one). Of the symmetric A (n, n) the bodies' diagonal
 * blocks are read, of E the upper triangles of their modal blocks (it is zero elsewhere);
 * J is (nc, n). By blocks, or where a pivot is not positive, whole. Returns 0, 2 if a matrix is
 * singular (dependent rows), 3 if memory is short. */
int fx_saddle_factor(fx_saddle *s, fx_saddle *d, const double *A, const double *E, const double *J)
{
    s->dense = 0;
    if (d) d->dense = 0;
    if (!block_factor(s, d, A, E, J)) return 0;
    /* a pivot not positive: s by blocks if it passes alone (as it is factored after a
     * restored state), else whole; d then whole */
    if (d && !block_factor(s, NULL, A, NULL, J)) return dense_factor(d, A, E, J);
    int failed = dense_factor(s, A, NULL, J);
    return failed || !d ? failed : dense_factor(d, A, E, J);
}

/* Solve with the factors; rhs = [f (n); g (nc)] is overwritten by [x; y]. */
void fx_saddle_solve(const fx_saddle *s, double *rhs)
{
    if (s->dense) {
        dense_solve(s, rhs);
        return;
    }
    const fx_plant *p = s->p;
    int nc = p->n_active;
    double *v = s->v, *y = s->y, *g = rhs + p->n;
    for (int r = 0; r < nc; ++r) y[r] = -g[r];
    for (int b = 0; b < p->n_bodies; ++b) { /* u = D^-1 L^-1 f; y = J A^-1 f - g */
        const fx_bordered *B = &s->blocks[b];
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = s->n_rows[b];
        const int *rows = s->rows + (size_t)b * nc;
        for (int i = 0; i < B->stride; ++i) v[i] = i < nb ? rhs[o + i] : 0.0;
        forward(s->U + B->U, B->stride, nb, v);
        for (int i = 0; i < nb; ++i) rhs[o + i] = v[i];
        for (int j = 0; j < t; ++j) y[rows[j]] -= v[nb + j];
    }
    if (nc) {
        if (s->stride_S > nc) y[nc] = 0.0;
        forward(s->S, s->stride_S, nc, y);
        backward(s->S, nc, s->stride_S, nc, y);
    }
    for (int b = 0; b < p->n_bodies; ++b) { /* x = L^-T (u - D^-1 L^-1 J^T y) */
        const fx_bordered *B = &s->blocks[b];
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = s->n_rows[b];
        const int *rows = s->rows + (size_t)b * nc;
        for (int i = 0; i < nb; ++i) v[i] = rhs[o + i];
        for (int j = 0; j < t; ++j) v[nb + j] = y[rows[j]];
        backward(s->U + B->U, B->order, B->stride, nb, v);
        for (int i = 0; i < nb; ++i) rhs[o + i] = v[i];
    }
    for (int r = 0; r < nc; ++r) g[r] = y[r];
}
