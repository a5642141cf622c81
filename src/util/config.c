/* INI config files and --set assignments -> smc_params, through the registry.
 *
 * inih does the INI syntax; a line-counting reader gives the handler the line
 * number (the distro library is built without INI_HANDLER_LINENO) and lets us
 * see raw lines for checks inih cannot report (empty unknown sections, lines
 * longer than inih's buffer, indented lines taken as continuations). */
#include "smc/config.h"
#include "util/config_impl.h"

#include "util/config_suggest.h"
#include "util/params_impl.h"
#include "util/internal.h"

#include <ctype.h>
#include <errno.h>
#include <ini.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define NAME_LEN 64    /* longest section or key compared for suggestions */
#define MAX_SECTIONS 32
#define SUGGEST_LEN 160
#define LONG_LINE_MAX (2 * SMC_PATH_LEN) /* key lines longer than inih's buffer, read here */

/* ---- near-miss suggestions ------------------------------------------- */

/* The distance if it is at most limit, else limit + 1: the length difference
 * bounds it from below and the minimum of a row never falls in later rows
 * (a suggestion only wants distances up to 3, so most candidates stop early). */
static int distance_within(const char *a, const char *b, int limit)
{
    /* Three rolling rows of the optimal-string-alignment table. */
    int r0[NAME_LEN], r1[NAME_LEN], r2[NAME_LEN];
    int *pp = r0, *prev = r1, *cur = r2;
    size_t la = strnlen(a, NAME_LEN - 1), lb = strnlen(b, NAME_LEN - 1);
    if ((la > lb ? la - lb : lb - la) > (size_t)limit)
        return limit + 1;
    for (size_t j = 0; j <= lb; j++)
        prev[j] = (int)j;
    for (size_t i = 1; i <= la; i++) {
        int row_min = (int)i;
        cur[0] = (int)i;
        for (size_t j = 1; j <= lb; j++) {
            int ca = tolower((unsigned char)a[i - 1]), cb = tolower((unsigned char)b[j - 1]);
            int d = prev[j - 1] + (ca != cb);
            if (prev[j] + 1 < d)
                d = prev[j] + 1;
            if (cur[j - 1] + 1 < d)
                d = cur[j - 1] + 1;
            if (i > 1 && j > 1 && ca == tolower((unsigned char)b[j - 2]) &&
                tolower((unsigned char)a[i - 2]) == cb && pp[j - 2] + 1 < d)
                d = pp[j - 2] + 1; /* transposition */
            cur[j] = d;
            row_min = d < row_min ? d : row_min;
        }
        int *t = pp;
        pp = prev;
        prev = cur;
        cur = t;
        if (row_min > limit)
            return limit + 1;
    }
    return prev[lb] > limit ? limit + 1 : prev[lb];
}

int smc_config_distance(const char *a, const char *b)
{
    return distance_within(a, b, 2 * NAME_LEN);
}

#define SUGGEST_MAX 3 /* the largest distance close_enough accepts */

/* A typo, not a different word: few edits, and not a rewrite of a short word. */
static int close_enough(int d, const char *word)
{
    return d <= SUGGEST_MAX && (size_t)d < strlen(word);
}

int smc_config_nearest(const char *word, const char *const *cands, size_t n)
{
    int best = -1, best_d = INT_MAX;
    for (size_t i = 0; i < n; i++) {
        int d = distance_within(word, cands[i], SUGGEST_MAX);
        if (d < best_d) {
            best_d = d;
            best = (int)i;
        }
    }
    return best >= 0 && close_enough(best_d, word) ? best : -1;
}

/* Registry sections in table order (each once). */
static size_t registry_sections(const char *out[MAX_SECTIONS])
{
    size_t n, ns = 0;
    const smc_param_info *t = smc_param_table(&n);
    for (size_t i = 0; i < n; i++)
        if (ns < MAX_SECTIONS && (ns == 0 || strcmp(out[ns - 1], t[i].section)))
            out[ns++] = t[i].section;
    return ns;
}

static int known_section(const char *section)
{
    const char *secs[MAX_SECTIONS];
    size_t ns = registry_sections(secs);
    for (size_t i = 0; i < ns; i++)
        if (!strcmp(secs[i], section))
            return 1;
    return 0;
}

