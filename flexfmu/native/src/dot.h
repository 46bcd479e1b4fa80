/* The dot product of the kernel's short loops, compiled into each file that sums along rows
 * (a function of its own in every one: a call into another file costs as much as a short
 * sum itself). */
#ifndef FLEXFMU_DOT_H
#define FLEXFMU_DOT_H

/* The sum of a[i] b[i] in two interleaved partial sums (two addition chains, not one). */
static double fx_dot(const double *a, const double *b, int n)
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

#endif
