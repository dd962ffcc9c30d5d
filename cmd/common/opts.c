#include "opts.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "util/err.h"

/* Which entries the last parse saw (cli_opts_given). */
#define MAX_SEEN 256
static const cli_cmd_t *g_seen_cmd;
static unsigned char g_seen[MAX_SEEN];

/* Whether arg is one of the ", "-separated spellings in names. */
static int spelled(const char *names, const char *arg)
{
    size_t n = strlen(arg);
    for (const char *p = names; p && *p;) {
        const char *end = strstr(p, ", ");
        size_t len = end ? (size_t)(end - p) : strlen(p);
        if (len == n && !strncmp(p, arg, n))
            return 1;
        p = end ? end + 2 : NULL;
    }
    return 0;
}

static const cli_opt_t *lookup(const cli_cmd_t *cmd, const char *arg)
{
    for (size_t k = 0; k < cmd->n; k++)
        if (spelled(cmd->opts[k].name, arg))
            return &cmd->opts[k];
    return NULL;
}

/* The index of val among the '|'-separated choices, or a usage error listing them as
 * "a, b or c". */
static int choice(const char *choices, const char *opt, const char *val)
{
    int k = 0, n = 1;
    for (const char *p = choices; (p = strchr(p, '|')); p++)
        n++;
    size_t len = strlen(val);
    for (const char *p = choices; p; k++) {
        const char *end = strchr(p, '|');
        size_t l = end ? (size_t)(end - p) : strlen(p);
        if (l == len && !strncmp(p, val, len))
            return k;
        p = end ? end + 1 : NULL;
    }
    char list[512];
    size_t at = 0;
    k = 0;
    for (const char *p = choices; p && at < sizeof list; k++) {
        const char *end = strchr(p, '|');
        int l = end ? (int)(end - p) : (int)strlen(p);
        at += (size_t)snprintf(list + at, sizeof list - at, "%s%.*s",
                               k == 0 ? "" : k == n - 1 ? " or " : ", ", l, p);
        p = end ? end + 1 : NULL;
    }
    cli_usage_error("%s wants %s, got '%s'", opt, list, val);
}

/* A double bound as a long: beyond long's range, long's end (2^63 as a double is past it). */
static long long_bound(double b)
{
    return b >= (double)LONG_MAX ? LONG_MAX : b <= (double)LONG_MIN ? LONG_MIN : (long)b;
}

static void store(const cli_opt_t *o, void *opts, const char *opt, const char *val)
{
    char *field = (char *)opts + o->offset;
    if (o->given)
        *(int *)((char *)opts + o->given - 1) = 1;
    switch (o->type) {
    case CLI_FLAG: *(int *)field = 1; break;
    case CLI_SET: *(int *)field = (int)o->min; break;
    case CLI_INT: *(int *)field = (int)cli_parse_long(opt, val, (long)o->min, (long)o->max); break;
    case CLI_UINT:
        *(unsigned *)field = (unsigned)cli_parse_long(opt, val, (long)o->min, (long)o->max);
        break;
    case CLI_LONG: *(long *)field = cli_parse_long(opt, val, (long)o->min, (long)o->max); break;
    case CLI_FLOAT: *(float *)field = (float)cli_parse_double(opt, val, o->min, o->max); break;
    case CLI_DOUBLE: *(double *)field = cli_parse_double(opt, val, o->min, o->max); break;
    case CLI_STR: *(const char **)field = val; break;
    case CLI_CALL: o->call(opts, opt, val); break;
    case CLI_ULLONG:
        *(unsigned long long *)field =
            (unsigned long long)cli_parse_long(opt, val, long_bound(o->min), long_bound(o->max));
        break;
    case CLI_CHOICE: *(int *)field = choice(o->choices, opt, val); break;
    case CLI_LIST: {
        cli_list_t *l = (cli_list_t *)field;
        int max = o->max > 0 && o->max < CLI_LIST_MAX ? (int)o->max : CLI_LIST_MAX;
        if (l->n >= max)
            cli_usage_error("at most %d %s options", max, opt);
        l->v[l->n++] = val;
        break;
    }
    case CLI_TEXT:
    case CLI_ARGS: break;
    }
}