/* "; did you mean 'sma.Ms_C'?" for the registry key nearest to section.key,
 * counting a key found in another section as one edit; "" when none is close. */
static void suggest_key(const char *section, const char *key, char *buf, size_t len)
{
    char full[2 * NAME_LEN + 2], cand[2 * NAME_LEN + 2];
    size_t n;
    const smc_param_info *t = smc_param_table(&n), *best = NULL;
    int best_d = INT_MAX;
    snprintf(full, sizeof full, "%s.%s", section, key);
    for (size_t i = 0; i < n; i++) {
        snprintf(cand, sizeof cand, "%s.%s", t[i].section, t[i].key);
        int d = distance_within(full, cand, SUGGEST_MAX);
        int dk = distance_within(key, t[i].key, SUGGEST_MAX) + (strcmp(section, t[i].section) != 0);
        if (dk < d)
            d = dk;
        if (d < best_d) {
            best_d = d;
            best = &t[i];
        }
    }
    buf[0] = '\0';
    if (best && close_enough(best_d, full))
        snprintf(buf, len, "; did you mean '%s.%s'?", best->section, best->key);
}

void smc_config_suggest_name(const char *name, char *buf, size_t len)
{
    char section[NAME_LEN];
    const char *dot = strchr(name, '.');
    if (!dot) {
        suggest_key("", name, buf, len);
        return;
    }
    snprintf(section, sizeof section, "%.*s", (int)(dot - name < NAME_LEN - 1 ? dot - name : NAME_LEN - 1), name);
    suggest_key(section, dot + 1, buf, len);
}

static void suggest_section(const char *section, char *buf, size_t len)
{
    const char *secs[MAX_SECTIONS];
    size_t ns = registry_sections(secs);
    int i = smc_config_nearest(section, secs, ns);
    buf[0] = '\0';
    if (i >= 0)
        snprintf(buf, len, "; did you mean [%s]?", secs[i]);
}

/* The registry entry for section.key, or NULL with "WHERE: unknown ..." in err. */
static const smc_param_info *lookup(const char *section, const char *key, const char *where,
                                    smc_error *err)
{
    const smc_param_info *info = smc_param_find(section, key);
    char hint[SUGGEST_LEN];
    if (info)
        return info;
    if (!known_section(section)) {
        suggest_section(section, hint, sizeof hint);
        if (!hint[0]) /* no section is close: maybe the key alone is */
            suggest_key(section, key, hint, sizeof hint);
        smc_error_set(err, SMC_EKEY, "%s: unknown section [%s]%s", where, section, hint);
        return NULL;
    }
    suggest_key(section, key, hint, sizeof hint);
    smc_error_set(err, SMC_EKEY, "%s: unknown key '%s' in [%s]%s", where, key, section, hint);
    return NULL;
}

/* ---- applying one value ---------------------------------------------- */

/* What follows the registry's own "sec.key = 'text'" (or "sec.key") prefix, so
 * callers can put their own location in front of it. */
static const char *detail_after_key(const char *msg, const smc_param_info *info,
                                    const char *text)
{
    char pre[2 * NAME_LEN + SMC_PATH_LEN + 8];
    size_t l;
    snprintf(pre, sizeof pre, "%s.%s = '%s'", info->section, info->key, text);
    l = strlen(pre);
    if (!strncmp(msg, pre, l))
        return msg + l;
    snprintf(pre, sizeof pre, "%s.%s", info->section, info->key);
    l = strlen(pre);
    return strncmp(msg, pre, l) ? msg : msg + l;
}

/* dir/value for a relative path (dir NULL: keep value). */
static int resolve_path(const char *dir, const char *value, char *out, size_t len)
{
    int n = dir && value[0] && value[0] != '/' ? snprintf(out, len, "%s/%s", dir, value)
                                               : snprintf(out, len, "%s", value);
    return n >= 0 && (size_t)n < len ? SMC_OK : SMC_ERANGE;
}

/* Set one registry field from text; messages start with where
 * ("FILE:LINE: [sec] key = 'text'" or "--set sec.key=text").  Relative path
 * keys are resolved against dir. */
