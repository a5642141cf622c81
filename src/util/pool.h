/* Private: run n independent jobs on up to `threads` threads (the calling
 * thread included); job i is fn(i, user).  Jobs must not share mutable
 * state except through user, which fn guards itself. */
#ifndef SMC_POOL_H
#define SMC_POOL_H

#include "util/internal.h"

#include <stddef.h>

SMC_INTERNAL void smc_pool_run(size_t n, int threads, void (*fn)(size_t i, void *user), void *user);

#endif
