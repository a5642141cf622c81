/* smc command-line: one function per command (src/cli/<command>.c). */
#ifndef SMC_CLI_COMMANDS_H
#define SMC_CLI_COMMANDS_H

/* Exit codes of the smc program (README lists them). */
enum {
    SMC_EXIT_OK = 0,
    SMC_EXIT_RUNTIME = 1, /* solver failure, NaN, model error */
    SMC_EXIT_USAGE = 2,   /* bad command line, bad config or data */
    SMC_EXIT_IO = 3,      /* file could not be read or written */
    SMC_EXIT_INTERRUPTED = 130 /* SIGINT or SIGTERM (sweep, diagnose): the message says what was kept */
};

/* Each takes argv after the command name (argv[0] is the command). */
int smc_cmd_run(int argc, char **argv);
int smc_cmd_cycles(int argc, char **argv);
int smc_cmd_sweep(int argc, char **argv);
int smc_cmd_effects(int argc, char **argv);
int smc_cmd_synth(int argc, char **argv);
int smc_cmd_material(int argc, char **argv);
int smc_cmd_params(int argc, char **argv);
int smc_cmd_calibrate(int argc, char **argv);
int smc_cmd_diagnose(int argc, char **argv);
int smc_cmd_best(int argc, char **argv);

#endif
