/* cmd/common/opts: an option table parses into its struct (every type, every spelling, values
 * at the ends of their ranges), positional arguments are counted and kept in order, --help is
 * laid out from the table (columns, continuation lines, a long name on its own line, the
 * SHOWN form, unlisted entries), and bad command lines end in the one usage-error style: the
 * message, exit 2, nothing on stdout. The usage errors exit, so each is run in a child. */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "check.h"
#include "common/augment_opts.h"
#include "common/cli.h"
#include "common/opts.h"

typedef struct {
    int flag, mode, count;
    unsigned u;
    long l;
    float f;
    double d;
    const char *s;
    int called;
    char seen[32];
} opts_t;

static void record(void *o, const char *opt, const char *val)
{
    opts_t *p = o;
    p->called++;
    snprintf(p->seen, sizeof p->seen, "%s=%s", opt, val);
}

#define OPT(...) CLI_OPT(opts_t, __VA_ARGS__)
static const cli_opt_t table[] = {
    OPT("-f, --flag", NULL, CLI_FLAG, flag, 0, 0, "a flag"),
    OPT("--json", NULL, CLI_SET, mode, 7, 0, "mode seven"),
    OPT("--count", "N", CLI_INT, count, -3, 10, "an int\nsecond line"),
    OPT("--u", "N", CLI_UINT, u, 0, 4000000000.0, "unsigned"),
    OPT("--long", "N", CLI_LONG, l, -(double)(1LL << 53), (double)(1LL << 53), "long"),
    OPT("--float", "X", CLI_FLOAT, f, 0.5, 2, "float"),
    OPT("--double", "X", CLI_DOUBLE, d, -1, 1, "double"),
    OPT("-s, --string", "TEXT", CLI_STR, s, 0, 0, "string"),
    CLI_OPT_CALL("--call", "V", record, "callback"),
    CLI_OPT_SHOWN(opts_t, "--a-very-long-option-name", "VALUE", CLI_INT, count, 0, 1,
                  "--a-very-long-option-name VALUE", "long name: help on the next line"),
    OPT("--hidden", NULL, CLI_FLAG, flag, 0, 0, NULL),
};
static const cli_cmd_t cmd = {"t: test.\nUsage: t [options]\n", table, CLI_NOPTS(table), 16,
                              "Tail.\n"};

static int parse(opts_t *o, int *pos, int max_pos, ...)
{
    char *argv[32] = {"t"};
    int argc = 1;
    va_list ap;
    va_start(ap, max_pos);
    for (char *a; (a = va_arg(ap, char *));)
        argv[argc++] = a;
    va_end(ap);
    memset(o, 0, sizeof *o);
    return cli_opts_parse(&cmd, argc, argv, o, pos, max_pos);
}

static void parses_every_type(void)
{
    opts_t o;
    int pos[4];
    int n = parse(&o, pos, 4, "in1", "-f", "--json", "--count", "-3", "--u", "4000000000",
                  "--long", "-9007199254740992", "--float", "2", "--double", "-0.25", "-s",
                  "hello", "-", "--call", "xyz", "in3", NULL);
    CHECK(n == 3);
    CHECK(pos[0] == 1 && pos[1] == 16 && pos[2] == 19);
    CHECK(o.flag == 1 && o.mode == 7 && o.count == -3);
    CHECK(o.u == 4000000000u);
    CHECK(o.l == -9007199254740992L);
    CHECK(o.f == 2.0f && o.d == -0.25);
    CHECK(o.s && !strcmp(o.s, "hello"));
    CHECK(o.called == 1 && !strcmp(o.seen, "--call=xyz"));
    CHECK(cli_opts_given(&cmd, "--json") && cli_opts_given(&cmd, "-s") &&
          cli_opts_given(&cmd, "--string"));
    CHECK(!cli_opts_given(&cmd, "--hidden") && !cli_opts_given(&cmd, "--nope"));
    /* More positionals than kept: counted, the first ones stored. */
    n = parse(&o, pos, 1, "a", "b", "c", NULL);
    CHECK(n == 3 && pos[0] == 1);
    /* Defaults survive when an option is absent; a later value wins. */
    o.count = 5;
    char *argv[] = {"t", "--count", "1", "--count", "2"};
    cli_opts_parse(&cmd, 5, argv, &o, pos, 0);
    CHECK(o.count == 2);
    /* cli_opts_parse_files: every positional, in order, argv's own strings, NULL after them. */
    char *fargv[] = {"t", "a.frames", "-f", "-", "--count", "3", "b.frames"};
    int nf = -1;
    memset(&o, 0, sizeof o);
    char **files = cli_opts_parse_files(&cmd, 7, fargv, &o, &nf);
    CHECK(nf == 3 && files[0] == fargv[1] && files[1] == fargv[3] && files[2] == fargv[6]);
    CHECK(files[3] == NULL && o.flag == 1 && o.count == 3);
    free(files);
    char *none[] = {"t"};
    files = cli_opts_parse_files(&cmd, 1, none, &o, &nf);
    CHECK(nf == 0 && files && files[0] == NULL);
    free(files);
}