static const cli_opt_t *args_entry(const cli_cmd_t *cmd)
{
    for (size_t k = 0; k < cmd->n; k++)
        if (cmd->opts[k].type == CLI_ARGS)
            return &cmd->opts[k];
    return NULL;
}

int cli_opts_parse(const cli_cmd_t *cmd, int argc, char **argv, void *opts, int *pos,
                   int max_pos)
{
    g_seen_cmd = cmd;
    memset(g_seen, 0, sizeof g_seen);
    int n_pos = 0;
    const cli_opt_t *args = args_entry(cmd);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            cli_opts_help(cmd, stdout);
            exit(EXIT_OK);
        }
        if (a[0] != '-' || !a[1]) {
            if (n_pos < max_pos)
                pos[n_pos] = i;
            n_pos++;
            if (args && args->call)
                args->call(opts, NULL, a);
            else if (args && !strcmp(a, "-"))
                cli_usage_error("unknown option '%s'", a);
            else if (args)
                cli_usage_error("unexpected argument '%s' (%s)", a, args->arg);
            continue;
        }
        const cli_opt_t *o = lookup(cmd, a);
        if (!o)
            cli_usage_error("unknown option '%s'", a);
        const char *val = o->arg ? cli_need_arg(argc, argv, &i) : NULL;
        store(o, opts, a, val);
        size_t k = (size_t)(o - cmd->opts);
        if (k < MAX_SEEN)
            g_seen[k] = 1;
    }
    return n_pos;
}

char **cli_opts_parse_files(const cli_cmd_t *cmd, int argc, char **argv, void *opts, int *n)
{
    int *pos = calloc((size_t)argc, sizeof *pos);
    char **files = calloc((size_t)argc + 1, sizeof *files);
    if (!pos || !files)
        cli_die(EXIT_RUNTIME, "out of memory");
    *n = cli_opts_parse(cmd, argc, argv, opts, pos, argc);
    for (int k = 0; k < *n; k++)
        files[k] = argv[pos[k]];
    free(pos);
    return files;
}

int cli_opts_given(const cli_cmd_t *cmd, const char *name)
{
    if (cmd != g_seen_cmd)
        return 0;
    const cli_opt_t *o = lookup(cmd, name);
    size_t k = o ? (size_t)(o - cmd->opts) : MAX_SEEN;
    return k < MAX_SEEN && g_seen[k];
}

/* "  NAME ARG", padded to the help column (or a new line when it reaches it), then the help
 * text with each continuation line indented to the column. */
static void help_line(FILE *out, int column, const char *shown, const char *name,
                      const char *arg, const char *help)
{
    int len = shown ? fprintf(out, "  %s", shown)
                    : fprintf(out, "  %s%s%s", name, arg ? " " : "", arg ? arg : "");
    size_t sl = shown ? strlen(shown) : 0;
    if (sl && shown[sl - 1] == ' ') /* laid out by hand */
        len = column;
    else if (len >= column - 1) {
        fputc('\n', out);
        len = 0;
    }
    fprintf(out, "%*s", column - len, "");
    for (const char *p = help; *p; p++) {
        fputc(*p, out);
        if (*p == '\n' && p[1])
            fprintf(out, "%*s", column, "");
    }
    fputc('\n', out);
}

void cli_opts_help(const cli_cmd_t *cmd, FILE *out)
{
    fputs(cmd->head, out);
    int help_placed = 0; /* a CLI_OPT_HELP_LINE entry */
    for (size_t k = 0; k < cmd->n; k++) {
        const cli_opt_t *o = &cmd->opts[k];
        if (o->type == CLI_TEXT && !o->shown)
            fprintf(out, "%s\n", o->help);
        else if (o->help)
            help_line(out, cmd->column, o->shown, o->name, o->arg, o->help);
        help_placed |= o->type == CLI_TEXT && o->shown && !strcmp(o->shown, "-h, --help");
    }
    if (!help_placed)
        help_line(out, cmd->column, NULL, "-h, --help", NULL, "this text");
    fputs(cmd->tail ? cmd->tail : "", out);
}

