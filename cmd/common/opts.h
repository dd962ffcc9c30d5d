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
 *   "--x wants a, b or c, got 'v'"         (CLI_CHOICE)
 *   "at most N --x options"                (CLI_LIST)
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
    CLI_CALL,   /* call(opts, name as typed, value or NULL): sizes, actions, anything else */
    CLI_ULLONG, /* unsigned long long in [min, max] (min >= 0; max >= 2^63 means LONG_MAX) */
    CLI_CHOICE, /* int field = the index of the value among choices ("a|b|c") */
    CLI_LIST,   /* cli_list_t field: each use of a repeatable option appends its value, at most
                 * (int)max of them (0: CLI_LIST_MAX) */
    CLI_TEXT,   /* not an option: a --help line (see CLI_OPT_TEXT) */
    CLI_ARGS,   /* not an option: call(opts, NULL, arg) for each positional argument, in
                 * order, as it is met (see cli_opts_parse); without a call, the program takes
                 * none: "-" is an "unknown option '-'", any other X "unexpected argument 'X'
                 * (ARG)", the entry's arg the hint (CLI_OPT_NO_ARGS) */
} cli_opt_type_t;

/* The values of a CLI_LIST option, in command-line order (pointers into argv). */
#define CLI_LIST_MAX 16
typedef struct {
    int n;
    const char *v[CLI_LIST_MAX];
} cli_list_t;

