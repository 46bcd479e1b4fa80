/* Small dense linear algebra: LU with partial pivoting (as LAPACK getrf/getrs) and 3 x 3
 * rotation helpers (flexfmu/mbs/rotations.py). */
#include <math.h>

#include "kernel.h"

/* In-place LU of the n x n row-major a with row pivoting; returns 0, or 1 if singular. */
int fx_lu_factor(double *a, int n, int *pivots)
{
    for (int k = 0; k < n; ++k) {
        int p = k;
        double best = fabs(a[k * n + k]);
        for (int i = k + 1; i < n; ++i)
            if (fabs(a[i * n + k]) > best) { best = fabs(a[i * n + k]); p = i; }
        pivots[k] = p;
        if (best == 0.0) return 1;
        if (p != k)
            for (int j = 0; j < n; ++j) { double t = a[k * n + j]; a[k * n + j] = a[p * n + j]; a[p * n + j] = t; }
        double inv = 1.0 / a[k * n + k];
        for (int i = k + 1; i < n; ++i) {
            double l = a[i * n + k] * inv;
            a[i * n + k] = l;
            if (l == 0.0) continue;
            double *ri = a + i * n, *rk = a + k * n;
            for (int j = k + 1; j < n; ++j) ri[j] -= l * rk[j];
        }
    }
    return 0;
}

/* Solve with the factors of fx_lu_factor; b (n,) is overwritten by the solution. */
void fx_lu_solve(const double *lu, int n, const int *pivots, double *b)
{
    for (int k = 0; k < n; ++k)
        if (pivots[k] != k) { double t = b[k]; b[k] = b[pivots[k]]; b[pivots[k]] = t; }
    for (int i = 0; i < n; ++i) {
        double s = b[i];
        for (int j = 0; j < i; ++j) s -= lu[i * n + j] * b[j];
        b[i] = s;
    }
    for (int i = n - 1; i >= 0; --i) {
        double s = b[i];
        for (int j = i + 1; j < n; ++j) s -= lu[i * n + j] * b[j];
        b[i] = s / lu[i * n + i];
    }
}

void fx_skew(const double *v, double *S)
{
    S[0] = 0.0;   S[1] = -v[2]; S[2] = v[1];
    S[3] = v[2];  S[4] = 0.0;   S[5] = -v[0];
    S[6] = -v[1]; S[7] = v[0];  S[8] = 0.0;
}

void fx_cross(const double *a, const double *b, double *out)
{
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    out[0] = x; out[1] = y; out[2] = z;
}

void fx_mat3_mul(const double *a, const double *b, double *out)
{
    double t[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            t[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
    for (int k = 0; k < 9; ++k) out[k] = t[k];
}

/* exp(skew(theta)) by Rodrigues' formula, with the series near 0. */
void fx_expm_so3(const double *theta, double *R)
{
    double t2 = theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2], a, b, S[9], S2[9];
    if (t2 < 1e-12) { a = 1.0 - t2 / 6.0; b = 0.5 - t2 / 24.0; }
    else { double t = sqrt(t2); a = sin(t) / t; b = (1.0 - cos(t)) / t2; }
    fx_skew(theta, S);
    fx_mat3_mul(S, S, S2);
    for (int k = 0; k < 9; ++k) R[k] = a * S[k] + b * S2[k];
    R[0] += 1.0; R[4] += 1.0; R[8] += 1.0;
}
