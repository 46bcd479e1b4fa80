/* 3 x 3 rotation helpers (flexfmu/mbs/rotations.py). */
#include <math.h>

#include "kernel.h"

void fx_skew(const double *v, double *S)
{
    S[0] = 0.0;
    S[1] = -v[2];
    S[2] = v[1];
    S[3] = v[2];
    S[4] = 0.0;
    S[5] = -v[0];
    S[6] = -v[1];
    S[7] = v[0];
    S[8] = 0.0;
}

void fx_cross(const double *a, const double *b, double *out)
{
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2],
           z = a[0] * b[1] - a[1] * b[0];
    out[0] = x;
    out[1] = y;
    out[2] = z;
}

void fx_mat3_mul(const double *a, const double *b, double *out)
{
    double t[9];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            t[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
    for (int k = 0; k < 9; ++k) out[k] = t[k];
}

/* out = A v and out = A^T v for a row-major 3 x 3 A (out may not alias v). */
void fx_mat3_vec(const double *A, const double *v, double *out)
{
    for (int i = 0; i < 3; ++i)
        out[i] = A[i * 3] * v[0] + A[i * 3 + 1] * v[1] + A[i * 3 + 2] * v[2];
}

void fx_mat3_tvec(const double *A, const double *v, double *out)
{
    for (int i = 0; i < 3; ++i) out[i] = A[i] * v[0] + A[3 + i] * v[1] + A[6 + i] * v[2];
}

/* A symmetric 3 x 3 matrix (row-major, 9) packed in 6 as xx, yy, zz, xy, xz, yz, and back. */
void fx_pack_sym3(const double *full, double *packed)
{
    static const int from[6] = {0, 4, 8, 1, 2, 5};
    for (int e = 0; e < 6; ++e) packed[e] = full[from[e]];
}

void fx_unpack_sym3(const double *packed, double *full)
{
    static const int from[9] = {0, 3, 4, 3, 1, 5, 4, 5, 2};
    for (int e = 0; e < 9; ++e) full[e] = packed[from[e]];
}

/* exp(skew(theta)) by Rodrigues' formula, with the series near 0. */
void fx_expm_so3(const double *theta, double *R)
{
    double t2 = theta[0] * theta[0] + theta[1] * theta[1] + theta[2] * theta[2], a, b, S[9], S2[9];
    if (t2 < 1e-12) {
        a = 1.0 - t2 / 6.0;
        b = 0.5 - t2 / 24.0;
    } else {
        double t = sqrt(t2);
        a = sin(t) / t;
        b = (1.0 - cos(t)) / t2;
    }
    fx_skew(theta, S);
    fx_mat3_mul(S, S, S2);
    for (int k = 0; k < 9; ++k) R[k] = a * S[k] + b * S2[k];
    R[0] += 1.0;
    R[4] += 1.0;
    R[8] += 1.0;
}
