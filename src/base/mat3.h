/* mat3.h: 3-vectors and row-major 3x3 rotation matrices (pure math, inline). */
#ifndef GS_SRC_MAT3_H
#define GS_SRC_MAT3_H

#include <math.h>
#include <string.h>

static inline void gs_m3_identity(double R[9])
{
    static const double I[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, I, sizeof I);
}

/* C = A B */
static inline void gs_m3_mul(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
    memcpy(C, T, sizeof T);
}

/* C = A^T B */
static inline void gs_m3_tmul(const double A[9], const double B[9], double C[9])
{
    double T[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            T[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
    memcpy(C, T, sizeof T);
}

/* y = R x */
static inline void gs_m3_apply(const double R[9], const double x[3], double y[3])
{
    double t0 = R[0] * x[0] + R[1] * x[1] + R[2] * x[2];
    double t1 = R[3] * x[0] + R[4] * x[1] + R[5] * x[2];
    double t2 = R[6] * x[0] + R[7] * x[1] + R[8] * x[2];
    y[0] = t0; y[1] = t1; y[2] = t2;
}

/* y = R^T x */
static inline void gs_m3_tapply(const double R[9], const double x[3], double y[3])
{
    double t0 = R[0] * x[0] + R[3] * x[1] + R[6] * x[2];
    double t1 = R[1] * x[0] + R[4] * x[1] + R[7] * x[2];
    double t2 = R[2] * x[0] + R[5] * x[1] + R[8] * x[2];
    y[0] = t0; y[1] = t1; y[2] = t2;
}

/* Rotation by angle a about the unit axis u (Rodrigues). */
static inline void gs_m3_axis_angle(const double u[3], double a, double R[9])
{
    double c = cos(a), s = sin(a), v = 1.0 - c;
    double x = u[0], y = u[1], z = u[2];
    R[0] = c + x * x * v;     R[1] = x * y * v - z * s; R[2] = x * z * v + y * s;
    R[3] = y * x * v + z * s; R[4] = c + y * y * v;     R[5] = y * z * v - x * s;
    R[6] = z * x * v - y * s; R[7] = z * y * v + x * s; R[8] = c + z * z * v;
}

/* OpenSim's orientation: body-fixed X-Y-Z rotation sequence, R = Rx(a0) Ry(a1) Rz(a2). */
static inline void gs_m3_from_xyz_body(const double a[3], double R[9])
{
    static const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    double Rx[9], Ry[9], Rz[9];
    gs_m3_axis_angle(ex, a[0], Rx);
    gs_m3_axis_angle(ey, a[1], Ry);
    gs_m3_axis_angle(ez, a[2], Rz);
    gs_m3_mul(Rx, Ry, R);
    gs_m3_mul(R, Rz, R);
}

static inline void gs_v3_cross(const double a[3], const double b[3], double c[3])
{
    double t0 = a[1] * b[2] - a[2] * b[1];
    double t1 = a[2] * b[0] - a[0] * b[2];
    double t2 = a[0] * b[1] - a[1] * b[0];
    c[0] = t0; c[1] = t1; c[2] = t2;
}

static inline double gs_v3_dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

#endif