typedef struct {
    const char *name;  /* "--chunk", or "-m, --model": every spelling, ", " between */
    const char *arg;   /* value name in --help ("N", "FILE"); NULL = takes no value */
    cli_opt_type_t type;
    size_t offset;     /* offsetof(the options struct, the field) */
    double min, max;   /* range of a number; CLI_SET: the value stored */
    const char *help;  /* --help text; '\n' starts a continuation line; NULL = not listed */
    void (*call)(void *opts, const char *opt, const char *val); /* CLI_CALL */
    const char *shown; /* --help: this instead of "name arg" (e.g. "--fx F, --fy F"); one
                        * ending in ' ' is printed as is, its own gap before the help text */
    const char *choices; /* CLI_CHOICE: the values, '|' between ("white|pink") */
    size_t given;        /* 1 + offsetof an int field set to 1 when the option is used (the
                          * "was it given" flag a struct keeps); 0 = none */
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
    {(NAME), (ARG), (TYPE), offsetof(T, FIELD), (LO), (HI), (HELP), NULL, NULL, NULL, 0}
#define CLI_OPT_CALL(NAME, ARG, FN, HELP)                                                     \
    {(NAME), (ARG), CLI_CALL, 0, 0, 0, (HELP), (FN), NULL, NULL, 0}
#define CLI_OPT_SHOWN(T, NAME, ARG, TYPE, FIELD, LO, HI, SHOWN, HELP)                         \
    {(NAME), (ARG), (TYPE), offsetof(T, FIELD), (LO), (HI), (HELP), NULL, (SHOWN), NULL, 0}
/* CLI_CALL with the --help left-hand side written out. */
#define CLI_OPT_CALL_SHOWN(NAME, ARG, FN, SHOWN, HELP)                                        \
    {(NAME), (ARG), CLI_CALL, 0, 0, 0, (HELP), (FN), (SHOWN), NULL, 0}
/* A field, and int field GIVEN of T set to 1 when the option is used. */
#define CLI_OPT_GIVEN(T, NAME, ARG, TYPE, FIELD, LO, HI, GIVEN, HELP)                         \
    {(NAME), (ARG), (TYPE), offsetof(T, FIELD), (LO), (HI), (HELP), NULL, NULL, NULL,         \
     1 + offsetof(T, GIVEN)}
/* One of CHOICES ("a|b|c") into int FIELD as its index (0, 1, 2). */
#define CLI_OPT_CHOICE(T, NAME, ARG, FIELD, CHOICES, HELP)                                    \
    {(NAME), (ARG), CLI_CHOICE, offsetof(T, FIELD), 0, 0, (HELP), NULL, NULL, (CHOICES), 0}
/* A repeatable option into cli_list_t FIELD, at most MAX uses. */
#define CLI_OPT_LIST(T, NAME, ARG, FIELD, MAX, HELP)                                          \
    {(NAME), (ARG), CLI_LIST, offsetof(T, FIELD), 0, (MAX), (HELP), NULL, NULL, NULL, 0}
/* A --help line that is no option of its own (a second form of an option, a heading...):
 * SHOWN on the left and HELP at the column like an option's line, or, with SHOWN NULL, HELP
 * alone as the line. */
#define CLI_OPT_TEXT(SHOWN, HELP) {NULL, NULL, CLI_TEXT, 0, 0, 0, (HELP), NULL, (SHOWN), NULL, 0}
/* Where the "-h, --help  this text" line goes, for a table whose later entries are headed
 * sections of their own (without it the line follows the last option). */
#define CLI_OPT_HELP_LINE CLI_OPT_TEXT("-h, --help", "this text")
/* The positional arguments' handler: FN(opts, NULL, arg) for each, in order. */
#define CLI_OPT_ARGS(FN) {NULL, NULL, CLI_ARGS, 0, 0, 0, NULL, (FN), NULL, NULL, 0}
/* No positional arguments, HINT the refusal's fix ("PROG reads frames on stdin"). */
#define CLI_OPT_NO_ARGS(HINT) {NULL, (HINT), CLI_ARGS, 0, 0, 0, NULL, NULL, NULL, NULL, 0}

/* Parse argv[1..argc) into the struct at opts (already holding the defaults): each option of
 * the table by any of its spellings, a value option as "--x V"; -h / --help
 * prints the help to stdout and exits 0. The other arguments (those not starting with '-',
 * and "-" itself) are positional: the argv indices of the first max_pos of them are stored in
 * pos[0..max_pos) in order, and the count of all of them is returned (the caller words the
 * error for too many, or too few). A table with a CLI_ARGS entry also hands each positional
 * argument to its call as it is met, so that a program refuses one, or a second one, in
 * command-line order with its own words (pos may then be NULL with max_pos 0). Every other
 * failure is one of the usage errors above. */
int cli_opts_parse(const cli_cmd_t *cmd, int argc, char **argv, void *opts, int *pos,
                   int max_pos);

/* cli_opts_parse for a program that takes any number of FILE arguments: the positional
 * arguments, in order, as a NULL-terminated array of argv's own pointers (*n of them; the
 * caller frees the array, not the strings). Out of memory is a runtime error (exit 1). */
char **cli_opts_parse_files(const cli_cmd_t *cmd, int argc, char **argv, void *opts, int *n);

/* The --help text of cmd (as cli_opts_parse prints it) to out. */
void cli_opts_help(const cli_cmd_t *cmd, FILE *out);

/* Whether the last cli_opts_parse of cmd saw option `name` (any spelling of its entry): for
 * defaults that depend on other options. 0 for a name not in the table. */
int cli_opts_given(const cli_cmd_t *cmd, const char *name);

/* A --size WxH value (kinect-grab, mlcorrespond, view): decimal digits, 'x', decimal digits
 * (no sign, blank or anything after), each side in min..max and W x H at most max_pixels (0:
 * no limit; the programs pass lib/image's IMAGE_MAX_PIXELS, what one COLOR frame holds).
 * 0 with *w, *h set; or -1 (*w, *h untouched) with what is wrong in why[whysz], naming the
 * value (its bytes escaped): "'V' is not WxH (digits x digits)", "width 99999999999 is over
 * 8192", "height 0 is below 16", "8192x8192 is 67108864 pixels, over the frame limit of N".
 * The caller words the usage error (its own text, then this). Pure: no exit, no print. */
int cli_size_parse(const char *v, int min, int max, unsigned long long max_pixels, int *w,
                   int *h, char *why, size_t whysz);

/* A list of time ranges T0:T1[,T0:T1...] in seconds (avsynth --occlude; --pause and
 * --light-change, max 1): each number decimal (digits, '.', an exponent; no sign, blank, NaN
 * or infinity), 0 <= T0 < T1 <= hi, the ranges in time order without overlaps (one may start
 * where the one before ends), no empty one. Appended to r[*n..max) (a repeated option adds to
 * what the ones before gave, and must follow their ranges in time). 0 with *n the new count;
 * or -1 (*n untouched, r[*n..] perhaps written) with what is wrong in why[whysz], naming the
 * range (its bytes escaped): "'1:x' is not T0:T1 (two numbers of seconds)", "'3:1' does not
 * end after it starts", "'0:2e6' ends after 1000000 s", "'1:3' starts before the range before
 * it ends (...)", "more than 32 ranges". Pure: no exit, no print. */
int cli_ranges_parse(const char *v, double hi, int max, double (*r)[2], int *n, char *why,
                     size_t whysz);

#endif
