/* framecat: show, validate or count a frame stream. */
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"

typedef enum { MODE_JSON, MODE_VALIDATE, MODE_COUNT, MODE_FRAMES } mode_t_;

typedef struct {
    int mode; /* mode_t_ */
    const char *path;
    int partial;         /* --partial */
    int filter;          /* --only / --drop given */
    uint8_t keep[65536]; /* per frame type: 1 = shown / written */
    long head;           /* --head N[:TYPE]: N, -1 = not given */
    int head_type;       /* its TYPE, -1 = frames of any type */
} options;

/* --only / --drop LIST: set keep[] for the named types (a usage error names an unknown one). */
static void parse_type_list(options *o, const char *opt, const char *list, int only)
{
    if (o->filter)
        cli_usage_error("one of --only / --drop, once");
    o->filter = 1;
    memset(o->keep, only ? 0 : 1, sizeof o->keep);
    char *copy = strdup(list), *save = NULL;
    if (!copy)
        cli_die(EXIT_RUNTIME, "out of memory");
    int n = 0;
    for (char *t = strtok_r(copy, ",", &save); t; t = strtok_r(NULL, ",", &save)) {
        const schema_type_t *s = schema_by_name(t);
        if (!s)
            cli_usage_error("%s: unknown frame type '%s' (names as framecat --count prints them, "
                            "e.g. FACE,END)", opt, t);
        o->keep[s->type] = (uint8_t)only;
        n++;
    }
    free(copy);
    if (!n)
        cli_usage_error("%s needs a comma-separated list of frame types", opt);
}

/* --head N[:TYPE]: stop before the (N+1)-th kept frame, or before the (N+1)-th of TYPE. */
static void head_opt(void *opts, const char *opt, const char *val)
{
    options *o = opts;
    char num[32];
    const char *colon = strchr(val, ':');
    size_t n = colon ? (size_t)(colon - val) : strlen(val);
    if (n >= sizeof num)
        cli_usage_error("%s wants N or N:TYPE, got '%s'", opt, val);
    memcpy(num, val, n);
    num[n] = 0;
    o->head = cli_parse_long(opt, num, 0, LONG_MAX);
    o->head_type = -1;
    if (colon) {
        const schema_type_t *s = schema_by_name(colon + 1);
        if (!s)
            cli_usage_error("%s: unknown frame type '%s' (names as framecat --count prints "
                            "them, e.g. COLOR)", opt, colon + 1);
        o->head_type = s->type;
    }
}

static void only_opt(void *o, const char *opt, const char *val) { parse_type_list(o, opt, val, 1); }
static void drop_opt(void *o, const char *opt, const char *val) { parse_type_list(o, opt, val, 0); }

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--json", NULL, CLI_SET, mode, MODE_JSON, 0,
        "one JSON object per frame per line (default): type, seq, t_us and the\n"
        "payload fields of schemas/; images summarised as {n,min,max,mean}"),
    OPT("--validate", NULL, CLI_SET, mode, MODE_VALIDATE, 0,
        "read the whole stream; exit 1 with the reason at the first bad frame\n"
        "(framing, CRC, payload not matching its schema, non-finite numbers,\n"
        "sequence gaps, no END at the end); prints a one-line summary when good.\n"
        "Concatenated streams (one END per utterance or file) are valid: after an\n"
        "END the sequence numbers may go on or start again at 0"),
    OPT("--partial", NULL, CLI_FLAG, partial, 0, 0,
        "with --validate: a stream cut between two frames (no END at the end, as a\n"
        "program leaves when its input stopped) is valid too; the summary says so"),
    OPT("--count", NULL, CLI_SET, mode, MODE_COUNT, 0,
        "print 'TYPE count' per frame type, in type order"),
    CLI_OPT_CALL("--only", "T,..", only_opt,
                 "keep only frames of these types (names as in --count, e.g. FACE,END);\n"
                 "alone it writes the kept frames as a stream (renumbered), with --json\n"
                 "or --count it shows only them"),
    CLI_OPT_CALL("--drop", "T,..", drop_opt, "the same, keeping every type but these"),
    CLI_OPT_CALL("--head", "N[:T]", head_opt,
                 "stop before the (N+1)-th frame (of type T: the first N T frames and\n"
                 "what follows each up to the next), of those kept by --only / --drop;\n"
                 "the rest is not read. Alone it writes them as a stream ending in END\n"
                 "(one is added at the last frame's time when the cut left none)"),
};
static const cli_cmd_t cmdline = {
    "framecat: show, validate or count the frames of an avface stream.\n"
    "Usage: framecat [--json | --validate | --count] [--only T,.. | --drop T,..] [--head N[:T]]\n"
    "                [FILE|-]\n",
    opt_table, CLI_NOPTS(opt_table), 15,
    "Reads stdin when FILE is absent or '-'. Streams: output follows input frame by frame.\n"
    "Input that ends without END (upstream stopped?) is shown or counted up to where it\n"
    "stops, then reported: exit 1.\n"};

