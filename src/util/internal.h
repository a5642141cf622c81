/* Private: SMC_INTERNAL marks the functions the library's files share but its
 * API does not offer (declared in the private headers under src, not in
 * include/smc).  They stay out of libsmc.so's dynamic symbol table, so that
 * no host comes to depend on them; static linking (the tests, the CLI) is
 * unaffected. */
#ifndef SMC_INTERNAL_H
#define SMC_INTERNAL_H

#define SMC_INTERNAL __attribute__((visibility("hidden")))

/* Monotonic wall clock in seconds (for wall_s fields and progress). */
SMC_INTERNAL double smc_now_s(void);

#endif
