/* Options declared once, beside the struct they fill (FFmpeg's AVOption tables, Kaldi's
 * Register): a program lists its options in a cli_opt_t table -- name, value name, type,
 * offset into its options struct, range, help -- and cli_opts_parse parses argv straight into
 * the struct, checks each value's range with the cli_parse_* messages of cli.h, and prints
 * --help from the same table, so an option's name, range and help line live in one place.
 *
 * Messages (all usage errors, exit 2, "PROG: ... (try 'PROG --help')"):
 *   "option '--x' needs a value"           a value option as the last argument
 *   "unknown option '--x'"                 an argument starting with '-' that is not in the table
 *   "--x wants an integer, got 'v'"        (cli_parse_long)
 *   "--x wants a number, got 'v'"          (cli_parse_double)
 *   "--x v is out of range [lo, hi]"
 * The option is named as the user typed it (-m or --model). */
#ifndef AVFACE_OPTS_H
#define AVFACE_OPTS_H

#include <stddef.h> /* offsetof, for the tables */
#include <stdio.h>

typedef enum {
    CLI_FLAG,   /* int field set to 1; takes no value */
    CLI_SET,    /* int field set to (int)min; takes no value (modes: --json, --count...) */
    CLI_INT,    /* int in [min, max] */
    CLI_UINT,   /* unsigned in [min, max] (min >= 0) */
    CLI_LONG,   /* long in [min, max] (an integral double: |bound| up to 2^53 is exact) */
    CLI_FLOAT,  /* float in [min, max] */
    CLI_DOUBLE, /* double in [min, max] */
    CLI_STR,    /* const char * pointing into argv */
    CLI_CALL,   /* call(opts, name as typed, value or NULL): lists, sizes, anything else */
} cli_opt_type_t;

typedef struct {
    const char *name;  /* "--chunk", or "-m, --model": every spelling, ", " between */
    const char *arg;   /* value name in --help ("N", "FILE"); NULL = takes no value */
    cli_opt_type_t type;
    size_t offset;     /* offsetof(the options struct, the field) */
    double min, max;   /* range of a number; CLI_SET: the value stored */
    const char *help;  /* --help text; '\n' starts a continuation line; NULL = not listed */
    void (*call)(void *opts, const char *opt, const char *val); /* CLI_CALL */
    const char *shown; /* --help: this instead of "name arg" (e.g. "--fx F, --fy F") */
} cli_opt_t;

/* A program's command line: --help is head, the option lines of opts (n of them) with each
 * help text starting at column `column` (a name longer than that gets its help on the next
 * line), "-h, --help" + "this text", then tail. head and tail end in '\n' (tail may be ""). */
typedef struct {
    const char *head;
    const cli_opt_t *opts;
    size_t n;
    int column;
    const char *tail;
} cli_cmd_t;

#define CLI_NOPTS(tab) (sizeof(tab) / sizeof *(tab))

/* Table entries: a field of struct type T (a program writes
 * `#define OPT(...) CLI_OPT(options, __VA_ARGS__)` once), a CLI_CALL, and the same with the
 * --help left-hand side written out (SHOWN). */
#define CLI_OPT(T, NAME, ARG, TYPE, FIELD, LO, HI, HELP)                                      \
    {(NAME), (ARG), (TYPE), offsetof(T, FIELD), (LO), (HI), (HELP), NULL, NULL}
#define CLI_OPT_CALL(NAME, ARG, FN, HELP) {(NAME), (ARG), CLI_CALL, 0, 0, 0, (HELP), (FN), NULL}
#define CLI_OPT_SHOWN(T, NAME, ARG, TYPE, FIELD, LO, HI, SHOWN, HELP)                         \
    {(NAME), (ARG), (TYPE), offsetof(T, FIELD), (LO), (HI), (HELP), NULL, (SHOWN)}

/* Parse argv[1..argc) into the struct at opts (already holding the defaults): each option of
 * the table by any of its spellings, a value option as "--x V"; -h / --help
 * prints the help to stdout and exits 0. The other arguments (those not starting with '-',
 * and "-" itself) are positional: the argv indices of the first max_pos of them are stored in
 * pos[0..max_pos) in order, and the count of all of them is returned (the caller words the
 * error for too many, or too few). Every other failure is one of the usage errors above. */
int cli_opts_parse(const cli_cmd_t *cmd, int argc, char **argv, void *opts, int *pos,
                   int max_pos);

/* The --help text of cmd (as cli_opts_parse prints it) to out. */
void cli_opts_help(const cli_cmd_t *cmd, FILE *out);

/* Whether the last cli_opts_parse of cmd saw option `name` (any spelling of its entry): for
 * defaults that depend on other options. 0 for a name not in the table. */
int cli_opts_given(const cli_cmd_t *cmd, const char *name);

#endif
