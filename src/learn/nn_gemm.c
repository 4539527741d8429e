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
#include "learn/nn_simd.h"

#include <stdlib.h>
#include <math.h>
#include <pthread.h>
#include <string.h>
#include <immintrin.h>

#pragma GCC optimize("O3", "fp-contract=off") /* every FMA is written out (nn_simd.h) */

/* KC = 512: a B micro-panel (KC x NR floats, 32 KB) is the size of Zen 1's L1, and a
 * weight gradient over a 512-row block is one k block (C read and written once); the
 * PPO update ran 2 % faster than with KC = 256, 1 % faster than with 384. */
enum { MR = 6, NR = 16, KC = 512, MC = 96, NC = 1024 };

/* Six rows of A contiguous along k (cs = 1), k0..k0+3, into the micro-panel's k-major
 * layout: one 4 x 4 transpose of rows 0-3 and an interleave of rows 4 and 5, so that the
 * copy is a few vector stores instead of 24 scalar ones. */
static void pack_a_rows4(const float *src, long rs, int k0, float *restrict out)
{
    __m128 r0 = _mm_loadu_ps(src + k0), r1 = _mm_loadu_ps(src + rs + k0);
    __m128 r2 = _mm_loadu_ps(src + 2 * rs + k0), r3 = _mm_loadu_ps(src + 3 * rs + k0);
    __m128 r4 = _mm_loadu_ps(src + 4 * rs + k0), r5 = _mm_loadu_ps(src + 5 * rs + k0);
    _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
    __m128 lo = _mm_unpacklo_ps(r4, r5), hi = _mm_unpackhi_ps(r4, r5);
    float *o = out + (long)k0 * MR;
    _mm_storeu_ps(o, r0);
    _mm_storel_pi((__m64 *)(o + 4), lo);
    _mm_storeu_ps(o + 6, r1);
    _mm_storeh_pi((__m64 *)(o + 10), lo);
    _mm_storeu_ps(o + 12, r2);
    _mm_storel_pi((__m64 *)(o + 16), hi);
    _mm_storeu_ps(o + 18, r3);
    _mm_storeh_pi((__m64 *)(o + 22), hi);
}

/* A as MR-row micro-panels: panel p holds rows p*MR.., stored k-major (MR floats per k). */
static void pack_a(int mc, int kc, const float *a, long rs, long cs, float *restrict out)
{
    _Static_assert(MR == 6, "pack_a_rows4 packs six rows");
    for (int i0 = 0; i0 < mc; i0 += MR) {
        int mr = mc - i0 < MR ? mc - i0 : MR;
        if (mr == MR) { /* fixed-size copies the compiler unrolls (contiguous when rs = 1) */
            const float *src = a + (long)i0 * rs;
            int k = 0;
            if (cs == 1)
                for (; k + 4 <= kc; k += 4) pack_a_rows4(src, rs, k, out);
            for (; k < kc; k++)
                for (int i = 0; i < MR; i++) out[(long)k * MR + i] = src[(long)k * cs + (long)i * rs];
            out += (long)kc * MR;
            continue;
        }
        memset(out, 0, (size_t)kc * MR * sizeof *out); /* the padding, at once (not a few floats per k) */
        for (int k = 0; k < kc; k++) {
            const float *src = a + (long)i0 * rs + (long)k * cs;
            for (int i = 0; i < mr; i++) out[i] = src[(long)i * rs];
            out += MR;
        }
    }
}

/* B as NR-column micro-panels, stored k-major (NR floats per k). When B's rows are
 * contiguous, the full panels are filled row by row of B, so that B is read in order
 * (it often comes from memory: the activations of a row block). */
