/* gaitsim/threadpool.h: a fixed pool of worker threads running index-parallel jobs.
 *
 * gs_pool_run(p, n, fn, ctx) calls fn(ctx, i) once for every i in [0, n) and returns
 * when all calls have finished. Which thread runs which i is unspecified, so fn(ctx, i)
 * must touch only data that belongs to i: results then do not depend on the thread count. */
#ifndef GAITSIM_THREADPOOL_H
#define GAITSIM_THREADPOOL_H

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gs_pool gs_pool;

/* n_threads >= 1 (the caller counts as one: n_threads - 1 workers are started).
 * Returns NULL when threads cannot be created. */
gs_pool *gs_pool_create(int n_threads);
int gs_pool_threads(const gs_pool *p);
void gs_pool_run(gs_pool *p, int n, void (*fn)(void *ctx, int i), void *ctx);
void gs_pool_free(gs_pool *p);

#ifdef __cplusplus
}
#endif

#endif
