/* The compiled floor of a plant step: a 21 x 21 dense LU with partial pivoting and one
 * solve (P3's unknowns and multipliers as one system), and a solve with the factors reused,
 * each repeated COUNT times. Prints "lu_solve <s> solve <s>", seconds per call, best of
 * REPEATS. Used by benchmarks/cosimulation.py. */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#define N 21
#define COUNT 10000
#define REPEATS 7

static double seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* a = L U in place (row-major), piv the row order; 0, or 1 if singular. */
static int lu(double *a, int *piv)
{
    for (int i = 0; i < N; ++i) piv[i] = i;
    for (int k = 0; k < N; ++k) {
        int p = k;
        for (int i = k + 1; i < N; ++i)
            if (fabs(a[i * N + k]) > fabs(a[p * N + k])) p = i;
        if (a[p * N + k] == 0.0) return 1;
        if (p != k) {
            for (int j = 0; j < N; ++j) {
                double t = a[k * N + j];
                a[k * N + j] = a[p * N + j];
                a[p * N + j] = t;
            }
            int t = piv[k];
            piv[k] = piv[p];
            piv[p] = t;
        }
        for (int i = k + 1; i < N; ++i) {
            double f = a[i * N + k] /= a[k * N + k];
            for (int j = k + 1; j < N; ++j) a[i * N + j] -= f * a[k * N + j];
        }
    }
    return 0;
}

static void solve(const double *a, const int *piv, const double *b, double *x)
{
    for (int i = 0; i < N; ++i) {
        double s = b[piv[i]];
        for (int j = 0; j < i; ++j) s -= a[i * N + j] * x[j];
        x[i] = s;
    }
    for (int i = N - 1; i >= 0; --i) {
        double s = x[i];
        for (int j = i + 1; j < N; ++j) s -= a[i * N + j] * x[j];
        x[i] = s / a[i * N + i];
    }
}

int main(void)
{
    static double a0[N * N], a[N * N], b[N], x[N];
    int piv[N];
    unsigned s = 12345;
    for (int i = 0; i < N * N; ++i) {
        s = s * 1103515245u + 12345u;
        a0[i] = (double)(s >> 16 & 0x7fff) / 32768.0 - 0.5;
    }
    for (int i = 0; i < N; ++i) {
        a0[i * N + i] += N;
        b[i] = 1.0;
    }
    double best_lu = 1e9, best_solve = 1e9, check = 0;
    for (int r = 0; r < REPEATS; ++r) {
        double t0 = seconds();
        for (int k = 0; k < COUNT; ++k) {
            memcpy(a, a0, sizeof a);
            a[k % N] += 1e-9; /* not the same matrix twice */
            if (lu(a, piv)) return 1;
            solve(a, piv, b, x);
            check += x[0];
        }
        double t1 = seconds();
        for (int k = 0; k < COUNT; ++k) {
            b[k % N] += 1e-9;
            solve(a, piv, b, x);
            check += x[0];
        }
        double t2 = seconds();
        if (t1 - t0 < best_lu) best_lu = t1 - t0;
        if (t2 - t1 < best_solve) best_solve = t2 - t1;
    }
    printf("lu_solve %.4g solve %.4g check %.6g\n", best_lu / COUNT, best_solve / COUNT, check);
    return 0;
}
