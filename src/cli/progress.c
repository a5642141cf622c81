/* Progress lines on stderr: rewritten in place on a terminal, plain and
 * periodic off one (logs, nohup), so a long run shows that it is alive. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "util/internal.h"

#define TTY_PERIOD_S 0.2      /* a terminal line changes at most this often */
#define LOG_PERIOD_S 10.0     /* default period off a terminal */
#define PERIOD_MAX_S 86400.0

int smc_cli_progress_init(smc_cli_progress *pg, const char *cmd)
{
    const char *env = getenv("SMC_PROGRESS_PERIOD_S");
    pg->cmd = cmd;
    pg->tty = isatty(2);
    pg->period_s = LOG_PERIOD_S;
    pg->open = 0;
    pg->start_s = pg->last_s = smc_now_s();
    if (!env || !*env)
        return SMC_EXIT_OK;
    return smc_cli_number(cmd, "SMC_PROGRESS_PERIOD_S (seconds; 0: no progress lines off a terminal)", env, 0,
                          PERIOD_MAX_S, &pg->period_s);
}

/* "12.3 s", "4 min 05 s" or "2 h 03 min". */
static void duration(char *buf, size_t len, double s)
{
    long m = lround(s) / 60;
    if (s < 60)
        snprintf(buf, len, "%.1f s", s);
    else if (m < 60)
        snprintf(buf, len, "%ld min %02ld s", m, lround(s) % 60);
    else
        snprintf(buf, len, "%ld h %02ld min", m / 60, m % 60);
}

void smc_cli_progress_show(smc_cli_progress *pg, double frac, double eta_s, const char *what)
{
    double t = smc_now_s(), el = t - pg->start_s;
    int done = frac >= 1;
    if (pg->tty ? !done && t - pg->last_s < TTY_PERIOD_S && pg->open
                : pg->period_s <= 0 || t - pg->last_s < pg->period_s)
        return;
    char elapsed[32], eta[32];
    if (eta_s < 0)
        eta_s = frac > 0 ? el * (1 - frac) / frac : 0;
    duration(elapsed, sizeof elapsed, el);
    duration(eta, sizeof eta, done ? 0 : eta_s);
    fprintf(stderr, "%ssmc %s: %s, %d %%, elapsed %s, ETA %s%s", pg->tty ? "\r" : "", pg->cmd, what,
            (int)(100 * fmin(frac, 1)), elapsed, eta, pg->tty ? "   " : "\n");
    pg->last_s = t;
    pg->open = pg->tty;
    if (done)
        smc_cli_progress_end(pg);
}

void smc_cli_progress_end(smc_cli_progress *pg)
{
    if (pg->open)
        fputc('\n', stderr);
    pg->open = 0;
}