static int apply_value(smc_params *p, const smc_param_info *info, const char *value,
                       const char *dir, const char *where, smc_error *err)
{
    char range[160], path[SMC_PATH_LEN];
    smc_error sub = {0, ""};
    smc_param_range_text(info, range, sizeof range);
    if (!value[0] && info->type != SMC_PT_STRING)
        return smc_error_set(err, SMC_EPARSE, "%s: no value given; allowed: %s", where, range);
    if (info->type == SMC_PT_STRING && !strcmp(info->key, "table_file")) {
        if (resolve_path(dir, value, path, sizeof path))
            return smc_error_set(err, SMC_ERANGE, "%s: resolved path longer than %d characters",
                                 where, SMC_PATH_LEN - 1);
        value = path;
    }
    if (smc_param_set_text(p, info, value, &sub) == SMC_OK)
        return SMC_OK;
    const char *tail = detail_after_key(sub.msg, info, value);
    return smc_error_set(err, sub.code, "%s%s%s", where, tail[0] == ':' ? "" : ": ", tail);
}

/* ---- reading a file ---------------------------------------------------- */

typedef struct cfg_ctx {
    const char *path; /* as given, for messages */
    char *dir;        /* absolute directory of the file, for relative paths */
    FILE *f;
    char *buf;        /* getline buffer */
    size_t cap;
    int lineno;       /* physical line last handed to inih */
    int indented;     /* that line starts with blanks and is not a comment */
    smc_params *p;
    const smc_param_info *table;
    size_t n;
    int *seen;        /* line that set each registry entry, 0 = not set */
    smc_error err;    /* first error */
    int err_line;     /* its line, 0 = none */
    char *long_value; /* value of a key line too long for inih (see long_key_line) */
    int long_line;    /* its line, 0 = none */
} cfg_ctx;

