#include "opts.h"

#include <stdlib.h>
#include <string.h>

#include "cli.h"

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

static void store(const cli_opt_t *o, void *opts, const char *opt, const char *val)
{
    char *field = (char *)opts + o->offset;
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
    }
}

int cli_opts_parse(const cli_cmd_t *cmd, int argc, char **argv, void *opts, int *pos,
                   int max_pos)
{
    g_seen_cmd = cmd;
    memset(g_seen, 0, sizeof g_seen);
    int n_pos = 0;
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
    if (len >= column - 1) {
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
    for (size_t k = 0; k < cmd->n; k++) {
        const cli_opt_t *o = &cmd->opts[k];
        if (o->help)
            help_line(out, cmd->column, o->shown, o->name, o->arg, o->help);
    }
    help_line(out, cmd->column, NULL, "-h, --help", NULL, "this text");
    fputs(cmd->tail ? cmd->tail : "", out);
}
