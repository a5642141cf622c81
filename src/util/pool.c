/* A minimal work queue over pthreads (pool.h): workers take the next job
 * index under a mutex until none is left. */
#include "util/pool.h"

#include <pthread.h>

#define POOL_MAX_THREADS 64

typedef struct {
    size_t n, next;
    void (*fn)(size_t i, void *user);
    void *user;
    pthread_mutex_t lock;
} pool;

static void *worker(void *arg)
{
    pool *p = arg;
    for (;;) {
        pthread_mutex_lock(&p->lock);
        size_t i = p->next++;
        pthread_mutex_unlock(&p->lock);
        if (i >= p->n)
            return NULL;
        p->fn(i, p->user);
    }
}

void smc_pool_run(size_t n, int threads, void (*fn)(size_t i, void *user), void *user)
{
    pool p = {n, 0, fn, user, PTHREAD_MUTEX_INITIALIZER};
    pthread_t th[POOL_MAX_THREADS];
    int started = 0;
    for (int i = 1; i < threads && i < POOL_MAX_THREADS && (size_t)i < n; i++)
        started += pthread_create(&th[started], NULL, worker, &p) == 0;
    worker(&p);
    for (int i = 0; i < started; i++)
        pthread_join(th[i], NULL);
    pthread_mutex_destroy(&p.lock);
}