/* One side of a WxH: its digits from *p (advanced past them) into *v, saturated at 10^10 (so
 * "99999999999" is over any max, not wrapped); 0 when there is no digit. */
static int size_side(const char **p, unsigned long long *v)
{
    const char *s = *p;
    *v = 0;
    while (*s >= '0' && *s <= '9') {
        if (*v < 10000000000ull)
            *v = *v * 10 + (unsigned)(*s - '0');
        s++;
    }
    int got = s != *p;
    *p = s;
    return got;
}

int cli_size_parse(const char *v, int min, int max, unsigned long long max_pixels, int *w,
                   int *h, char *why, size_t whysz)
{
    char q[64];
    const char *p = v;
    unsigned long long side[2];
    if (!size_side(&p, &side[0]) || *p++ != 'x' || !size_side(&p, &side[1]) || *p) {
        snprintf(why, whysz, "'%s' is not WxH (digits x digits)",
                 err_quote(v, strlen(v), q, sizeof q));
        return -1;
    }
    for (int i = 0; i < 2; i++) {
        const char *name = i ? "height" : "width";
        const char *digits = i ? strchr(v, 'x') + 1 : v;
        size_t nd = i ? strlen(digits) : (size_t)(strchr(v, 'x') - v);
        if (side[i] > (unsigned long long)max) {
            snprintf(why, whysz, "%s %s is over %d", name, err_quote(digits, nd, q, sizeof q),
                     max);
            return -1;
        }
        if (side[i] < (unsigned long long)min) {
            snprintf(why, whysz, "%s %llu is below %d", name, side[i], min);
            return -1;
        }
    }
    if (max_pixels && side[0] * side[1] > max_pixels) {
        snprintf(why, whysz, "%llux%llu is %llu pixels, over the frame limit of %llu", side[0],
                 side[1], side[0] * side[1], max_pixels);
        return -1;
    }
    *w = (int)side[0], *h = (int)side[1];
    return 0;
}

/* One number of a T0:T1 from *p (advanced past it) into *v: decimal digits, '.' and an
 * exponent, as strtod reads them, starting with a digit or '.' (no sign, blank, "nan", "inf"
 * or hex, which strtod would also take); 0 when there is none, or it is not finite. */
static int range_number(const char **p, double *v)
{
    const char *s = *p;
    size_t n = strspn(s, "0123456789.eE+-");
    if (!n || !(*s == '.' || (*s >= '0' && *s <= '9')))
        return 0;
    char *end;
    *v = strtod(s, &end);
    *p = end;
    return end == s + n && isfinite(*v);
}

int cli_ranges_parse(const char *v, double hi, int max, double (*r)[2], int *n, char *why,
                     size_t whysz)
{
    char q[64];
    int k = *n;
    for (const char *tok = v;; tok++) {
        size_t len = strcspn(tok, ",");
        const char *s = tok;
        double a, b;
        err_quote(tok, len, q, sizeof q);
        if (!range_number(&s, &a) || *s++ != ':' || !range_number(&s, &b) || s != tok + len) {
            snprintf(why, whysz, "'%s' is not T0:T1 (two numbers of seconds)", q);
            return -1;
        }
        if (!(b > a)) {
            snprintf(why, whysz, "'%s' does not end after it starts", q);
            return -1;
        }
        if (b > hi) {
            snprintf(why, whysz, "'%s' ends after %.10g s", q, hi);
            return -1;
        }
        /* the video code and recording.txt's readers take the windows in time order */
        if (k && a < r[k - 1][1]) {
            snprintf(why, whysz, "'%s' starts before the range before it ends (ranges in time "
                     "order, without overlaps)", q);
            return -1;
        }
        if (k == max) {
            snprintf(why, whysz, "more than %d range%s", max, max == 1 ? "" : "s");
            return -1;
        }
        r[k][0] = a, r[k][1] = b;
        k++;
        tok += len;
        if (!*tok)
            break;
    }
    *n = k;
    return 0;
}
