/* The documentation a user reads (README.md and the docs/ pages) against the
 * program and the tree it describes:
 *  - every workflow page exists, is linked from the README and shows a
 *    command and a committed plot;
 *  - every `smc ...` / `build/smc ...` line of a ```sh block names a
 *    subcommand that `smc help` lists and `smc help SUB` accepts, with only
 *    options that `smc help SUB` names;
 *  - every relative link (and #anchor) points to an existing file (heading);
 *  - every test named as `suite/name` in docs/verification.md exists;
 *  - every command line of the workflow guides runs (scripts/docs-examples.sh
 *    --check), and the figures of docs/img/ are small.
 * Run from the repository root (make test does); $SMC_BIN is the program. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <ctype.h>
#include <time.h>

#include "fixtures.h"

#define NAMES 512 /* headings of one file, subcommands, test names */

/* The workflow pages the README promises, each with a worked example
 * (a ```sh block) and its plot (an image under docs/img/). */
static const char *const workflow_pages[] = {"docs/design-sweep.md", "docs/cycle-study.md", "docs/embedding.md",
                                             "docs/diagnosis.md",    "docs/calibration.md", "docs/paper-actuator.md"};
/* Reference pages the README links. */
static const char *const reference_pages[] = {"docs/verification.md", "docs/performance.md", "docs/outputs.md",
                                              "docs/model.md"};

typedef struct {
    char *v[NAMES];
    int n;
} names;

static void names_add(names *s, const char *text, size_t len)
{
    cr_assert_lt(s->n, NAMES, "too many names");
    s->v[s->n] = strndup(text, len);
    s->n++;
}

static int names_has(const names *s, const char *text)
{
    for (int k = 0; k < s->n; k++)
        if (!strcmp(s->v[k], text))
            return 1;
    return 0;
}

static void names_free(names *s)
{
    for (int k = 0; k < s->n; k++)
        free(s->v[k]);
    s->n = 0;
}

/* README.md and every .md file in docs/, as paths (caller frees). */
static int doc_files(char *paths[64])
{
    int n = 0;
    paths[n++] = strdup("README.md");
    DIR *d = opendir("docs");
    struct dirent *e;
    cr_assert(d, "docs/ is missing");
    while ((e = readdir(d)) && n < 64) {
        size_t l = strlen(e->d_name);
        if (l > 3 && !strcmp(e->d_name + l - 3, ".md")) {
            char p[FX_PATH];
            snprintf(p, sizeof p, "docs/%s", e->d_name);
            paths[n++] = strdup(p);
        }
    }
    closedir(d);
    return n;
}

/* Next line of *text (NUL-terminated copy in buf, without the newline). */
static int next_line(const char **text, char *buf, size_t len)
{
    if (!**text)
        return 0;
    const char *nl = strchr(*text, '\n');
    size_t n = nl ? (size_t)(nl - *text) : strlen(*text);
    if (n >= len)
        n = len - 1;
    memcpy(buf, *text, n);
    buf[n] = '\0';
    *text = nl ? nl + 1 : *text + strlen(*text);
    return 1;
}

static int is_fence(const char *line)
{
    while (*line == ' ')
        line++;
    return !strncmp(line, "```", 3);
}

/* GitHub's anchor for a heading: lower case, letters, digits, '-' and '_'
 * kept, spaces to '-', other ASCII dropped; of the non-ASCII characters the
 * punctuation and symbols this repository's headings use (dashes, arrows,
 * the Latin-1 signs) are dropped, the rest (letters) kept. */
static void slug(const char *heading, char *out, size_t len)
{
    const unsigned char *s = (const unsigned char *)heading;
    size_t n = 0;
    while (*s && n + 4 < len) {
        if (*s < 0x80) {
            if (isalnum(*s) || *s == '-' || *s == '_')
                out[n++] = (char)tolower(*s);
            else if (*s == ' ')
                out[n++] = '-';
            s++;
            continue;
        }
        int k = *s >= 0xf0 ? 4 : *s >= 0xe0 ? 3 : 2;
        unsigned cp = k == 2 ? (s[0] & 0x1fu) << 6 | (s[1] & 0x3fu)
                    : k == 3 ? (s[0] & 0x0fu) << 12 | (s[1] & 0x3fu) << 6 | (s[2] & 0x3fu)
                             : 0x10000;
        int drop = (cp >= 0xa0 && cp <= 0xbf) || cp == 0xd7 || cp == 0xf7 || (cp >= 0x2000 && cp <= 0x2bff);
        for (int j = 0; j < k && s[j]; j++)
            if (!drop)
                out[n++] = (char)s[j];
        s += k;
    }
    out[n] = '\0';
}

