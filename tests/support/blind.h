/* Blind validation of the gap diagnosis: seeded synthetic cases, each with a
 * hidden effect drawn from the candidates (random parameters within
 * realistic ranges, 0.2 mm noise, every third case with T_g off too), written
 * as measured-data files without the truth; the diagnosis sees only those
 * files and the nominal config.  The scorer (this module) is the only code
 * that knows the labels.  `make blind` runs 24 cases; tests/test_diagnose.c a
 * smaller set. */
#ifndef SMC_BLIND_H
#define SMC_BLIND_H

#include <stdio.h>

#define BLIND_NLABEL 6

typedef struct blind_opts {
    int cases;             /* >= 1 */
    int first;             /* index of the first case (a subset of the same sequence) */
    const char *dir;       /* where the case files go */
    int threads;           /* diagnosis threads */
    unsigned long seed;
    FILE *log;             /* one line per case (NULL: quiet) */
} blind_opts;

typedef struct blind_result {
    int cases, correct, failed;
    /* the development set's rules (../shared/tools/score-blind.py): a weak
     * effect (signature < 1 mm) is also right when nothing is claimed, the
     * nominal constants' case when no added effect is */
    int rules_right, spurious, wrong_claims, confidently_wrong;
    /* rows: hidden label; columns: named effect (labels, then "unexplained", then other) */
    int confusion[BLIND_NLABEL][BLIND_NLABEL + 2];
    double median_hold_shrink_pct; /* over correctly named cases */
    double wall_s;
} blind_result;

const char *blind_label(int i);
int blind_run(const blind_opts *o, blind_result *r);
void blind_print(const blind_result *r, FILE *f);

#endif