static options parse_cmdline(int argc, char **argv)
{
    static options o;
    o.mode = MODE_JSON, o.path = "-";
    o.head = -1;
    int pos[2];
    int n = cli_opts_parse(&cmdline, argc, argv, &o, pos, 2);
    if (n > 1)
        cli_usage_error("one input at most, got '%s' after '%s'", argv[pos[1]], argv[pos[0]]);
    if (n)
        o.path = argv[pos[0]];
    int mode_set = cli_opts_given(&cmdline, "--json") || cli_opts_given(&cmdline, "--validate") ||
                   cli_opts_given(&cmdline, "--count");
    if ((o.filter || o.head >= 0) && o.mode == MODE_VALIDATE)
        cli_usage_error("--validate checks the whole stream: it does not take --only / --drop "
                        "/ --head");
    if (o.partial && o.mode != MODE_VALIDATE)
        cli_usage_error("--partial goes with --validate");
    if ((o.filter || o.head >= 0) && !mode_set)
        o.mode = MODE_FRAMES;
    return o;
}

/* stdout of --json/--validate/--count is text: a reader that has gone (`framecat | head`)
 * ends the program quietly, as for frames (cli_check_write). */
static void text_out_check(void)
{
    if (fflush(stdout) == EOF || ferror(stdout)) {
        if (errno == EPIPE)
            exit(EXIT_OK);
        cli_die(EXIT_RUNTIME, "cannot write to stdout: %s", strerror(errno));
    }
}

/* --json: frame f's line (s its schema, NULL for an unknown type), built in the memory stream
 * line (over *buf) first so that a bad payload prints nothing at all. */
static void show_json(FILE *line, char **buf, const schema_type_t *s, const frame_t *f,
                      uint64_t index, uint64_t at)
{
    char err[512];
    if (s) {
        rewind(line);
        fprintf(line, "{\"type\":\"%s\",\"seq\":%llu,\"t_us\":%lld,", s->name,
                (unsigned long long)f->seq, (long long)f->t_us);
        if (schema_print_json(s, f->payload, f->len, line, err, sizeof err))
            cli_die(EXIT_RUNTIME, "frame %llu at byte %llu: %s", (unsigned long long)index,
                    (unsigned long long)at, err);
        fputs("}\n", line);
        fflush(line);
        fwrite(*buf, 1, (size_t)ftell(line), stdout);
    } else {
        printf("{\"type\":\"unknown-%u\",\"seq\":%llu,\"t_us\":%lld,\"len\":%u}\n", f->type,
               (unsigned long long)f->seq, (long long)f->t_us, f->len);
    }
    text_out_check();
}

/* --count: 'TYPE count' per type seen, in type order. */
static void print_counts(const uint64_t *counts, size_t n)
{
    for (size_t t = 0; t < n; t++) {
        if (!counts[t])
            continue;
        const schema_type_t *s = schema_by_type((uint16_t)t);
        if (s)
            printf("%s %llu\n", s->name, (unsigned long long)counts[t]);
        else
            printf("unknown-%zu %llu\n", t, (unsigned long long)counts[t]);
    }
}