/* The anchors of a markdown file's headings (outside code blocks). */
static void anchors(const char *path, names *out)
{
    char *text = fx_slurp(path), line[4096], a[512];
    const char *p = text;
    int fenced = 0;
    cr_assert(text, "%s is missing", path);
    while (next_line(&p, line, sizeof line)) {
        if (is_fence(line)) {
            fenced = !fenced;
            continue;
        }
        if (fenced || line[0] != '#')
            continue;
        char *h = line;
        while (*h == '#')
            h++;
        if (*h != ' ')
            continue;
        slug(h + 1, a, sizeof a);
        char unique[560];
        snprintf(unique, sizeof unique, "%s", a);
        for (int k = 1; names_has(out, unique); k++) /* GitHub numbers repeated headings */
            snprintf(unique, sizeof unique, "%s-%d", a, k);
        names_add(out, unique, strlen(unique));
    }
    free(text);
}

Test(docs, workflow_pages_exist_and_the_readme_links_them)
{
    char *readme = fx_slurp("README.md"), link[128];
    cr_assert(readme, "README.md is missing");
    for (size_t k = 0; k < sizeof workflow_pages / sizeof *workflow_pages + sizeof reference_pages / sizeof *reference_pages; k++) {
        int workflow = k < sizeof workflow_pages / sizeof *workflow_pages;
        const char *page = workflow ? workflow_pages[k] : reference_pages[k - sizeof workflow_pages / sizeof *workflow_pages];
        char *text = fx_slurp(page);
        cr_assert(text, "%s is missing", page);
        cr_expect(!strncmp(text, "# ", 2), "%s does not open with a title", page);
        snprintf(link, sizeof link, "](%s)", page);
        cr_expect(strstr(readme, link), "README.md does not link %s", page);
        if (workflow) {
            cr_expect(strstr(text, "```sh\n"), "%s has no worked example (a ```sh block)", page);
            cr_expect(strstr(text, "](img/") && strstr(text, ".png)"), "%s shows no plot from docs/img/", page);
        }
        free(text);
    }
    cr_expect(strstr(readme, "\n## Limits\n"), "README.md has no Limits section");
    cr_expect(strstr(readme, "make run ") && strstr(readme, "make test "), "README.md lost the two commands");
    free(readme);
}

/* The subcommands `smc help` lists under "Commands:". */
static void subcommands(const char *dir, names *out)
{
    const char *args[] = {"help", NULL};
    char path[FX_PATH], line[512];
    cr_assert_eq(fx_run_smc(dir, args), 0, "smc help failed");
    snprintf(path, sizeof path, "%s/stdout.txt", dir);
    char *text = fx_slurp(path);
    const char *p = strstr(text ? text : "", "Commands:\n");
    cr_assert(p, "smc help lists no commands");
    p += strlen("Commands:\n");
    while (next_line(&p, line, sizeof line) && !strncmp(line, "  ", 2) && isalpha((unsigned char)line[2])) {
        size_t n = strcspn(line + 2, " ");
        names_add(out, line + 2, n);
    }
    free(text);
    cr_assert_geq(out->n, 9, "smc help lists %d commands", out->n);
}

/* `smc help SUB` (SUB NULL: `smc --help`): its exit status and text. */
static int help_text(const char *dir, const char *sub, char **text)
{
    const char *a[] = {"help", sub, NULL}, *b[] = {"--help", NULL};
    char path[FX_PATH];
    int rc = fx_run_smc(dir, sub ? a : b);
    snprintf(path, sizeof path, "%s/stdout.txt", dir);
    *text = fx_slurp(path);
    return rc;
}

