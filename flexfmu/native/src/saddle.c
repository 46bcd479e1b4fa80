/* The saddle-point systems of the method, [[A, J^T], [J, 0]] [x; y] = [f; g], with A
 * block-diagonal (one block per body) and symmetric positive definite: the mass matrix M
 * (index-1 accelerations) or M + gamma'/beta' D + K/beta' (the Newton iteration matrix).
 *
 * Factored by blocks: A_b = L_b L_b^T (Cholesky, stored as U_b = L_b^T), W_b = L_b^-1 J_b^T
 * over the constraint rows that touch body b, and the Schur complement
 * S = J A^-1 J^T = sum_b W_b^T W_b = L_S L_S^T. Then u = L^-1 f, y = S^-1 (W^T u - g),
 * x = L^-T (u - W y). The cost grows with the bodies
 * and the constraint rows, not with the cube of all unknowns; no pivoting is needed, since
 * both A and S are positive definite when the constraints are independent. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "kernel.h"

/* In-place Cholesky A = U^T U of the n x n row-major a (upper triangle read and
 * overwritten by U), row by row with dot products. 0, or 1 if not positive definite. */
static int cholesky(double *a, int n)
{
    for (int i = 0; i < n; ++i) {
        double *ri = a + (size_t)i * n;
        for (int j = i; j < n; ++j) {
            double s = ri[j];
            for (int k = 0; k < i; ++k) s -= a[(size_t)k * n + i] * a[(size_t)k * n + j];
            if (j == i) {
                if (!(s > 0.0)) return 1;
                ri[i] = sqrt(s);
            } else {
                ri[j] = s / ri[i];
            }
        }
    }
    return 0;
}

/* U^T z = b in place (U upper, n x n): column by column, contiguous in U's rows. */
static void forward(const double *U, int n, double *b)
{
    for (int k = 0; k < n; ++k) {
        const double *rk = U + (size_t)k * n;
        double z = b[k] / rk[k];
        b[k] = z;
        for (int i = k + 1; i < n; ++i) b[i] -= rk[i] * z;
    }
}

/* U z = b in place. */
static void backward(const double *U, int n, double *b)
{
    for (int i = n - 1; i >= 0; --i) {
        const double *ri = U + (size_t)i * n;
        double s = b[i];
        for (int k = i + 1; k < n; ++k) s -= ri[k] * b[k];
        b[i] = s / ri[i];
    }
}

static double dot(const double *a, const double *b, int n)
{
    double s = 0;
    for (int i = 0; i < n; ++i) s += a[i] * b[i];
    return s;
}

fx_status fx_saddle_init(fx_saddle *s, const fx_plant *p)
{
    memset(s, 0, sizeof *s);
    s->p = p;
    size_t blocks = 0, nc = (size_t)p->n_active;
    for (int b = 0; b < p->n_bodies; ++b) blocks += (size_t)p->bodies[b].n_dof * p->bodies[b].n_dof;
    s->L = calloc(blocks + 1, sizeof(double));
    s->W = calloc((size_t)p->n * nc + 1, sizeof(double));
    s->S = calloc(nc * nc + 1, sizeof(double));
    s->rows = calloc((size_t)p->n_bodies * nc + 1, sizeof(int));
    s->n_rows = calloc((size_t)p->n_bodies + 1, sizeof(int));
    s->u = calloc((size_t)p->n + nc + 1, sizeof(double));
    return s->L && s->W && s->S && s->rows && s->n_rows && s->u ? FX_OK : FX_ERROR_MEMORY;
}

void fx_saddle_free(fx_saddle *s)
{
    free(s->L);
    free(s->W);
    free(s->S);
    free(s->rows);
    free(s->n_rows);
    free(s->u);
}

/* Factor with A (n, n), of which the upper triangles of the bodies' diagonal blocks are
 * read, and J (nc, n).
 * Returns 0, 1 if a block of A is not positive definite, 2 if S is not (dependent rows). */
int fx_saddle_factor(fx_saddle *s, const double *A, const double *J)
{
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active;
    double *L = s->L, *W = s->W;
    memset(s->S, 0, (size_t)nc * nc * sizeof(double));
    for (int b = 0; b < p->n_bodies; ++b) {
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = 0;
        int *rows = s->rows + (size_t)b * nc;
        for (int i = 0; i < nb; ++i)
            memcpy(L + (size_t)i * nb, A + (size_t)(o + i) * n + o, (size_t)nb * sizeof(double));
        if (cholesky(L, nb)) return 1;
        for (int r = 0; r < nc; ++r) { /* the rows of J that touch body b */
            const double *Jr = J + (size_t)r * n + o;
            int touches = 0;
            for (int i = 0; i < nb && !touches; ++i) touches = Jr[i] != 0.0;
            if (touches) rows[t++] = r;
        }
        s->n_rows[b] = t;
        for (int j = 0; j < t; ++j) { /* W_b^T (t, nb): rows L_b^-1 J_r^T */
            memcpy(W + (size_t)j * nb, J + (size_t)rows[j] * n + o, (size_t)nb * sizeof(double));
            forward(L, nb, W + (size_t)j * nb);
        }
        for (int a = 0; a < t; ++a) /* S += W_b^T W_b (upper triangle) */
            for (int c = a; c < t; ++c)
                s->S[(size_t)rows[a] * nc + rows[c]] +=
                    dot(W + (size_t)a * nb, W + (size_t)c * nb, nb);
        L += (size_t)nb * nb;
        W += (size_t)nb * t;
    }
    return nc && cholesky(s->S, nc) ? 2 : 0;
}

/* Solve with the factors; rhs = [f (n); g (nc)] is overwritten by [x; y]. */
void fx_saddle_solve(const fx_saddle *s, double *rhs)
{
    const fx_plant *p = s->p;
    int n = p->n, nc = p->n_active;
    double *y = s->u, *g = rhs + n;
    const double *L = s->L, *W = s->W;
    for (int r = 0; r < nc; ++r) y[r] = -g[r];
    for (int b = 0; b < p->n_bodies; ++b) { /* u = L^-1 f; y = W^T u - g */
        int o = p->bodies[b].offset, nb = p->bodies[b].n_dof, t = s->n_rows[b];
        const int *rows = s->rows + (size_t)b * nc;
        forward(L, nb, rhs + o);
        for (int j = 0; j < t; ++j) y[rows[j]] += dot(W + (size_t)j * nb, rhs + o, nb);
        L += (size_t)nb * nb;
        W += (size_t)nb * t;
    }
    if (nc) {
        forward(s->S, nc, y);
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