int main(int argc, char **argv)
{
    cli_init("framecat");
    signal(SIGPIPE, SIG_IGN); /* a closed stdout is EPIPE, handled in text_out_check */
    options o = parse_cmdline(argc, argv);
    int fd = 0;
    if (strcmp(o.path, "-")) {
        fd = open(o.path, O_RDONLY);
        if (fd < 0)
            cli_die(EXIT_RUNTIME, "cannot open '%s': %m", o.path);
    }
    frame_reader_t *r = cli_reader_open(fd, strcmp(o.path, "-") ? o.path : "stdin");
    /* A stream without END is still shown/counted up to its end, then reported (below). */
    frame_reader_allow_no_end(r);
    frame_writer_t *w = o.mode == MODE_FRAMES ? cli_writer_open(1) : NULL;
    frame_t f;
    frame_init(&f);
    uint64_t counts[65536 / 64 * 64] = {0};
    uint64_t total = 0, unknown = 0;
    uint64_t seq_base = 0; /* total at the start of the current segment (after an END) */
    int after_end = 0;
    long head_seen = 0;     /* kept frames counted by --head so far */
    int cut = 0, wrote_end = 0;
    int64_t last_t = 0;
    char err[512];
    char *line_buf = NULL;
    size_t line_len = 0;
    FILE *line = open_memstream(&line_buf, &line_len);
    if (!line)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (;;) {
        uint64_t at = frame_reader_offset(r);
        if (o.head >= 0 && o.head_type < 0 && head_seen == o.head) {
            cut = 1; /* the next frame is not read */
            break;
        }
        if (!cli_read(r, &f))
            break;
        const schema_type_t *s = schema_by_type(f.type);
        if (o.filter && !o.keep[f.type]) {
            total++;
            continue;
        }
        if (o.head >= 0 && f.type == o.head_type && head_seen++ == o.head) {
            cut = 1;
            break;
        }
        if (o.head_type < 0)
            head_seen++;
        counts[f.type]++;
        if (o.mode == MODE_FRAMES) {
            cli_check_write(w, frame_write_frame(w, &f), "frame");
            cli_flush(w);
            wrote_end = f.type == FRAME_END;
            last_t = f.t_us;
        } else if (o.mode == MODE_JSON) {
            show_json(line, &line_buf, s, &f, total, at);
        } else if (o.mode == MODE_VALIDATE) {
            /* After an END a concatenated stream's next part may number from 0 again. */
            if (after_end && f.seq == 0)
                seq_base = total;
            after_end = 0;
            if (f.seq != total - seq_base)
                cli_die(EXIT_RUNTIME,
                        "frame %llu at byte %llu: sequence number %llu, want %llu (a frame was "
                        "dropped or the stream spliced)",
                        (unsigned long long)total, (unsigned long long)at,
                        (unsigned long long)f.seq, (unsigned long long)(total - seq_base));
            if (!s) {
                unknown++;
            } else {
                /* Decode into a buffer large enough for any generated struct. */
                _Alignas(16) uint8_t obj[1024];
                if (s->struct_size > sizeof obj)
                    cli_die(EXIT_RUNTIME, "internal: %s struct too large", s->name);
                /* The codec checks layout and finiteness (schemas/README.md). */
                if (schema_decode(s, f.payload, f.len, obj, err, sizeof err))
                    cli_die(EXIT_RUNTIME, "frame %llu at byte %llu: %s", (unsigned long long)total,
                            (unsigned long long)at, err);
                schema_release(s, obj);
                if (f.type == FRAME_END)
                    after_end = 1;
            }
        }
        total++;
    }
    int no_end = !cut && frame_reader_ended_without_end(r);
    if (cut && w && !wrote_end) { /* what --head kept is a whole stream */
        frame_end_t end = {frame_writer_count(w)};
        cli_check_write(w, frame_end_write(w, last_t, &end, err, sizeof err), "END frame");
    }
    if (o.mode == MODE_VALIDATE && (!no_end || o.partial)) {
        printf("valid: %llu frames, %llu bytes%s%s\n", (unsigned long long)total,
               (unsigned long long)frame_reader_offset(r),
               unknown ? " (some of unknown types, passed through unchecked)" : "",
               no_end ? " (no END: cut between frames)" : "");
    } else if (o.mode == MODE_COUNT) {
        print_counts(counts, sizeof counts / sizeof counts[0]);
    }
    text_out_check();
    if (w)
        cli_close_writer(w);
    if (no_end && !o.partial)
        cli_die(EXIT_RUNTIME, "%s: input ended without END (upstream stopped?) after %llu frames",
                strcmp(o.path, "-") ? o.path : "stdin", (unsigned long long)total);
    fclose(line);
    free(line_buf);
    frame_free(&f);
    cli_reader_close(r);
    return EXIT_OK;
}