/* Check one command line (continuations joined, comment stripped); returns
 * 1 when it was an smc command. */
static int check_command(const char *dir, const names *subs, const char *file, const char *cmd)
{
    char copy[4096], *tok, *save;
    snprintf(copy, sizeof copy, "%s", cmd);
    tok = strtok_r(copy, " \t", &save);
    if (!tok || (strcmp(tok, "smc") && strcmp(tok, "build/smc")))
        return 0;
    char *sub = strtok_r(NULL, " \t", &save), *help;
    cr_assert(sub, "%s: '%s' names no subcommand", file, cmd);
    int top = sub[0] == '-';
    if (!top) {
        cr_expect(names_has(subs, sub), "%s: 'smc %s' is not a subcommand listed by smc help (%s)", file, sub, cmd);
    }
    cr_expect_eq(help_text(dir, top ? NULL : sub, &help), 0, "%s: 'smc help %s' does not exit 0", file, sub);
    /* every option must be named by the subcommand's help */
    for (const char *o = strstr(cmd, "--"); o; o = strstr(o + 2, "--")) {
        if (o > cmd && (isalnum((unsigned char)o[-1]) || o[-1] == '-'))
            continue; /* inside a word */
        size_t n = 2;
        while (isalnum((unsigned char)o[n]) || o[n] == '-')
            n++;
        if (n == 2)
            continue;
        char opt[64];
        snprintf(opt, sizeof opt, "%.*s", (int)n, o);
        int found = 0;
        for (const char *h = help ? strstr(help, opt) : NULL; h && !found; h = strstr(h + 1, opt))
            found = !(isalnum((unsigned char)h[n]) || h[n] == '-');
        cr_expect(found, "%s: option %s of 'smc %s' is not in 'smc help %s' (%s)", file, opt, sub, top ? "" : sub, cmd);
    }
    free(help);
    return 1;
}

Test(docs, command_lines_use_real_subcommands_and_options, .timeout = 60)
{
    char dir[FX_DIR], *paths[64], line[4096], cmd[8192];
    names subs = {.n = 0};
    fx_mkdtemp(dir);
    subcommands(dir, &subs);
    int n = doc_files(paths), total = 0;
    for (int f = 0; f < n; f++) {
        char *text = fx_slurp(paths[f]);
        const char *p = text;
        int in_sh = 0, fenced = 0, count = 0;
        cr_assert(text, "%s is unreadable", paths[f]);
        cmd[0] = '\0';
        while (next_line(&p, line, sizeof line)) {
            if (is_fence(line)) {
                const char *l = line + strspn(line, " ");
                fenced = !fenced;
                in_sh = fenced && !strcmp(l, "```sh");
                continue;
            }
            if (!in_sh)
                continue;
            char *hash = line[0] == '#' ? line : strstr(line, " #");
            if (hash)
                *hash = '\0';
            size_t l = strlen(line);
            while (l && (line[l - 1] == ' ' || line[l - 1] == '\t'))
                line[--l] = '\0';
            int more = l && line[l - 1] == '\\';
            if (more)
                line[--l] = '\0';
            strncat(cmd, line + (cmd[0] ? strspn(line, " ") : 0), sizeof cmd - strlen(cmd) - 2);
            if (more) {
                strcat(cmd, " ");
                continue;
            }
            const char *c = cmd + strspn(cmd, " ");
            count += check_command(dir, &subs, paths[f], c);
            cmd[0] = '\0';
        }
        if (strstr(paths[f], "design-sweep.md") || strstr(paths[f], "cycle-study.md"))
            cr_expect_geq(count, 1, "%s has no smc command line in a ```sh block", paths[f]);
        total += count;
        free(text);
        free(paths[f]);
    }
    cr_log_info("%d smc command lines checked in %d files", total, n);
    cr_expect_geq(total, 20, "only %d smc command lines found", total);
    names_free(&subs);
    fx_rmtree(dir);
}