/* Run cli_opts_parse of c (or --help) in a child: its exit status, stdout and stderr. */
static int child_of(const cli_cmd_t *c, char **argv, int argc, char *out, size_t outsz,
                    char *err, size_t errsz)
{
    int po[2], pe[2];
    if (pipe(po) || pipe(pe))
        return -1;
    pid_t pid = fork();
    if (pid == 0) {
        dup2(po[1], 1);
        dup2(pe[1], 2);
        close(po[0]), close(pe[0]);
        cli_init("t");
        char o[4096] = {0}; /* room for any test's options struct */
        int pos[4];
        cli_opts_parse(c, argc, argv, o, pos, 4);
        fflush(stdout);
        _exit(99);
    }
    close(po[1]), close(pe[1]);
    ssize_t a = read(po[0], out, outsz - 1), b = 0, k;
    while (a >= 0 && (size_t)a < outsz - 1 && (k = read(po[0], out + a, outsz - 1 - (size_t)a)) > 0)
        a += k;
    b = read(pe[0], err, errsz - 1);
    out[a > 0 ? a : 0] = 0;
    err[b > 0 ? b : 0] = 0;
    close(po[0]), close(pe[0]);
    int st;
    waitpid(pid, &st, 0);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static int child(char **argv, int argc, char *out, size_t outsz, char *err, size_t errsz)
{
    return child_of(&cmd, argv, argc, out, outsz, err, errsz);
}

static void usage_errors(void)
{
    struct {
        char *a, *b;
        const char *msg;
    } bad[] = {
        {"--count", NULL, "t: option '--count' needs a value (try 't --help')\n"},
        {"--count", "x", "t: --count wants an integer, got 'x' (try 't --help')\n"},
        {"--count", "11", "t: --count 11 is out of range [-3, 10] (try 't --help')\n"},
        {"--count", "2.5", "t: --count wants an integer, got '2.5' (try 't --help')\n"},
        {"--u", "-1", "t: --u -1 is out of range [0, 4000000000] (try 't --help')\n"},
        {"--float", "0.4", "t: --float 0.4 is out of range [0.5, 2] (try 't --help')\n"},
        {"--double", "nan", "t: --double wants a number, got 'nan' (try 't --help')\n"},
        {"--bogus", NULL, "t: unknown option '--bogus' (try 't --help')\n"},
        {"-x", NULL, "t: unknown option '-x' (try 't --help')\n"},
        {"--flag=1", NULL, "t: unknown option '--flag=1' (try 't --help')\n"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char *argv[] = {"t", bad[k].a, bad[k].b, NULL};
        char out[256], err[512];
        int rc = child(argv, bad[k].b ? 3 : 2, out, sizeof out, err, sizeof err);
        CHECK(rc == 2);
        CHECK(out[0] == 0);
        if (strcmp(err, bad[k].msg))
            fprintf(stderr, "  got '%s' want '%s'\n", err, bad[k].msg);
        CHECK(!strcmp(err, bad[k].msg));
    }
}

static void help_layout(void)
{
    char *argv[] = {"t", "--count", "3", "-h", "--bogus", NULL};
    char out[2048], err[256];
    CHECK(child(argv, 5, out, sizeof out, err, sizeof err) == 0); /* --help before --bogus */
    CHECK(err[0] == 0);
    const char *want = "t: test.\n"
                       "Usage: t [options]\n"
                       "  -f, --flag    a flag\n"
                       "  --json        mode seven\n"
                       "  --count N     an int\n"
                       "                second line\n"
                       "  --u N         unsigned\n"
                       "  --long N      long\n"
                       "  --float X     float\n"
                       "  --double X    double\n"
                       "  -s, --string TEXT\n"
                       "                string\n"
                       "  --call V      callback\n"
                       "  --a-very-long-option-name VALUE\n"
                       "                long name: help on the next line\n"
                       "  -h, --help    this text\n"
                       "Tail.\n";
    if (strcmp(out, want))
        fprintf(stderr, "  got:\n%s", out);
    CHECK(!strcmp(out, want));
}

/* CLI_OPT_HELP_LINE puts the -h line where it stands (before a section of its own), once. */
static void help_line_placed(void)
{
    static const cli_opt_t t[] = {
        OPT("-f, --flag", NULL, CLI_FLAG, flag, 0, 0, "a flag"),
        CLI_OPT_HELP_LINE,
        CLI_OPT_TEXT(NULL, "Other mode:"),
        OPT("--json", NULL, CLI_SET, mode, 7, 0, "mode seven"),
    };
    const cli_cmd_t c = {"t: test.\n", t, CLI_NOPTS(t), 14, "Tail.\n"};
    char *buf = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&buf, &len);
    cli_opts_help(&c, out);
    fclose(out);
    CHECK(buf && !strcmp(buf, "t: test.\n"
                              "  -f, --flag  a flag\n"
                              "  -h, --help  this text\n"
                              "Other mode:\n"
                              "  --json      mode seven\n"
                              "Tail.\n"));
    free(buf);
}

/* ---- the second table: choices, lists, 64-bit values, "given" marks, text lines and the
 * positional handler ---- */
typedef struct {
    int mode, set_n, n_flag;
    double n;
    unsigned long long seed;
    cli_list_t dev;
    const char *file;
    int n_files;
} opts2_t;

static void file_arg(void *o, const char *opt, const char *arg)
{
    opts2_t *p = o;
    CHECK(opt == NULL);
    if (p->file)
        cli_usage_error("one file, got '%s' after '%s'", arg, p->file);
    p->file = arg;
    p->n_files++;
}

#define OPT2(...) CLI_OPT(opts2_t, __VA_ARGS__)
static const cli_opt_t table2[] = {
    CLI_OPT_TEXT("(nothing)", "reads stdin"),
    CLI_OPT_CHOICE(opts2_t, "--mode", "M", mode, "optional|none|required", "a mode"),
    CLI_OPT_GIVEN(opts2_t, "--n", "X", CLI_DOUBLE, n, 0, 1, set_n, "a number"),
    CLI_OPT_LIST(opts2_t, "--dev", "D", dev, 3, "repeatable"),
    OPT2("--seed", "S", CLI_ULLONG, seed, 0, 9223372036854775807.0, "a seed"),
    CLI_OPT_TEXT(NULL, "Heading:"),
    CLI_OPT_SHOWN(opts2_t, "--flag", NULL, CLI_FLAG, n_flag, 0, 0, "--flag / --no-flag   ",
                  "laid out by hand\ncontinued"),
    CLI_OPT_ARGS(file_arg),
};
static const cli_cmd_t cmd2 = {"t2.\n", table2, CLI_NOPTS(table2), 14, ""};

static const cli_opt_t table3[] = {
    OPT2("--n", "X", CLI_DOUBLE, n, 0, 1, "a number"),
    CLI_OPT_NO_ARGS("t reads frames on stdin"),
};
static const cli_cmd_t cmd3 = {"t3.\n", table3, CLI_NOPTS(table3), 12, ""};

static void new_types(void)
{
    opts2_t o;
    memset(&o, 0, sizeof o);
    char *argv[] = {"t", "--mode", "required", "--dev", "a", "-", "--dev", "b", "--seed",
                    "9223372036854775807", "--n", "0.5", "--flag"};
    int n = cli_opts_parse(&cmd2, 13, argv, &o, NULL, 0);
    CHECK(n == 1 && o.file && !strcmp(o.file, "-") && o.n_files == 1);
    CHECK(o.mode == 2);
    CHECK(o.dev.n == 2 && !strcmp(o.dev.v[0], "a") && !strcmp(o.dev.v[1], "b"));
    CHECK(o.seed == 9223372036854775807ULL);
    CHECK(o.n == 0.5 && o.set_n == 1 && o.n_flag == 1);
    memset(&o, 0, sizeof o);
    char *argv2[] = {"t", "--mode", "optional"};
    cli_opts_parse(&cmd2, 3, argv2, &o, NULL, 0);
    CHECK(o.mode == 0 && o.set_n == 0 && o.dev.n == 0); /* unused: its mark stays 0 */

    struct {
        const cli_cmd_t *c;
        char *a, *b, *c2;
        const char *msg;
    } bad[] = {
        {&cmd2, "--mode", "sometimes", NULL,
         "t: --mode wants optional, none or required, got 'sometimes' (try 't --help')\n"},
        {&cmd2, "--mode", "", NULL,
         "t: --mode wants optional, none or required, got '' (try 't --help')\n"},
        {&cmd2, "--mode", "option", NULL, /* a prefix is no match */
         "t: --mode wants optional, none or required, got 'option' (try 't --help')\n"},
        {&cmd2, "--seed", "-1", NULL,
         "t: --seed -1 is out of range [0, 9223372036854775807] (try 't --help')\n"},
        {&cmd2, "--seed", "9223372036854775808", NULL,
         "t: --seed wants an integer, got '9223372036854775808' (try 't --help')\n"},
        {&cmd2, "x", "y", NULL, "t: one file, got 'y' after 'x' (try 't --help')\n"},
        {&cmd2, "x", "--bogus", NULL, "t: unknown option '--bogus' (try 't --help')\n"},
        {&cmd2, "--dev", "1", NULL, NULL}, /* (the list case below) */
        {&cmd3, "-", NULL, NULL, "t: unknown option '-' (try 't --help')\n"},
        {&cmd3, "in", "--bogus", NULL,
         "t: unexpected argument 'in' (t reads frames on stdin) (try 't --help')\n"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        if (!bad[k].msg)
            continue;
        char *av[] = {"t", bad[k].a, bad[k].b, bad[k].c2, NULL};
        char out[256], err[512];
        int rc = child_of(bad[k].c, av, bad[k].c2 ? 4 : bad[k].b ? 3 : 2, out, sizeof out, err,
                          sizeof err);
        CHECK(rc == 2);
        CHECK(out[0] == 0);
        if (strcmp(err, bad[k].msg))
            fprintf(stderr, "  got '%s' want '%s'\n", err, bad[k].msg);
        CHECK(!strcmp(err, bad[k].msg));
    }
    /* A fourth use of a list of at most 3. */
    char *av[] = {"t", "--dev", "1", "--dev", "2", "--dev", "3", "--dev", "4", NULL};
    char out[256], err[512];
    CHECK(child_of(&cmd2, av, 9, out, sizeof out, err, sizeof err) == 2 && out[0] == 0);
    CHECK(!strcmp(err, "t: at most 3 --dev options (try 't --help')\n"));

    char *ah[] = {"t", "--help", NULL};
    char help[2048];
    CHECK(child_of(&cmd2, ah, 2, help, sizeof help, err, sizeof err) == 0);
    const char *want = "t2.\n"
                       "  (nothing)   reads stdin\n"
                       "  --mode M    a mode\n"
                       "  --n X       a number\n"
                       "  --dev D     repeatable\n"
                       "  --seed S    a seed\n"
                       "Heading:\n"
                       "  --flag / --no-flag   laid out by hand\n"
                       "              continued\n"
                       "  -h, --help  this text\n";
    if (strcmp(help, want))
        fprintf(stderr, "  got:\n%s", help);
    CHECK(!strcmp(help, want));
}

/* AUGMENT_OPTS_TABLE prints the augmentation options' lines of tts-label's and speech-augment's
 * --help, and parses into augment_opts_t with its "given" marks. */
typedef struct {
    int before;
    augment_opts_t aug;
} aug_opts_t;
static const cli_opt_t aug_table[] = {AUGMENT_OPTS_TABLE(aug_opts_t, aug)};
static const cli_cmd_t aug_cmd = {"", aug_table, CLI_NOPTS(aug_table), 20, ""};

static void augment_table(void)
{
    char *argv[] = {"t", "--help", NULL};
    char out[4096], err[256];
    CHECK(child_of(&aug_cmd, argv, 2, out, sizeof out, err, sizeof err) == 0);
    const char *want =
        "  --speed F         play F times faster (resampling: duration / F, pitch * F; 0.5..2)\n"
        "  --pitch ST        shift pitch and formants by ST semitones, duration kept (-12..12)\n"
        "  --vtlp A          vocal tract length perturbation: warp the spectral envelope by A,\n"
        "                    F0 and duration kept (0.7..1.4; > 1 = shorter tract)\n"
        "  --reverb          convolve with a synthetic exponentially decaying room response\n"
        "  --rt60 S          its reverberation time (default 0.4 s; 0.05..2; implies --reverb)\n"
        "  --noise-snr DB    add noise at DB dB SNR over the utterance (-10..60)\n"
        "  --noise-color C   white (default) or pink\n"
        "  --gain DB         scale by DB dB (-40..20)\n"
        "  --augment-random  draw every setting not given above per utterance: speed 0.9..1.1,\n"
        "                    pitch -2..2, vtlp 0.9..1.1, reverb (rt60 0.15..0.6) on 40 %,\n"
        "                    noise (5..30 dB, white or pink) on 70 %, gain -10..3 dB\n"
        "  --seed N          seed for noise, reverb and --augment-random (default 1)\n"
        "  -h, --help        this text\n";
    if (strcmp(out, want))
        fprintf(stderr, "  got:\n%s", out);
    CHECK(!strcmp(out, want));
    aug_opts_t o;
    memset(&o, 0, sizeof o);
    augment_opts_init(&o.aug);
    char *av[] = {"t", "--rt60", "0.5", "--noise-color", "pink", "--seed", "7", "--speed", "2"};
    cli_opts_parse(&aug_cmd, 9, av, &o, NULL, 0);
    CHECK(o.aug.rt60 == 0.5 && o.aug.set_reverb == 1);
    CHECK(o.aug.pink == 1 && o.aug.set_color == 1);
    CHECK(o.aug.seed == 7 && o.aug.speed == 2 && o.aug.set_speed == 1);
    CHECK(o.aug.set_pitch == 0 && o.aug.vtlp == 1 && o.aug.set_snr == 0 && !o.aug.random);
    char *bad[] = {"t", "--noise-color", "red", NULL};
    CHECK(child_of(&aug_cmd, bad, 3, out, sizeof out, err, sizeof err) == 2 && out[0] == 0);
    CHECK(!strcmp(err, "t: --noise-color wants white or pink, got 'red' (try 't --help')\n"));
}

/* cli_size_parse (--size WxH of kinect-grab, mlcorrespond, view; issue 12): digits x digits,
 * each side in range, the pixel count within the frame limit; a refusal names the value. */
static void size_parse(void)
{
    int w = -1, h = -1;
    char why[256];
    CHECK(cli_size_parse("640x480", 16, 8192, 22369613, &w, &h, why, sizeof why) == 0 &&
          w == 640 && h == 480);
    CHECK(cli_size_parse("16x8192", 16, 8192, 0, &w, &h, why, sizeof why) == 0 && h == 8192);
    CHECK(cli_size_parse("4729x4729", 16, 8192, 22369613, &w, &h, why, sizeof why) == 0);
    static const struct {
        const char *v, *want;
    } bad[] = {
        {"99999999999x1", "width 99999999999 is over 8192"},
        {"16x99999999999999999999999", "height 99999999999999999999999 is over 8192"},
        {"0x480", "width 0 is below 16"},
        {"640x0", "height 0 is below 16"},
        {"-640x480", "'-640x480' is not WxH (digits x digits)"},
        {"640x-480", "is not WxH"},
        {"+640x480", "is not WxH"},
        {" 640x480", "is not WxH"},
        {"640x480 ", "is not WxH"},
        {"640x480junk", "'640x480junk' is not WxH"},
        {"640X480", "is not WxH"},
        {"640", "'640' is not WxH"},
        {"x480", "is not WxH"},
        {"", "'' is not WxH"},
        {"640x\x01\xff", "'640x\\x01\\xff' is not WxH"},
        {"8192x8192", "8192x8192 is 67108864 pixels, over the frame limit of 22369613"},
        {"4730x4730", "4730x4730 is 22372900 pixels, over the frame limit"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        w = h = -1;
        why[0] = 0;
        int rc = cli_size_parse(bad[i].v, 16, 8192, 22369613, &w, &h, why, sizeof why);
        if (!strstr(why, bad[i].want))
            printf("  case %zu: %s\n", i, why);
        CHECK(rc == -1 && w == -1 && h == -1 && strstr(why, bad[i].want));
    }
}

/* cli_ranges_parse (avsynth --occlude, --pause, --light-change; issue 12): decimal T0:T1
 * ranges, 0 <= T0 < T1 <= hi, in time order without overlaps, at most max; appended to what
 * is there; a refusal names the range and leaves the count. */
static void ranges_parse(void)
{
    double r[4][2];
    int n = 0;
    char why[256];
    CHECK(cli_ranges_parse("1.0:1.8", 1e6, 4, r, &n, why, sizeof why) == 0 && n == 1 &&
          r[0][0] == 1.0 && r[0][1] == 1.8);
    n = 0;
    CHECK(cli_ranges_parse("3:4.5,8:9.5", 1e6, 4, r, &n, why, sizeof why) == 0 && n == 2 &&
          r[1][0] == 8 && r[1][1] == 9.5);
    /* a second use appends, after the first one's ranges (refused whole when one of it is
     * out of order); touching ranges are not overlapping */
    CHECK(cli_ranges_parse("10:11,3:4", 1e6, 4, r, &n, why, sizeof why) == -1 && n == 2 &&
          strstr(why, "'3:4' starts before"));
    CHECK(cli_ranges_parse("9.5:10", 1e6, 4, r, &n, why, sizeof why) == 0 && n == 3 &&
          r[2][0] == 9.5 && r[2][1] == 10);
    CHECK(cli_ranges_parse("0:1e6", 1e6, 1, r, &(int){0}, why, sizeof why) == 0);
    static const struct {
        const char *v, *want;
    } bad[] = {
        {"3:1", "'3:1' does not end after it starts"},
        {"2:2", "'2:2' does not end after it starts"},
        {"1:2,1.5:3", "'1.5:3' starts before the range before it ends"},
        {"5:6,1:2", "'1:2' starts before the range before it ends"},
        {"nan:1", "'nan:1' is not T0:T1"},
        {"0:nan", "is not T0:T1"},
        {"0:inf", "'0:inf' is not T0:T1"},
        {"0:1e999", "is not T0:T1"},
        {"-1:2", "'-1:2' is not T0:T1"},
        {"+1:2", "is not T0:T1"},
        {" 1:2", "is not T0:T1"},
        {"1 :2", "is not T0:T1"},
        {"1:2x", "'1:2x' is not T0:T1"},
        {"1:2-3", "is not T0:T1"},
        {"0x1:2", "is not T0:T1"},
        {"1:2,", "'' is not T0:T1"},
        {"1:2,,3:4", "'' is not T0:T1"},
        {"", "'' is not T0:T1"},
        {"1", "'1' is not T0:T1"},
        {"1:2:3", "'1:2:3' is not T0:T1"},
        {"0:1000001", "'0:1000001' ends after 1000000 s"},
        {"1:2,3:4,5:6,7:8,9:10", "more than 4 ranges"},
        {"1:\x01\xff", "'1:\\x01\\xff' is not T0:T1"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof *bad; i++) {
        n = 0;
        why[0] = 0;
        int rc = cli_ranges_parse(bad[i].v, 1e6, 4, r, &n, why, sizeof why);
        if (!strstr(why, bad[i].want))
            printf("  case %zu: %s\n", i, why);
        CHECK(rc == -1 && n == 0 && strstr(why, bad[i].want) && !strchr(why, '\n'));
    }
    n = 0;
    CHECK(cli_ranges_parse("1:2,3:4", 1e6, 1, r, &n, why, sizeof why) == -1 && n == 0 &&
          !strcmp(why, "more than 1 range"));
}

int main(void)
{
    RUN(parses_every_type);
    RUN(usage_errors);
    RUN(help_layout);
    RUN(help_line_placed);
    RUN(new_types);
    RUN(augment_table);
    RUN(size_parse);
    RUN(ranges_parse);
    CHECK_EXIT();
}