/* Keep only the first (lowest-line) error. */
static void ctx_fail(cfg_ctx *c, int line, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void ctx_fail(cfg_ctx *c, int line, int code, const char *fmt, ...)
{
    if (c->err_line && c->err_line <= line)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(c->err.msg, sizeof c->err.msg, fmt, ap);
    va_end(ap);
    c->err.code = code;
    c->err_line = line;
}

static void ctx_keep(cfg_ctx *c, int line, const smc_error *e)
{
    ctx_fail(c, line, e->code, "%s", e->msg);
}

/* A section header naming no registry section is an error even with no keys. */
static void check_section_line(cfg_ctx *c, const char *s)
{
    char name[NAME_LEN], where[SMC_PATH_LEN + 16];
    const char *end = strchr(s + 1, ']');
    smc_error e;
    if (!end || (size_t)(end - s - 1) >= sizeof name)
        return; /* inih reports the syntax */
    memcpy(name, s + 1, (size_t)(end - s - 1));
    name[end - s - 1] = '\0';
    if (known_section(name))
        return;
    snprintf(where, sizeof where, "%s:%d", c->path, c->lineno);
    lookup(name, "", where, &e);
    ctx_keep(c, c->lineno, &e);
}

/* inih's end of a name or value: the first of chars, or an inline comment
 * (';' after a blank), as ini.c's find_chars_or_comment (inline comments on). */
static const char *ini_end(const char *s, const char *chars)
{
    int was_space = 0;
    while (*s && (!chars || !strchr(chars, *s)) && !(was_space && *s == ';')) {
        was_space = isspace((unsigned char)*s);
        s++;
    }
    return s;
}

/* Is key[0..kl) the name of a text-valued registry key (table_file,
 * shape_times_s)?  Only those can need long lines; a number never does. */
static int string_key(const cfg_ctx *c, const char *key, size_t kl)
{
    for (size_t i = 0; i < c->n; i++)
        if (c->table[i].type == SMC_PT_STRING && strlen(c->table[i].key) == kl && !strncmp(c->table[i].key, key, kl))
            return 1;
    return 0;
}

/* A "key = value" line longer than inih's line buffer (the distro library
 * has 200 characters, a table_file path may have SMC_PATH_LEN - 1): split it
 * here the way inih would, keep the value in c->long_value and hand inih a
 * stand-in "key = -" line; on_key takes the kept value for this line.  So
 * that whatever smc_config_write writes reads back.  -1: not a line of a
 * text key; SMC_ERANGE: longer than LONG_LINE_MAX. */
static int long_key_line(cfg_ctx *c, const char *t, char *str, int num)
{
    if (*t == '[')
        return -1;
    if (strcspn(t, "\r\n") > LONG_LINE_MAX)
        return SMC_ERANGE;
    const char *end = ini_end(t, "=:");
    size_t kl = (size_t)(end - t);
    while (kl && isspace((unsigned char)t[kl - 1]))
        kl--;
    if ((*end != '=' && *end != ':') || kl == 0 || kl + 6 > (size_t)num || !string_key(c, t, kl))
        return -1;
    const char *v = end + 1, *ve = ini_end(v, NULL);
    while (v < ve && isspace((unsigned char)*v))
        v++;
    while (ve > v && isspace((unsigned char)ve[-1]))
        ve--;
    char *val = malloc((size_t)(ve - v) + 1);
    if (!val)
        return SMC_ENOMEM;
    memcpy(val, v, (size_t)(ve - v));
    val[ve - v] = '\0';
    free(c->long_value);
    c->long_value = val;
    c->long_line = c->lineno;
    snprintf(str, (size_t)num, "%.*s = -\n", (int)kl, t);
    return SMC_OK;
}

/* fgets-style reader for inih that counts lines and inspects them first. */
static char *read_line(char *str, int num, void *stream)
{
    cfg_ctx *c = stream;
    /* Only the first error is reported: stop there rather than compute a
     * did-you-mean for every later line (a large garbage file would cost
     * one registry scan per line). */
    if (c->err_line)
        return NULL;
    ssize_t n = getline(&c->buf, &c->cap, c->f);
    if (n < 0)
        return NULL;
    c->lineno++;
    const char *s = c->buf + (c->lineno == 1 && !strncmp(c->buf, "\xEF\xBB\xBF", 3) ? 3 : 0);
    const char *t = s + strspn(s, " \t");
    c->indented = t > s && *t && !strchr(";#\r\n", *t);
    if (*t == '[')
        check_section_line(c, t);
    if (n >= num) { /* inih would split it (comments may be long) */
        int lk = !strchr(";#", *t) && t == s ? long_key_line(c, t, str, num) : -1;
        if (lk == SMC_OK)
            return str;
        if (lk == SMC_ENOMEM)
            ctx_fail(c, c->lineno, SMC_ENOMEM, "%s:%d: out of memory", c->path, c->lineno);
        else if (!strchr(";#", *t))
            ctx_fail(c, c->lineno, SMC_EPARSE, "%s:%d: line longer than %d characters",
                     c->path, c->lineno, lk == SMC_ERANGE ? LONG_LINE_MAX : num - 2);
        n = num - 1;
    }
    memcpy(str, c->buf, (size_t)n);
    str[n] = '\0';
    return str;
}

static int on_key(void *user, const char *section, const char *name, const char *value)
{
    cfg_ctx *c = user;
    if (c->long_line == c->lineno && c->long_value)
        value = c->long_value; /* the line inih saw was a stand-in */
    char where[SMC_PATH_LEN + 2 * NAME_LEN + SMC_PATH_LEN + 32];
    smc_error e;
    snprintf(where, sizeof where, "%s:%d", c->path, c->lineno);
    if (!section[0]) {
        ctx_fail(c, c->lineno, SMC_EPARSE, "%s: key '%s' before any [section]", where, name);
        return 0;
    }
    const smc_param_info *info = lookup(section, name, where, &e);
    if (!info) {
        ctx_keep(c, c->lineno, &e);
        return 0;
    }
    size_t i = (size_t)(info - c->table);
    if (c->seen[i]) {
        if (c->indented)
            ctx_fail(c, c->lineno, SMC_EPARSE, "%s: indented line is read as a continuation of [%s] %s; remove the indentation",
                     where, section, name);
        else
            ctx_fail(c, c->lineno, SMC_EINVAL, "%s: duplicate key [%s] %s (first set on line %d)",
                     where, section, name, c->seen[i]);
        return 0;
    }
    c->seen[i] = c->lineno;
    snprintf(where, sizeof where, "%s:%d: [%s] %s = '%s'", c->path, c->lineno, section, name, value);
    if (apply_value(c->p, info, value, c->dir, where, &e)) {
        ctx_keep(c, c->lineno, &e);
        return 0;
    }
    return 1;
}

/* Text of line n of the open file (for syntax errors inih only numbers). */
static void quote_line(cfg_ctx *c, int n, char *out, size_t len)
{
    out[0] = '\0';
    rewind(c->f);
    for (int i = 1; i <= n && getline(&c->buf, &c->cap, c->f) >= 0; i++)
        if (i == n) {
            c->buf[strcspn(c->buf, "\r\n")] = '\0';
            snprintf(out, len, "%s", c->buf);
        }
}

/* Absolute directory of path, malloc'd; NULL if it cannot be formed. */
static char *abs_dir(const char *path)
{
    const char *slash = strrchr(path, '/');
    char cwd[SMC_PATH_LEN], *dir = malloc(2 * SMC_PATH_LEN);
    int dlen = slash ? (int)(slash - path) : 0;
    if (!dir)
        return NULL;
    if (path[0] == '/')
        snprintf(dir, 2 * SMC_PATH_LEN, "%.*s", dlen ? dlen : 1, path);
    else if (!getcwd(cwd, sizeof cwd))
        dir[0] = '\0';
    else if (dlen)
        snprintf(dir, 2 * SMC_PATH_LEN, "%s/%.*s", cwd, dlen, path);
    else
        snprintf(dir, 2 * SMC_PATH_LEN, "%s", cwd);
    if (!dir[0]) {
        free(dir);
        return NULL;
    }
    return dir;
}

/* A parse context over the open stream f named name (messages), with dir
 * (malloc'd, owned) the directory relative table files resolve against. */
static int ctx_init(cfg_ctx *c, const char *name, FILE *f, char *dir, smc_params *p, smc_error *err)
{
    memset(c, 0, sizeof *c);
    c->path = name;
    c->p = p;
    c->table = smc_param_table(&c->n);
    c->f = f;
    c->dir = dir;
    c->seen = calloc(c->n, sizeof *c->seen);
    if (!c->dir || !c->seen)
        return smc_error_set(err, c->seen ? SMC_EIO : SMC_ENOMEM, "cannot resolve the directory of config '%s'", name);
    return SMC_OK;
}

static int ctx_open(cfg_ctx *c, const char *path, smc_params *p, smc_error *err)
{
    FILE *f = fopen(path, "r");
    if (!f) {
        memset(c, 0, sizeof *c);
        return smc_error_set(err, SMC_EIO, "cannot open config '%s': %s", path, strerror(errno));
    }
    return ctx_init(c, path, f, abs_dir(path), p, err);
}

/* The text itself as the stream; relative table files resolve against the
 * working directory. */
static int ctx_open_string(cfg_ctx *c, const char *text, smc_params *p, smc_error *err)
{
    FILE *f = fmemopen((void *)text, strlen(text), "r");
    char cwd[SMC_PATH_LEN], *dir = NULL;
    if (!f) {
        memset(c, 0, sizeof *c);
        return smc_error_set(err, SMC_ENOMEM, "config string: cannot open it as a stream");
    }
    if (getcwd(cwd, sizeof cwd) && (dir = malloc(strlen(cwd) + 1)))
        strcpy(dir, cwd);
    return ctx_init(c, "<string>", f, dir, p, err);
}

static void ctx_close(cfg_ctx *c)
{
    if (c->f)
        fclose(c->f);
    free(c->dir);
    free(c->seen);
    free(c->buf);
    free(c->long_value);
}

static int ctx_parse(cfg_ctx *c, smc_error *err)
{
    int rc = ini_parse_stream(read_line, c, on_key, c);
    if (rc > 0 && (!c->err_line || rc < c->err_line)) {
        char text[200];
        quote_line(c, rc, text, sizeof text);
        ctx_fail(c, rc, SMC_EPARSE, "%s:%d: '%s' does not parse (expected [section] or key = value)",
                 c->path, rc, text);
    }
    if (c->err_line || ferror(c->f))
        return c->err_line ? smc_error_set(err, c->err.code, "%s", c->err.msg)
                           : smc_error_set(err, SMC_EIO, "cannot read config '%s'", c->path);
    return SMC_OK;
}

int smc_config_read(const char *path, smc_params *p, smc_error *err)
{
    cfg_ctx c;
    int rc = SMC_OK;
    SMC_TRY(ctx_open(&c, path, p, err)); /* c is closable even when this fails */
    SMC_TRY(ctx_parse(&c, err));
done:
    ctx_close(&c);
    return rc;
}

/* Does msg name the key full ("sma.H", not the prefix of "sma.H_min")? */
static int mentions(const char *msg, const char *full)
{
    size_t l = strlen(full);
    for (const char *s = strstr(msg, full); s; s = strstr(s + 1, full)) {
        int before = s > msg && (isalnum((unsigned char)s[-1]) || s[-1] == '_' || s[-1] == '.');
        int after = isalnum((unsigned char)s[l]) || s[l] == '_';
        if (!before && !after)
            return 1;
    }
    return 0;
}

/* Validation failure naming the file and where each key it mentions was set. */
static int invalid_set(const cfg_ctx *c, const smc_error *v, smc_error *err)
{
    char lines[SMC_ERROR_LEN / 2] = "", full[2 * NAME_LEN + 2];
    size_t used = 0;
    for (size_t i = 0; i < c->n; i++) {
        snprintf(full, sizeof full, "%s.%s", c->table[i].section, c->table[i].key);
        if (!mentions(v->msg, full) || used >= sizeof lines)
            continue;
        int k = c->seen[i] ? snprintf(lines + used, sizeof lines - used, "%s%s at line %d", used ? ", " : "", full, c->seen[i])
                           : snprintf(lines + used, sizeof lines - used, "%s%s is the default", used ? ", " : "", full);
        used += k > 0 ? (size_t)k : 0;
    }
    return smc_error_set(err, v->code, "%s: inconsistent parameters: %s%s%s%s", c->path, v->msg,
                         used ? " [" : "", lines, used ? "]" : "");
}

/* Defaults, the keys of the context opened with status opened, validation;
 * p untouched on failure. */
static int load_ctx(cfg_ctx *c, int opened, smc_params *tmp, smc_params *p, smc_error *err)
{
    smc_error v = {0, ""};
    int rc = SMC_OK;
    SMC_TRY(opened);
    SMC_TRY(ctx_parse(c, err));
    if (smc_params_validate(tmp, &v) != SMC_OK)
        SMC_TRY(invalid_set(c, &v, err));
    *p = *tmp;
done:
    ctx_close(c);
    return rc;
}

int smc_config_load(const char *path, smc_params *p, smc_error *err)
{
    cfg_ctx c;
    smc_params tmp;
    smc_params_default(&tmp);
    return load_ctx(&c, ctx_open(&c, path, &tmp, err), &tmp, p, err);
}

int smc_config_load_string(const char *text, smc_params *p, smc_error *err)
{
    cfg_ctx c;
    smc_params tmp;
    smc_params_default(&tmp);
    return load_ctx(&c, ctx_open_string(&c, text, &tmp, err), &tmp, p, err);
}

/* ---- --set ------------------------------------------------------------- */

static void trim(char *s)
{
    size_t a = strspn(s, " \t"), l = strlen(s);
    while (l > a && isspace((unsigned char)s[l - 1]))
        l--;
    memmove(s, s + a, l - a);
    s[l - a] = '\0';
}

int smc_config_apply_set(smc_params *p, const char *assignment, smc_error *err)
{
    char where[SMC_PATH_LEN + 2 * NAME_LEN + 16], name[2 * NAME_LEN + 2], value[SMC_PATH_LEN], hint[SUGGEST_LEN];
    const char *eq = strchr(assignment, '=');
    snprintf(where, sizeof where, "--set %s", assignment);
    if (!eq)
        return smc_error_set(err, SMC_EPARSE, "%s: expected section.key=value", where);
    if ((size_t)(eq - assignment) >= sizeof name)
        return smc_error_set(err, SMC_EKEY, "%s: key longer than %zu characters", where, sizeof name - 1);
    if (strlen(eq + 1) >= sizeof value)
        return smc_error_set(err, SMC_ERANGE, "%s: value longer than %zu characters", where, sizeof value - 1);
    snprintf(name, sizeof name, "%.*s", (int)(eq - assignment), assignment);
    snprintf(value, sizeof value, "%s", eq + 1);
    trim(name);
    trim(value);
    char *dot = strchr(name, '.');
    if (!dot) {
        suggest_key("", name, hint, sizeof hint);
        return smc_error_set(err, SMC_EKEY, "%s: expected section.key=value%s", where, hint);
    }
    *dot = '\0';
    const smc_param_info *info = lookup(name, dot + 1, where, err);
    if (!info)
        return SMC_EKEY;
    char cwd[SMC_PATH_LEN];
    return apply_value(p, info, value, getcwd(cwd, sizeof cwd), where, err);
}

int smc_config_apply_sets(smc_params *p, const char *list, smc_error *err)
{
    char *buf = NULL, *save = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_strdup(&buf, list, err, "settings"));
    for (char *tok = strtok_r(buf, " ", &save); tok; tok = strtok_r(NULL, " ", &save))
        SMC_TRY(smc_config_apply_set(p, tok, err));
done:
    free(buf);
    return rc;
}

