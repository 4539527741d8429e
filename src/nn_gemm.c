/* nn_gemm.c: C += A B in float32, cache-blocked in plain C.
 *
 * The loop nest follows Goto & van de Geijn, "Anatomy of high-performance matrix
 * multiplication", ACM TOMS 34(3), 2008: a KC x NC panel of B and an MC x KC block of A
 * are packed into contiguous, zero-padded micro-panels, and a MR x NR register tile of C
 * is accumulated by a micro-kernel whose fixed-size loops the compiler turns into vector
 * FMAs. Every element of C is summed over k in the same order (KC blocks in turn, k
 * ascending inside a block) whatever the shapes of the other operands, so the result is
 * bitwise reproducible. */
#include "gaitsim/nn.h"

#include <stdlib.h>
#include <math.h>
#include <string.h>

#pragma GCC optimize("O3", "fp-contract=fast")

enum { MR = 6, NR = 16, KC = 256, MC = 96, NC = 2048 };

/* A as MR-row micro-panels: panel p holds rows p*MR.., stored k-major (MR floats per k). */
static void pack_a(int mc, int kc, const float *a, long rs, long cs, float *restrict out)
{
    for (int i0 = 0; i0 < mc; i0 += MR) {
        int mr = mc - i0 < MR ? mc - i0 : MR;
        for (int k = 0; k < kc; k++) {
            const float *src = a + (long)i0 * rs + (long)k * cs;
            for (int i = 0; i < mr; i++) out[i] = src[(long)i * rs];
            for (int i = mr; i < MR; i++) out[i] = 0.0f;
            out += MR;
        }
    }
}

/* B as NR-column micro-panels, stored k-major (NR floats per k). */
static void pack_b(int kc, int nc, const float *b, long rs, long cs, float *restrict out)
{
    for (int j0 = 0; j0 < nc; j0 += NR) {
        int nr = nc - j0 < NR ? nc - j0 : NR;
        if (cs == 1 && nr == NR) {
            for (int k = 0; k < kc; k++) {
                memcpy(out, b + (long)k * rs + j0, NR * sizeof(float));
                out += NR;
            }
            continue;
        }
        for (int k = 0; k < kc; k++) {
            const float *src = b + (long)k * rs + (long)j0 * cs;
            for (int j = 0; j < nr; j++) out[j] = src[(long)j * cs];
            for (int j = nr; j < NR; j++) out[j] = 0.0f;
            out += NR;
        }
    }
}

typedef float v8f __attribute__((vector_size(32), aligned(4)));

/* acc = sum over k of a[k] (MR) outer b[k] (NR); then C[0:mr, 0:nr] += acc. */
static void micro_kernel(int kc, const float *restrict a, const float *restrict b,
                         float *restrict c, long ldc, int mr, int nr)
{
    v8f acc[MR][NR / 8];
    for (int i = 0; i < MR; i++)
        for (int j = 0; j < NR / 8; j++) acc[i][j] = (v8f){0};
    for (int k = 0; k < kc; k++) {
        v8f b0 = *(const v8f *)(b + k * NR), b1 = *(const v8f *)(b + k * NR + 8);
        for (int i = 0; i < MR; i++) {
            float x = a[k * MR + i];
            v8f ai = {x, x, x, x, x, x, x, x};
            acc[i][0] += ai * b0;
            acc[i][1] += ai * b1;
        }
    }
    float tile[MR][NR];
    memcpy(tile, acc, sizeof tile);
    for (int i = 0; i < mr; i++)
        for (int j = 0; j < nr; j++) c[i * ldc + j] += tile[i][j];
}

typedef struct {
    float *a, *b; /* packing buffers (MC x KC, KC x NC, padded) */
} gemm_scratch;

static _Thread_local gemm_scratch scratch;

static int scratch_ready(void)
{
    if (scratch.a) return 1;
    scratch.a = aligned_alloc(64, sizeof(float) * (size_t)(MC + MR) * KC);
    scratch.b = aligned_alloc(64, sizeof(float) * (size_t)KC * (NC + NR));
    return scratch.a && scratch.b;
}

int gs_gemm(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b,
            long b_rs, long b_cs, float *c, long ldc)
{
    if (m <= 0 || n <= 0 || k <= 0) return 0;
    if (!scratch_ready()) return -1;
    for (int jc = 0; jc < n; jc += NC) {
        int nc = n - jc < NC ? n - jc : NC;
        for (int pc = 0; pc < k; pc += KC) {
            int kc = k - pc < KC ? k - pc : KC;
            pack_b(kc, nc, b + (long)pc * b_rs + (long)jc * b_cs, b_rs, b_cs, scratch.b);
            for (int ic = 0; ic < m; ic += MC) {
                int mc = m - ic < MC ? m - ic : MC;
                pack_a(mc, kc, a + (long)ic * a_rs + (long)pc * a_cs, a_rs, a_cs, scratch.a);
                for (int jr = 0; jr < nc; jr += NR) {
                    int nr = nc - jr < NR ? nc - jr : NR;
                    const float *bp = scratch.b + (long)jr * kc;
                    for (int ir = 0; ir < mc; ir += MR) {
                        int mr = mc - ir < MR ? mc - ir : MR;
                        micro_kernel(kc, scratch.a + (long)ir * kc, bp,
                                     c + (long)(ic + ir) * ldc + jc + jr, ldc, mr, nr);
                    }
                }
            }
        }
    }
    return 0;
}
