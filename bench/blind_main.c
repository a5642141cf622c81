/* make blind: the blind validation of the gap diagnosis (blind.h), 24 cases. */
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include <gsl/gsl_errno.h>

#include "../tests/support/blind.h"

int main(int argc, char **argv)
{
    gsl_set_error_handler_off();
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    blind_opts o = {.cases = argc > 1 ? atoi(argv[1]) : 24, .dir = argc > 2 ? argv[2] : "out/blind",
                    .threads = ncpu > 0 ? (int)ncpu : 1, .seed = 2026, .log = stdout};
    blind_result r;
    setvbuf(stdout, NULL, _IOLBF, 0);
    printf("blind validation: %d cases in %s (0.2 mm noise; every third case with T_g off too)\n", o.cases, o.dir);
    if (o.cases < 1 || blind_run(&o, &r)) {
        fprintf(stderr, "blind: could not generate the cases\n");
        return 1;
    }
    blind_print(&r, stdout);
    return 0;
}