static void pack_b(int kc, int nc, const float *b, long rs, long cs, float *restrict out)
{
    int j0 = 0;
    if (cs == 1) {
        int full = nc / NR;
        for (int k = 0; k < kc; k++) {
            const float *src = b + (long)k * rs;
            for (int p = 0; p < full; p++) memcpy(out + ((long)p * kc + k) * NR, src + p * NR, NR * sizeof(float));
        }
        j0 = full * NR;
        out += (long)full * kc * NR;
    }
    for (; j0 < nc; j0 += NR) {
        int nr = nc - j0 < NR ? nc - j0 : NR;
        if (nr < NR) memset(out, 0, (size_t)kc * NR * sizeof *out); /* the padding, at once */
        for (int k = 0; k < kc; k++) {
            const float *src = b + (long)k * rs + (long)j0 * cs;
            for (int j = 0; j < nr; j++) out[j] = src[(long)j * cs];
            out += NR;
        }
    }
}

typedef gs_v8f v8f;

/* Where a register tile goes and what happens to it there. Kernel element (i, j) is
 * C element c[i * rs + j * cs] (rs and cs are swapped when the product is computed as
 * C^T = B^T A^T); its bias is bias[i * bias_is + j * bias_js]; y has C's layout. */
typedef struct {
    float *c;
    long rs, cs;
    const float *bias;
    long bias_is, bias_js;
    const float *y;
    gs_activation act;
    int set;
} gemm_out;

/* acc[i * panels + p] += sum over k of a[k * MR + i] times row k of panel p of B (at
 * b + p * kc * NR), for rows i < rows; rows and panels are constants at each call, so that
 * the loops unroll (rows x panels <= MR). */
static inline __attribute__((always_inline)) void tile_product(int kc, const float *restrict a,
                                                               const float *restrict b, v8f acc[MR][NR / 8],
                                                               int rows, int panels)
{
    for (int k = 0; k < kc; k++) {
        v8f bk[MR][NR / 8];
        for (int p = 0; p < panels; p++) {
            bk[p][0] = *(const v8f *)(b + ((long)p * kc + k) * NR);
            bk[p][1] = *(const v8f *)(b + ((long)p * kc + k) * NR + 8);
        }
        for (int i = 0; i < rows; i++) {
            float x = a[k * MR + i];
            v8f ai = {x, x, x, x, x, x, x, x};
            for (int p = 0; p < panels; p++) {
                acc[i * panels + p][0] = gs_fma8(ai, bk[p][0], acc[i * panels + p][0]);
                acc[i * panels + p][1] = gs_fma8(ai, bk[p][1], acc[i * panels + p][1]);
            }
        }
    }
}

/* Before a tile's products: its rows of C (and of y) start to arrive. */
static void prefetch_tile(const gemm_out *o, long i0, long j0, int mr, int last)
{
    for (int i = 0; i < mr; i++) {
        const float *row = o->c + (i0 + i) * o->rs + j0 * o->cs;
        __builtin_prefetch(row, 1);
        __builtin_prefetch(row + (NR - 1) * o->cs, 1);
        if (last && o->y) __builtin_prefetch(o->y + (i0 + i) * o->rs + j0 * o->cs);
    }
}

static void finish_tile_in_memory(v8f acc[MR][NR / 8], const gemm_out *o, long i0, long j0, int mr, int nr,
                                  int first, int last);

/* finish_tile's common case, the tile's rows whole in C: start + acc, then the ELU or its
 * derivative, from the registers; rows is a constant at each call (as in tile_product). */
static inline __attribute__((always_inline)) void finish_rows(v8f acc[MR][NR / 8], const gemm_out *o, long i0,
                                                              long j0, float *restrict c, int rows, int from_c,
                                                              int elu)
{
    v8f s0 = {0}, s1 = {0};
    if (!from_c && o->bias) {
        s0 = *(const v8f *)(o->bias + j0);
        s1 = *(const v8f *)(o->bias + j0 + 8);
    }
    for (int i = 0; i < rows; i++) {
        const v8f *row = (const v8f *)(c + i * o->rs);
        if (from_c) {
            s0 = row[0];
            s1 = row[1];
        }
        acc[i][0] = s0 + acc[i][0];
        acc[i][1] = s1 + acc[i][1];
    }
    if (elu && o->y) {
        for (int i = 0; i < rows; i++) {
            const v8f *y = (const v8f *)(o->y + (i0 + i) * o->rs + j0);
            acc[i][0] *= gs_elu_grad8(y[0]);
            acc[i][1] *= gs_elu_grad8(y[1]);
        }
    } else if (elu) {
        _Static_assert(MR * NR / 8 <= GS_ELU_MAX_VECTORS, "a register tile is one gs_elu8_n");
        gs_elu8_n(&acc[0][0], rows * NR / 8);
    }
    for (int i = 0; i < rows; i++) {
        v8f *row = (v8f *)(c + i * o->rs);
        row[0] = acc[i][0];
        row[1] = acc[i][1];
    }
}