int smc_config_finish(const smc_params *p, smc_error *err)
{
    smc_error v = {0, ""};
    if (smc_params_validate(p, &v) == SMC_OK)
        return SMC_OK;
    return smc_error_set(err, v.code, "inconsistent parameters: %s", v.msg);
}

/* ---- writing ----------------------------------------------------------- */

/* Shortest %g text that reads back to exactly v, without an exponent for
 * numbers >= 1 that have one to 17 integer digits (100, not 1e+02). */
static void format_double(double v, char *buf, size_t len)
{
    int digits = fabs(v) >= 1 ? (int)floor(log10(fabs(v))) + 1 : 1;
    for (int prec = digits < 17 ? digits : 17; prec <= 17; prec++) {
        snprintf(buf, len, "%.*g", prec, v);
        if (strtod(buf, NULL) == v)
            return;
    }
}

/* A string inih would alter: surrounding blanks, a comment start, a newline. */
static int ini_safe(const char *s)
{
    size_t l = strlen(s);
    if (l && (isspace((unsigned char)s[0]) || isspace((unsigned char)s[l - 1]) || s[0] == ';'))
        return 0;
    for (size_t i = 0; i < l; i++)
        if (s[i] == '\n' || s[i] == '\r' || (s[i] == ';' && i && isspace((unsigned char)s[i - 1])))
            return 0;
    return 1;
}

