/* threadpool.c: workers wait on a condition variable for a job generation, then take
 * indices from a shared counter; the caller works too and waits for the last one. */
#include "gaitsim/threadpool.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>

struct gs_pool {
    int n_threads;              /* including the caller */
    pthread_t *workers;         /* n_threads - 1 */
    pthread_mutex_t mu;
    pthread_cond_t start, done;
    long generation;            /* incremented by every gs_pool_run */
    int quit;
    void (*fn)(void *ctx, int i);
    void *ctx;
    int n;                      /* indices in the running job */
    atomic_int next;            /* next index to take */
    int busy;                   /* workers still inside the running job */
};

static void work(gs_pool *p)
{
    for (;;) {
        int i = atomic_fetch_add(&p->next, 1);
        if (i >= p->n) break;
        p->fn(p->ctx, i);
    }
}

static void *worker_main(void *arg)
{
    gs_pool *p = arg;
    long seen = 0;
    pthread_mutex_lock(&p->mu);
    for (;;) {
        while (p->generation == seen && !p->quit) pthread_cond_wait(&p->start, &p->mu);
        if (p->quit) break;
        seen = p->generation;
        pthread_mutex_unlock(&p->mu);
        work(p);
        pthread_mutex_lock(&p->mu);
        if (--p->busy == 0) pthread_cond_signal(&p->done);
    }
    pthread_mutex_unlock(&p->mu);
    return NULL;
}

gs_pool *gs_pool_create(int n_threads)
{
    if (n_threads < 1) n_threads = 1;
    gs_pool *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->n_threads = n_threads;
    pthread_mutex_init(&p->mu, NULL);
    pthread_cond_init(&p->start, NULL);
    pthread_cond_init(&p->done, NULL);
    p->workers = calloc((size_t)n_threads, sizeof *p->workers);
    if (!p->workers) {
        free(p);
        return NULL;
    }
    for (int t = 0; t < n_threads - 1; t++)
        if (pthread_create(&p->workers[t], NULL, worker_main, p)) {
            p->n_threads = t + 1;
            gs_pool_free(p);
            return NULL;
        }
    return p;
}

int gs_pool_threads(const gs_pool *p) { return p->n_threads; }

void gs_pool_run(gs_pool *p, int n, void (*fn)(void *ctx, int i), void *ctx)
{
    if (p->n_threads == 1 || n <= 1) {
        for (int i = 0; i < n; i++) fn(ctx, i);
        return;
    }
    pthread_mutex_lock(&p->mu);
    p->fn = fn;
    p->ctx = ctx;
    p->n = n;
    atomic_store(&p->next, 0);
    p->busy = p->n_threads - 1;
    p->generation++;
    pthread_cond_broadcast(&p->start);
    pthread_mutex_unlock(&p->mu);
    work(p);
    pthread_mutex_lock(&p->mu);
    while (p->busy > 0) pthread_cond_wait(&p->done, &p->mu);
    pthread_mutex_unlock(&p->mu);
}

void gs_pool_free(gs_pool *p)
{
    if (!p) return;
    pthread_mutex_lock(&p->mu);
    p->quit = 1;
    pthread_cond_broadcast(&p->start);
    pthread_mutex_unlock(&p->mu);
    for (int t = 0; t < p->n_threads - 1; t++) pthread_join(p->workers[t], NULL);
    pthread_cond_destroy(&p->start);
    pthread_cond_destroy(&p->done);
    pthread_mutex_destroy(&p->mu);
    free(p->workers);
    free(p);
}
