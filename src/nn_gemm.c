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
#include <pthread.h>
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

/* One scratch per thread, freed when the thread exits (pool workers come and go). */
static pthread_key_t scratch_key;
static pthread_once_t scratch_once = PTHREAD_ONCE_INIT;

static void scratch_free(void *p)
{
    gemm_scratch *s = p;
    free(s->a);
    free(s->b);
    free(s);
}

static void scratch_key_create(void) { pthread_key_create(&scratch_key, scratch_free); }

static gemm_scratch *scratch_get(void)
{
    pthread_once(&scratch_once, scratch_key_create);
    gemm_scratch *s = pthread_getspecific(scratch_key);
    if (s) return s;
    s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->a = aligned_alloc(64, sizeof(float) * (size_t)(MC + MR) * KC);
    s->b = aligned_alloc(64, sizeof(float) * (size_t)KC * (NC + NR));
    if (!s->a || !s->b || pthread_setspecific(scratch_key, s)) {
        scratch_free(s);
        return NULL;
    }
    return s;
}

int gs_gemm(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b,
            long b_rs, long b_cs, float *c, long ldc)
{
    if (m <= 0 || n <= 0 || k <= 0) return 0;
    gemm_scratch *sc = scratch_get();
    if (!sc) return -1;
    for (int jc = 0; jc < n; jc += NC) {
        int nc = n - jc < NC ? n - jc : NC;
        for (int pc = 0; pc < k; pc += KC) {
            int kc = k - pc < KC ? k - pc : KC;
            pack_b(kc, nc, b + (long)pc * b_rs + (long)jc * b_cs, b_rs, b_cs, sc->b);
            for (int ic = 0; ic < m; ic += MC) {
                int mc = m - ic < MC ? m - ic : MC;
                pack_a(mc, kc, a + (long)ic * a_rs + (long)pc * a_cs, a_rs, a_cs, sc->a);
                for (int jr = 0; jr < nc; jr += NR) {
                    int nr = nc - jr < NR ? nc - jr : NR;
                    const float *bp = sc->b + (long)jr * kc;
                    for (int ir = 0; ir < mc; ir += MR) {
                        int mr = mc - ir < MR ? mc - ir : MR;
                        micro_kernel(kc, sc->a + (long)ir * kc, bp,
                                     c + (long)(ic + ir) * ldc + jc + jr, ldc, mr, nr);
                    }
                }
            }
        }
    }
    return 0;
}

/* Parallel form: C is cut into one slab of rows (or of columns, when C is wide and short)
 * per thread, each a whole gs_gemm of its own. Every element is still summed over k in
 * the same blocks and order, so the result is bitwise the serial one. */
typedef struct {
    int m, n, k, parts, by_rows;
    const float *a, *b;
    long a_rs, a_cs, b_rs, b_cs, ldc;
    float *c;
    int failed;
} gemm_job;

static void gemm_part(void *ctx, int t)
{
    gemm_job *j = ctx;
    int total = j->by_rows ? j->m : j->n, unit = j->by_rows ? MR : NR;
    int units = (total + unit - 1) / unit;
    int lo = (int)((long)units * t / j->parts) * unit, hi = (int)((long)units * (t + 1) / j->parts) * unit;
    if (hi > total) hi = total;
    if (lo >= hi) return;
    int rc;
    if (j->by_rows)
        rc = gs_gemm(hi - lo, j->n, j->k, j->a + (long)lo * j->a_rs, j->a_rs, j->a_cs, j->b, j->b_rs, j->b_cs,
                     j->c + (long)lo * j->ldc, j->ldc);
    else
        rc = gs_gemm(j->m, hi - lo, j->k, j->a, j->a_rs, j->a_cs, j->b + (long)lo * j->b_cs, j->b_rs, j->b_cs,
                     j->c + lo, j->ldc);
    if (rc) j->failed = 1;
}

int gs_gemm_pool(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs,
                 const float *b, long b_rs, long b_cs, float *c, long ldc)
{
    int threads = pool ? gs_pool_threads(pool) : 1;
    /* below ~4 MFLOP a split costs more than it saves */
    if (threads == 1 || (double)m * n * k < 2e6) return gs_gemm(m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc);
    gemm_job j = {m, n, k, threads, m / MR >= n / NR, a, b, a_rs, a_cs, b_rs, b_cs, ldc, c, 0};
    gs_pool_run(pool, threads, gemm_part, &j);
    return j.failed ? -1 : 0;
}