static int write_key(const smc_params *p, const smc_param_info *info, FILE *f, smc_error *err)
{
    char value[SMC_PATH_LEN], range[160];
    if (info->type == SMC_PT_DOUBLE)
        format_double(smc_param_get_number(p, info), value, sizeof value);
    else
        smc_param_get_text(p, info, value, sizeof value);
    if (!ini_safe(value))
        return smc_error_set(err, SMC_EINVAL, "%s.%s = '%s' cannot be written to an INI file",
                             info->section, info->key, value);
    smc_param_range_text(info, range, sizeof range);
    fprintf(f, "; %s, %s (allowed: %s)\n%s = %s\n", info->unit[0] ? info->unit : "-", info->doc,
            range, info->key, value);
    return SMC_OK;
}

int smc_config_write(const smc_params *p, FILE *f, smc_error *err)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    fprintf(f, "; smc parameter set: every registry key (units are in the key names)\n");
    for (size_t i = 0; i < n; i++) {
        if (i == 0 || strcmp(t[i].section, t[i - 1].section))
            fprintf(f, "\n[%s]\n", t[i].section);
        int rc = write_key(p, &t[i], f, err);
        if (rc)
            return rc;
    }
    if (ferror(f))
        return smc_error_set(err, SMC_EIO, "cannot write the configuration");
    return SMC_OK;
}