/* The tile at kernel position (i0, j0) becomes start + acc, where start is C, 0 or the bias
 * (first k block of a set product), and on the last k block the activation (or its
 * derivative) is applied. Tiles of whole rows stay in registers, short ones too when they
 * have a start to add (full tiles add even a zero start, which makes a -0 sum +0; short
 * ones never did); the others go through memory. */
static inline __attribute__((always_inline)) void finish_tile(v8f acc[MR][NR / 8], const gemm_out *o, long i0,
                                                              long j0, int mr, int nr, int first, int last)
{
    const int elu = last && o->act == GS_ACT_ELU, from_c = !(first && o->set);
    const int activation_in_registers = elu || !(last && o->act != GS_ACT_IDENTITY); /* none, or the ELU */
    const int in_registers = nr == NR && o->cs == 1 && (mr == MR || from_c || o->bias);
    if (!in_registers || !activation_in_registers) {
        finish_tile_in_memory(acc, o, i0, j0, mr, nr, first, last);
        return;
    }
    float *restrict c = o->c + i0 * o->rs + j0;
    if (mr == MR) finish_rows(acc, o, i0, j0, c, MR, from_c, elu);
    else finish_rows(acc, o, i0, j0, c, mr, from_c, elu);
}

/* acc = sum over k of a[k] (MR) outer b[k] (NR), over the tile's mr rows only (a short
 * tile: the last rows of A); then finish_tile. */
static void micro_kernel(int kc, const float *restrict a, const float *restrict b, const gemm_out *o,
                         long i0, long j0, int mr, int nr, int first, int last)
{
    v8f acc[MR][NR / 8] = {{(v8f){0}}};
    prefetch_tile(o, i0, j0, mr, last);
    _Static_assert(MR == 6, "one product per tile height");
    switch (mr) {
    case 1: tile_product(kc, a, b, acc, 1, 1); break;
    case 2: tile_product(kc, a, b, acc, 2, 1); break;
    case 3: tile_product(kc, a, b, acc, 3, 1); break;
    case 4: tile_product(kc, a, b, acc, 4, 1); break;
    case 5: tile_product(kc, a, b, acc, 5, 1); break;
    default: tile_product(kc, a, b, acc, MR, 1); break;
    }
    finish_tile(acc, o, i0, j0, mr, nr, first, last);
}

/* A tile of one or two rows is bound by the latency of its 2 or 4 chains of FMAs (a full
 * tile has 12): it takes SHORT_PANELS panels of B at once (b, b + kc NR, ...), columns
 * j0.., the last one nr_last wide. */
enum { SHORT_ROWS = 2, SHORT_PANELS = 3 };

static void short_kernel(int kc, const float *restrict a, const float *restrict b, const gemm_out *o, long i0,
                         long j0, int mr, int nr_last, int first, int last)
{
    v8f acc[MR][NR / 8] = {{(v8f){0}}};
    for (int p = 0; p < SHORT_PANELS; p++) prefetch_tile(o, i0, j0 + p * NR, mr, last);
    _Static_assert(SHORT_ROWS * SHORT_PANELS <= MR, "the sums fit one tile's registers");
    if (mr == 1) tile_product(kc, a, b, acc, 1, SHORT_PANELS);
    else tile_product(kc, a, b, acc, SHORT_ROWS, SHORT_PANELS);
    for (int p = 0; p < SHORT_PANELS; p++) {
        v8f panel[MR][NR / 8] = {{(v8f){0}}};
        for (int i = 0; i < mr; i++) memcpy(panel[i], acc[i * SHORT_PANELS + p], sizeof panel[i]);
        finish_tile(panel, o, i0, j0 + p * NR, mr, p == SHORT_PANELS - 1 ? nr_last : NR, first, last);
    }
}