/* Every command line of the workflow guides runs: scripts/docs-examples.sh
 * --check runs them as printed, in order, in a temporary folder, checks that
 * the figures the guides show were written, and names each line that fails
 * (which lines it skips, and why, is in its header).  At least 20 must run. */
Test(docs, guide_commands_run, .timeout = 300)
{
    char dir[FX_DIR], log[FX_PATH], cmd[2 * FX_PATH];
    struct timespec t0, t1;
    if (system("command -v gnuplot >/dev/null 2>&1"))
        cr_skip_test("gnuplot is not installed: the guides' figures cannot be drawn");
    fx_mkdtemp(dir);
    snprintf(log, sizeof log, "%s/log.txt", dir);
    snprintf(cmd, sizeof cmd, "sh scripts/docs-examples.sh --check >'%s' 2>&1", log);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    int st = system(cmd);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    char *text = fx_slurp(log);
    cr_assert(text, "scripts/docs-examples.sh --check wrote nothing");
    int run = -1, skipped = -1, failed = -1, missing = -1;
    const char *sum = NULL;
    for (const char *q = strstr(text, "docs-examples: "); q; q = strstr(q + 1, "docs-examples: "))
        if (sscanf(q, "docs-examples: %d lines run, %d skipped, %d failed; %d figures missing", &run, &skipped,
                   &failed, &missing) == 4)
            sum = q;
    cr_expect(st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 0, "scripts/docs-examples.sh --check failed:\n%s", text);
    cr_assert(sum, "no summary line:\n%s", text);
    cr_expect_eq(failed, 0, "%d guide command lines failed:\n%s", failed, text);
    cr_expect_eq(missing, 0, "%d figures the guides show were not written:\n%s", missing, text);
    cr_expect_geq(run, 20, "only %d guide command lines ran:\n%s", run, text);
    cr_log_info("%.*s (%.1f s wall)", (int)strcspn(sum, "\n"), sum,
                (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    free(text);
    fx_rmtree(dir);
}

/* The figures of docs/img/ stay small enough to commit: under 100 kB each. */
Test(docs, figures_are_small)
{
    DIR *d = opendir("docs/img");
    struct dirent *e;
    struct stat sb;
    int n = 0;
    cr_assert(d, "docs/img/ is missing");
    while ((e = readdir(d))) {
        char p[FX_PATH];
        size_t l = strlen(e->d_name);
        if (l < 5 || strcmp(e->d_name + l - 4, ".png"))
            continue;
        snprintf(p, sizeof p, "docs/img/%s", e->d_name);
        cr_assert_eq(stat(p, &sb), 0, "%s", p);
        cr_expect_lt(sb.st_size, 100000, "%s: %lld bytes", p, (long long)sb.st_size);
        n++;
    }
    closedir(d);
    cr_expect_geq(n, 19, "only %d figures in docs/img/", n);
}

/* Strip `code spans` (replaced by spaces) so that brackets in code are not
 * taken for links. */
static void blank_code_spans(char *line)
{
    for (char *s = strchr(line, '`'); s; s = strchr(s, '`')) {
        char *e = strchr(s + 1, '`');
        if (!e)
            break;
        memset(s, ' ', (size_t)(e - s + 1));
        s = e + 1;
    }
}

Test(docs, every_relative_link_points_to_an_existing_file_and_heading)
{
    char *paths[64], line[4096];
    int n = doc_files(paths), links = 0, anchored = 0;
    for (int f = 0; f < n; f++) {
        char *text = fx_slurp(paths[f]), base[FX_PATH];
        const char *p = text, *slash = strrchr(paths[f], '/');
        int fenced = 0, lineno = 0;
        snprintf(base, sizeof base, "%.*s", slash ? (int)(slash - paths[f] + 1) : 0, paths[f]);
        while (next_line(&p, line, sizeof line)) {
            lineno++;
            if (is_fence(line)) {
                fenced = !fenced;
                continue;
            }
            if (fenced)
                continue;
            blank_code_spans(line);
            for (char *s = strstr(line, "]("); s; s = strstr(s + 2, "](")) {
                char *t = s + 2, *e = strchr(t, ')');
                if (!e)
                    continue;
                char target[1024], file[FX_PATH + 1024];
                snprintf(target, sizeof target, "%.*s", (int)(e - t), t);
                if (!strncmp(target, "http://", 7) || !strncmp(target, "https://", 8) || !strncmp(target, "mailto:", 7))
                    continue;
                char *hash = strchr(target, '#');
                if (hash)
                    *hash++ = '\0';
                if (target[0])
                    snprintf(file, sizeof file, "%s%s", base, target);
                else
                    snprintf(file, sizeof file, "%s", paths[f]);
                links++;
                cr_expect(fx_exists(file), "%s:%d: link to %s: no such file", paths[f], lineno, file);
                size_t fl = strlen(file);
                if (hash && fl > 3 && !strcmp(file + fl - 3, ".md") && fx_exists(file)) {
                    names a = {.n = 0};
                    anchors(file, &a);
                    anchored++;
                    cr_expect(names_has(&a, hash), "%s:%d: link to %s#%s: no such heading", paths[f], lineno, file, hash);
                    names_free(&a);
                }
            }
        }
        free(text);
        free(paths[f]);
    }
    cr_log_info("%d relative links checked, %d with an anchor", links, anchored);
    cr_expect_geq(links, 60, "only %d relative links found", links);
    cr_expect_geq(anchored, 20, "only %d anchored links found", anchored);
}

/* Every Test(suite, name) of tests/test_*.c, as "suite/name"; the suites. */
static void all_tests(names *tests, names *suites)
{
    DIR *d = opendir("tests");
    struct dirent *e;
    cr_assert(d, "tests/ is missing");
    while ((e = readdir(d))) {
        if (strncmp(e->d_name, "test_", 5) || !strstr(e->d_name, ".c"))
            continue;
        char path[FX_PATH];
        snprintf(path, sizeof path, "tests/%s", e->d_name);
        char *text = fx_slurp(path);
        for (const char *t = text ? strstr(text, "\nTest(") : NULL; t; t = strstr(t + 1, "\nTest(")) {
            const char *s = t + 6, *c = strchr(s, ',');
            if (!c)
                break;
            const char *m = c + 1 + strspn(c + 1, " "), *me = m + strspn(m, "abcdefghijklmnopqrstuvwxyz"
                                                                                 "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_");
            char full[512];
            snprintf(full, sizeof full, "%.*s/%.*s", (int)(c - s), s, (int)(me - m), m);
            names_add(tests, full, strlen(full));
            char suite[128];
            snprintf(suite, sizeof suite, "%.*s", (int)(c - s), s);
            if (!names_has(suites, suite))
                names_add(suites, suite, strlen(suite));
        }
        free(text);
    }
    closedir(d);
}

Test(docs, tests_named_in_verification_exist)
{
    names tests = {.n = 0}, suites = {.n = 0};
    all_tests(&tests, &suites);
    cr_assert_geq(tests.n, 100, "found only %d tests", tests.n);
    char *text = fx_slurp("docs/verification.md");
    cr_assert(text, "docs/verification.md is missing");
    int named = 0;
    for (char *s = strchr(text, '`'); s; s = strchr(s, '`')) {
        char *e = strchr(s + 1, '`');
        if (!e)
            break;
        char span[512], *sl;
        snprintf(span, sizeof span, "%.*s", (int)(e - s - 1), s + 1);
        s = e + 1;
        if (!(sl = strchr(span, '/')) || strchr(sl + 1, '/') || strspn(sl + 1, "abcdefghijklmnopqrstuvwxyz"
                                                                          "ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_") !=
                                                                      strlen(sl + 1))
            continue;
        char suite[128];
        snprintf(suite, sizeof suite, "%.*s", (int)(sl - span), span);
        if (!names_has(&suites, suite))
            continue; /* a path, not a test */
        named++;
        cr_expect(names_has(&tests, span), "docs/verification.md names %s, which is no Test() in tests/", span);
    }
    cr_log_info("%d tests named in docs/verification.md", named);
    cr_expect_geq(named, 60, "docs/verification.md names only %d tests", named);
    free(text);
    names_free(&tests);
    names_free(&suites);
}