static void finish_tile_in_memory(v8f acc[MR][NR / 8], const gemm_out *o, long i0, long j0, int mr, int nr,
                                  int first, int last)
{
    const long rs = o->rs, cs = o->cs;
    float *restrict c = o->c + i0 * rs + j0 * cs;
    const int full = mr == MR && nr == NR && cs == 1;
    float tile[MR][NR];
    memcpy(tile, acc, sizeof tile);
    if (first && o->set) {
        const float *bias = o->bias ? o->bias + i0 * o->bias_is + j0 * o->bias_js : NULL;
        if (bias && full) {
            for (int i = 0; i < MR; i++)
                for (int j = 0; j < NR; j++) tile[i][j] = bias[j] + tile[i][j];
        } else if (bias) {
            for (int i = 0; i < mr; i++)
                for (int j = 0; j < nr; j++) tile[i][j] = bias[i * o->bias_is + j * o->bias_js] + tile[i][j];
        }
    } else if (full) {
        for (int i = 0; i < MR; i++)
            for (int j = 0; j < NR; j++) tile[i][j] = c[i * rs + j] + tile[i][j];
    } else {
        for (int i = 0; i < mr; i++)
            for (int j = 0; j < nr; j++) tile[i][j] = c[i * rs + j * cs] + tile[i][j];
    }
    if (last && o->act != GS_ACT_IDENTITY) {
        if (o->y) {
            float yt[MR][NR] = {{0}};
            const float *y = o->y + i0 * rs + j0 * cs;
            if (full) {
                for (int i = 0; i < MR; i++)
                    for (int j = 0; j < NR; j++) yt[i][j] = y[i * rs + j];
            } else {
                for (int i = 0; i < mr; i++)
                    for (int j = 0; j < nr; j++) yt[i][j] = y[i * rs + j * cs];
            }
            gs_activation_backward(o->act, &tile[0][0], &tile[0][0], &yt[0][0], MR * NR);
        } else {
            gs_activation_forward(o->act, &tile[0][0], &tile[0][0], MR * NR);
        }
    }
    if (full) {
        for (int i = 0; i < MR; i++)
            for (int j = 0; j < NR; j++) c[i * rs + j] = tile[i][j];
    } else {
        for (int i = 0; i < mr; i++)
            for (int j = 0; j < nr; j++) c[i * rs + j * cs] = tile[i][j];
    }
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

/* Packed zero-padded tiles cost as if full: the orientation (C, or C^T = B^T A^T) with
 * less padding is computed. The tile's product over k is the same either way (a b = b a),
 * so the choice changes no bit of the result. */
static long padded(int m, int n) { return (long)((m + MR - 1) / MR * MR) * ((n + NR - 1) / NR * NR); }

/* The orientation and epilogue of a product, shared by the blocked and the thin paths. */
static gemm_out epilogue_out(float *c, long ldc, const gs_gemm_epilogue *ep)
{
    gemm_out o = {c, ldc, 1, NULL, 0, 1, NULL, GS_ACT_IDENTITY, 0};
    if (ep) {
        o.bias = ep->bias;
        o.y = ep->dact_y;
        o.act = ep->act;
        o.set = ep->set || ep->bias;
    }
    return o;
}

/* C = C^T computed as B^T A^T: the operands trade places and C is addressed transposed. */
static void transpose_problem(int *m, int *n, const float **a, long *a_rs, long *a_cs, const float **b, long *b_rs,
                              long *b_cs, gemm_out *o)
{
    const float *t = *a;
    *a = *b, *b = t;
    long ars = *a_rs, acs = *a_cs;
    *a_rs = *b_cs, *a_cs = *b_rs, *b_rs = acs, *b_cs = ars;
    int tm = *m;
    *m = *n, *n = tm;
    long ldc = o->rs;
    o->rs = 1, o->cs = ldc, o->bias_is = 1, o->bias_js = 0;
}

/* Where the packed panels of B's block (rows pc.., columns jc.. of nc) start in a B of k
 * rows packed whole: after the earlier column blocks (k x NC each), then after the earlier
 * k blocks of this one (KC x nc, padded to whole panels). */
static long packed_block(int k, int jc, int pc, int nc) { return (long)jc * k + (long)pc * ((nc + NR - 1) / NR * NR); }

size_t gs_gemm_packed_size(int n, int k) { return (size_t)k * (size_t)((n + NR - 1) / NR * NR); }

void gs_gemm_pack_b(int n, int k, const float *b, long b_rs, long b_cs, float *out)
{
    for (int jc = 0; jc < n; jc += NC) {
        int nc = n - jc < NC ? n - jc : NC;
        for (int pc = 0; pc < k; pc += KC)
            pack_b(k - pc < KC ? k - pc : KC, nc, b + (long)pc * b_rs + (long)jc * b_cs, b_rs, b_cs,
                   out + packed_block(k, jc, pc, nc));
    }
}

static int gemm_serial(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b, long b_rs,
                       long b_cs, float *c, long ldc, const gs_gemm_epilogue *ep)
{
    if (m <= 0 || n <= 0) return 0;
    gemm_out o = epilogue_out(c, ldc, ep);
    const float *b_packed = ep && k > 0 ? ep->b_packed : NULL;
    if (k <= 0) {
        if (!o.set && o.act == GS_ACT_IDENTITY) return 0;
        k = 0; /* still write the start value and the activation: one empty k block */
    }
    if (padded(n, m) < padded(m, n)) {
        transpose_problem(&m, &n, &a, &a_rs, &a_cs, &b, &b_rs, &b_cs, &o);
        b_packed = NULL; /* B is now the A operand */
    }
    gemm_scratch *sc = scratch_get();
    if (!sc) return -1;
    for (int jc = 0; jc < n; jc += NC) {
        int nc = n - jc < NC ? n - jc : NC;
        for (int pc = 0; pc < k || pc == 0; pc += KC) {
            int kc = k - pc < KC ? k - pc : KC;
            int first = pc == 0, last = pc + KC >= k;
            const float *b_block = sc->b;
            if (b_packed) b_block = b_packed + packed_block(k, jc, pc, nc);
            else pack_b(kc, nc, b + (long)pc * b_rs + (long)jc * b_cs, b_rs, b_cs, sc->b);
            for (int ic = 0; ic < m; ic += MC) {
                int mc = m - ic < MC ? m - ic : MC;
                pack_a(mc, kc, a + (long)ic * a_rs + (long)pc * a_cs, a_rs, a_cs, sc->a);
                for (int jr = 0; jr < nc; jr += NR) {
                    int nr = nc - jr < NR ? nc - jr : NR;
                    const float *bp = b_block + (long)jr * kc;
                    /* short tiles go by groups of SHORT_PANELS panels, from the group's first */
                    int group = jr - jr % (SHORT_PANELS * NR), grouped = group + (SHORT_PANELS - 1) * NR < nc;
                    for (int ir = 0; ir < mc; ir += MR) {
                        int mr = mc - ir < MR ? mc - ir : MR;
                        if (mr <= SHORT_ROWS && grouped) {
                            int last_col = group + (SHORT_PANELS - 1) * NR;
                            if (jr == group)
                                short_kernel(kc, sc->a + (long)ir * kc, bp, &o, ic + ir, jc + jr, mr,
                                             nc - last_col < NR ? nc - last_col : NR, first, last);
                            continue;
                        }
                        micro_kernel(kc, sc->a + (long)ir * kc, bp, &o, ic + ir, jc + jr, mr, nr, first, last);
                    }
                }
            }
        }
    }
    return 0;
}

/* Thin products (one row or column of C, or k = 1: the value head's layers) are memory
 * bound; packing them into zero-padded tiles would cost several times the product. They
 * take this path instead, chosen from the shape of the whole product (never of a thread's
 * slab), so the blocked and thin paths never meet in one result. Each element is summed
 * in the same KC blocks as the blocked path (start + block 0, + block 1, ...); inside a
 * block, k ascends, or, when a row of the operand is contiguous along k, in 8 fixed lanes
 * added pairwise. */
enum { THIN_COLS = 512 };

static int is_thin(int m, int n, int k) { return m > 0 && n > 0 && k > 0 && (m == 1 || n == 1 || k == 1); }

/* the start of elements (i, j0..j0+nj) of C: C, 0 or the bias (first k block of a set product) */
static void thin_start(const gemm_out *o, long i, long j0, int nj, float *row)
{
    if (!o->set) {
        for (int j = 0; j < nj; j++) row[j] = o->c[i * o->rs + (j0 + j) * o->cs];
    } else if (o->bias) {
        for (int j = 0; j < nj; j++) row[j] = o->bias[i * o->bias_is + (j0 + j) * o->bias_js];
    } else {
        memset(row, 0, (size_t)nj * sizeof *row);
    }
}

/* the activation (or its derivative) on elements (i, j0..), then the store */
static void thin_finish(const gemm_out *o, long i, long j0, int nj, float *row)
{
    if (o->act != GS_ACT_IDENTITY && o->y) {
        float y[THIN_COLS] = {0}; /* initialised whole: -O0 cannot see that only nj are read */
        for (int j = 0; j < nj; j++) y[j] = o->y[i * o->rs + (j0 + j) * o->cs];
        gs_activation_backward(o->act, row, row, y, (size_t)nj);
    } else if (o->act != GS_ACT_IDENTITY) {
        gs_activation_forward(o->act, row, row, (size_t)nj);
    }
    for (int j = 0; j < nj; j++) o->c[i * o->rs + (j0 + j) * o->cs] = row[j];
}

/* sum over k of a[k * as] b[k * bs] with as = bs = 1: 8 lanes, added pairwise */
static float dot_lanes(int k, const float *restrict a, const float *restrict b)
{
    v8f acc = {0};
    int p = 0;
    for (; p + 8 <= k; p += 8) acc = gs_fma8(*(const v8f *)(a + p), *(const v8f *)(b + p), acc);
    float lane[8];
    memcpy(lane, &acc, sizeof lane);
    for (int l = 0; p < k; p++, l++) lane[l] = gs_fmaf(a[p], b[p], lane[l]);
    return ((lane[0] + lane[1]) + (lane[2] + lane[3])) + ((lane[4] + lane[5]) + (lane[6] + lane[7]));
}

/* row (nj) += sum over the k block of a[p] (one row of A) times row p of B (columns j0..) */
static void thin_block(int kc, const float *a, long a_cs, const float *b, long b_rs, long b_cs, int nj, float *row)
{
    if (a_cs == 1 && b_rs == 1) { /* B's columns contiguous along k: dot products */
        for (int j = 0; j < nj; j++) row[j] += dot_lanes(kc, a, b + (long)j * b_cs);
        return;
    }
    float acc[THIN_COLS] = {0};
    for (int p = 0; p < kc; p++) {
        float x = a[p * a_cs];
        const float *bp = b + (long)p * b_rs;
        if (b_cs == 1)
            for (int j = 0; j < nj; j++) acc[j] = gs_fmaf(x, bp[j], acc[j]);
        else
            for (int j = 0; j < nj; j++) acc[j] = gs_fmaf(x, bp[(long)j * b_cs], acc[j]);
    }
    for (int j = 0; j < nj; j++) row[j] += acc[j];
}

static void gemm_thin(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b, long b_rs,
                      long b_cs, float *c, long ldc, const gs_gemm_epilogue *ep)
{
    gemm_out o = epilogue_out(c, ldc, ep);
    if (n == 1 && m > 1) transpose_problem(&m, &n, &a, &a_rs, &a_cs, &b, &b_rs, &b_cs, &o);
    float row[THIN_COLS];
    for (int i = 0; i < m; i++) /* m == 1, or k == 1 */
        for (int j0 = 0; j0 < n; j0 += THIN_COLS) {
            int nj = n - j0 < THIN_COLS ? n - j0 : THIN_COLS;
            thin_start(&o, i, j0, nj, row);
            for (int pc = 0; pc < k; pc += KC)
                thin_block(k - pc < KC ? k - pc : KC, a + (long)i * a_rs + (long)pc * a_cs, a_cs,
                           b + (long)pc * b_rs + (long)j0 * b_cs, b_rs, b_cs, nj, row);
            thin_finish(&o, i, j0, nj, row);
        }
}

int gs_gemm(int m, int n, int k, const float *a, long a_rs, long a_cs, const float *b,
            long b_rs, long b_cs, float *c, long ldc)
{
    return gs_gemm_ex(NULL, m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, NULL);
}

/* Parallel form: C is cut into one slab of rows (or of columns, when C is wide and short)
 * per thread, each a whole serial product of its own. Every element is still summed over
 * k in the same blocks and order, so the result is bitwise the serial one. */
typedef struct {
    int m, n, k, parts, by_rows;
    const float *a, *b;
    long a_rs, a_cs, b_rs, b_cs, ldc;
    float *c;
    const gs_gemm_epilogue *ep;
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
    gs_gemm_epilogue ep, *epp = NULL;
    if (j->ep) {
        ep = *j->ep;
        if (j->by_rows && ep.dact_y) ep.dact_y += (long)lo * j->ldc;
        if (!j->by_rows && ep.dact_y) ep.dact_y += lo;
        if (!j->by_rows && ep.bias) ep.bias += lo;
        if (!j->by_rows) ep.b_packed = NULL; /* a slab of B's columns: packed blocks are whole */
        epp = &ep;
    }
    int rc;
    if (j->by_rows)
        rc = gemm_serial(hi - lo, j->n, j->k, j->a + (long)lo * j->a_rs, j->a_rs, j->a_cs, j->b, j->b_rs, j->b_cs,
                         j->c + (long)lo * j->ldc, j->ldc, epp);
    else
        rc = gemm_serial(j->m, hi - lo, j->k, j->a, j->a_rs, j->a_cs, j->b + (long)lo * j->b_cs, j->b_rs, j->b_cs,
                         j->c + lo, j->ldc, epp);
    if (rc) j->failed = 1;
}

int gs_gemm_ex(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs,
               const float *b, long b_rs, long b_cs, float *c, long ldc, const gs_gemm_epilogue *ep)
{
    if (is_thin(m, n, k)) {
        gemm_thin(m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, ep);
        return 0;
    }
    int threads = pool ? gs_pool_threads(pool) : 1;
    /* below ~4 MFLOP a split costs more than it saves */
    if (threads == 1 || (double)m * n * k < 2e6) return gemm_serial(m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, ep);
    gemm_job j = {m, n, k, threads, m / MR >= n / NR, a, b, a_rs, a_cs, b_rs, b_cs, ldc, c, ep, 0};
    gs_pool_run(pool, threads, gemm_part, &j);
    return j.failed ? -1 : 0;
}

int gs_gemm_pool(gs_pool *pool, int m, int n, int k, const float *a, long a_rs, long a_cs,
                 const float *b, long b_rs, long b_cs, float *c, long ldc)
{
    return gs_gemm_ex(pool, m, n, k, a, a_rs, a_cs, b, b_rs, b_cs, c, ldc, NULL);
}
