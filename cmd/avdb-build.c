/* avdb-build: one recorded session -> an audio-visual database shard (paper Sec. 4.2), and
 * shards -> the database (--merge), and a summary of a database file (--info). */
#include <errno.h>
#include <limits.h>
#include <stdarg.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "avdb/avdb.h"
#include "c3d/c3d.h"
#include "common/cli.h"
#include "common/opts.h"
#include "frame/sync.h"
#include "frame_schema.h"
#include "mesh/mesh.h"
#include "mocap/mocap.h"
#include "mocap/session_files.h"
#include "mocap/tracks.h"
#include "model/model.h"
#include "util/clock.h"
#include "util/crc32.h"

#define MAX_MERGE 4096
#define MAX_NOTES 64

typedef struct {
    const char *session, *out, *model, *acoustic, *sentences, *info, *add_vindex;
    const char *merge[MAX_MERGE];
    int n_merge, merging;
    const char *notes[MAX_NOTES];
    int n_notes;
    long neutral_frame;
    double pause_silence, pause_min_s;
    long max_gap;
    double max_speed;
    int no_index, quiet;
    int no_vindex;     /* --no-vindex */
    float vindex_z;    /* --vindex-z-weight */
} options;

static void set_neutral_frame(void *opts, const char *opt, const char *v)
{
    ((options *)opts)->neutral_frame = strcmp(v, "auto") ? cli_parse_long(opt, v, 0, LONG_MAX) : -1;
}

static void add_note(void *opts, const char *opt, const char *v)
{
    (void)opt;
    options *o = opts;
    if (o->n_notes == MAX_NOTES)
        cli_usage_error("more than %d --note options", MAX_NOTES);
    o->notes[o->n_notes++] = v;
}

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--session", "DIR", CLI_STR, session, 0, 0,
        "the recording (schemas/recording.md): markers.c3d, marker_map.txt,\n"
        "neutral.obj; PSPP frames (100 Hz, dnn-pspp) come on stdin"),
    OPT("-o", "FILE", CLI_STR, out, 0, 0,
        "the database shard to write (atomically: nothing on failure)"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0, "face model (default data/face.model)"),
    OPT("--acoustic-model", "FILE", CLI_STR, acoustic, 0, 0,
        "the model dnn-pspp used, recorded in the notes by size and CRC\n"
        "(default data/acoustic.model when it exists; not checked against\n"
        "the stream)"),
    CLI_OPT_CALL("--neutral-frame", "K", set_neutral_frame,
                 "marker frame whose markers are the neutral face, aligned to\n"
                 "neutral.obj; 'auto' (default): the frame whose marker layout is\n"
                 "most like the scan's (mean |pairwise distance difference|, which\n"
                 "needs no alignment), among frames with every marker valid"),
    OPT("--sentences", "FILE", CLI_STR, sentences, 0, 0,
        "sentence ranges, lines \"start_s end_s name\" (sorted, disjoint);\n"
        "frames outside every range are dropped. Default: split at pauses"),
    OPT("--pause-silence", "P", CLI_DOUBLE, pause_silence, 0, 1,
        "a pause is a run of frames with PSPP silence > P (default 0.4) ..."),
    OPT("--pause-min", "S", CLI_DOUBLE, pause_min_s, 0.01, 3600,
        "... lasting at least S seconds (default 0.5); sentences are named\n"
        "SESSION/NNN (SESSION = the directory's last component)"),
    OPT("--max-gap", "N", CLI_LONG, max_gap, 0, 1000,
        "fill marker gaps up to N frames (default 10); longer stay invalid"),
    OPT("--max-speed", "V", CLI_DOUBLE, max_speed, 1, 1e6,
        "a marker faster than V cm/s is a jump, invalidated (default 300)"),
    OPT("--no-index", NULL, CLI_FLAG, no_index, 0, 0,
        "skip the KD-tree indices (a shard to be merged)"),
    OPT("--vindex-z-weight", "W", CLI_FLOAT, vindex_z, 0, 1e6,
        "with the indices, also store the weighted lip vector KD-tree\n"
        "lipregress --v-z-weight W searches (x, y weight 1, z W; default 0,\n"
        "what --tuned --no-depth runs): it then loads it instead of building\n"
        "it at start-up (~1.3 s; issue 9). 1 is the plain v-tree: not stored"),
    OPT("--no-vindex", NULL, CLI_FLAG, no_vindex, 0, 0,
        "store no weighted lip vector index (a version 1 file, as before)"),
    CLI_OPT_CALL("--note", "TEXT", add_note, "a line for the database's notes (repeatable)"),
    OPT("-q, --quiet", NULL, CLI_FLAG, quiet, 0, 0,
        "no progress on stderr (marker repairs are still reported)"),
    CLI_OPT_HELP_LINE,
    CLI_OPT_TEXT(NULL, "Merge:"),
    CLI_OPT_SHOWN(options, "--merge", NULL, CLI_FLAG, merging, 0, 0, "--merge FILE...",
                  "join shards (same dims and expression names) in the order given,\n"
                  "keeping every sentence, and build the KD-tree indices and the\n"
                  "weighted lip vector index (--no-index skips them; --no-vindex the\n"
                  "last); with -o FILE"),
    OPT("--add-vindex", "FILE", CLI_STR, add_vindex, 0, 0,
        "FILE with the weighted lip vector index added (--vindex-z-weight's;\n"
        "one it has is replaced), every other section byte for byte (its\n"
        "KD-trees, so its searches, kept); with -o OUT (may be FILE)"),
    CLI_OPT_TEXT(NULL, "Inspect:"),
    OPT("--info", "FILE", CLI_STR, info, 0, 0,
        "print N, dimensions, sentences, notes and whether indices are stored"),
};
static const cli_cmd_t cmdline = {
    "avdb-build: build the audio-visual database of paper Sec. 4.2 from recorded sessions.\n"
    "Usage: wav2frames DIR/audio.wav | plp-extract | dnn-pspp | avdb-build --session DIR -o OUT\n"
    "       avdb-build --merge A.avdb B.avdb ... -o ALL.avdb\n"
    "       avdb-build --add-vindex ALL.avdb -o ALL.avdb\n"
    "       avdb-build --info FILE\n"
    "Build (one session per process; run sessions in parallel, e.g. with xargs -P):\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Per PSPP frame at time t the marker frame at or before t is used (lib/frame/sync's rule);\n"
    "frames before the first or more than 1.5 marker periods after the last marker frame,\n"
    "and marker frames with fewer than 6 valid markers after the track repairs, are skipped\n"
    "and counted. The marker tracks are checked first (lib/mocap/tracks: NaN, unseen, jumps,\n"
    "swapped labels, gaps): every repair is one line on stderr. Reconstruction: lib/mocap\n"
    "(neutral alignment, Laplacian deformation, model fit) gives w (expression weights) and\n"
    "v (mouth vertices). Writes no frames; stdout is unused.\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.neutral_frame = -1; /* auto */
    o.pause_silence = 0.4;
    o.pause_min_s = 0.5;
    o.max_gap = 10;
    o.max_speed = 300;
    o.vindex_z = 0; /* lipregress --tuned --no-depth's --v-z-weight (session 11) */
    static int pos[MAX_MERGE + 1];
    int n_pos = cli_opts_parse(&cmdline, argc, argv, &o, pos, MAX_MERGE + 1);
    /* the shards to join follow --merge */
    int merge_at = argc;
    for (int i = 1; i < argc && o.merging; i++)
        if (!strcmp(argv[i], "--merge")) {
            merge_at = i;
            break;
        }
    for (int k = 0; k < n_pos && k <= MAX_MERGE; k++) {
        if (pos[k] < merge_at)
            cli_usage_error("unexpected argument '%s' (shards to join follow --merge)",
                            argv[pos[k]]);
        if (o.n_merge == MAX_MERGE)
            cli_usage_error("more than %d databases to merge", MAX_MERGE);
        o.merge[o.n_merge++] = argv[pos[k]];
    }
    int modes = !!o.session + o.merging + !!o.info + !!o.add_vindex;
    if (modes == 0)
        cli_usage_error("nothing to do: give --session DIR, --merge FILE..., --add-vindex FILE "
                        "or --info FILE");
    if (modes > 1)
        cli_usage_error("give only one of --session, --merge, --add-vindex and --info");
    if (o.add_vindex && (o.no_vindex || o.no_index))
        cli_usage_error("--add-vindex adds the weighted lip vector index: drop --%s",
                        o.no_vindex ? "no-vindex" : "no-index");
    if (o.merging && o.n_merge == 0)
        cli_usage_error("--merge needs the database files to join");
    if (!o.info && !o.out)
        cli_usage_error("no output file: add -o FILE (e.g. -o shard.avdb)");
    if (o.out && !o.out[0])
        cli_usage_error("-o needs a file name");
    if (o.vindex_z == 1.0f)
        cli_usage_error("--vindex-z-weight 1 is the plain v-tree (index_v, always stored): give "
                        "another weight, or --no-vindex");
    return o;
}

/* Size and CRC-32 of a file for the notes, and the CRC-32 of all but its last 4 bytes (head):
 * a file that ends in the CRC-32 of what precedes it (the acoustic and face models do) has the
 * CRC-32 residue 2144df1c as its whole-file CRC whatever its content, so only head tells two
 * such models apart. 0, or -1 when it cannot be read. */
static int file_crc(const char *path, long long *size, uint32_t *crc, uint32_t *head)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return -1;
    static unsigned char buf[1 << 16];
    uint32_t c = 0, h = 0; /* the CRC of nothing */
    unsigned char tail[4];
    long long n = 0;
    size_t r;
    while ((r = fread(buf, 1, sizeof buf, f)) > 0) {
        c = avf_crc32_update(c, buf, r);
        /* head: everything but the last 4 bytes seen so far (held back in tail) */
        size_t keep = n < 4 ? (size_t)n : 4;
        if (r >= 4) {
            h = avf_crc32_update(h, tail, keep);
            h = avf_crc32_update(h, buf, r - 4);
            memcpy(tail, buf + r - 4, 4);
        } else {
            unsigned char t8[8];
            memcpy(t8, tail, keep);
            memcpy(t8 + keep, buf, r);
            size_t all = keep + r, out = all > 4 ? all - 4 : 0;
            h = avf_crc32_update(h, t8, out);
            memcpy(tail, t8 + out, all - out);
        }
        n += (long long)r;
    }
    int bad = ferror(f);
    fclose(f);
    if (bad)
        return -1;
    *size = n;
    *crc = c;
    *head = h;
    return 0;
}

static void note(avdb_builder_t *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void note(avdb_builder_t *b, const char *fmt, ...)
{
    char line[8192], err[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(line, sizeof line, fmt, ap);
    va_end(ap);
    if (avdb_builder_note(b, line, err, sizeof err))
        cli_die(EXIT_RUNTIME, "notes: %s", err);
}

static void note_file(avdb_builder_t *b, const char *key, const char *path, const char *extra)
{
    long long size;
    uint32_t crc, head;
    if (file_crc(path, &size, &crc, &head) == 0)
        note(b, "%s %s size %lld crc32 %08x head_crc32 %08x%s\n", key, path, size, crc, head,
             extra);
    else
        note(b, "%s %s (unreadable)%s\n", key, path, extra);
}

/* The weighted lip vector index to store beside the other two (issue 9): lipregress
 * --v-z-weight W's weights, x and y of each lip vertex 1 and z W (lib/lipreg's layout, Sec.
 * 5.3), noted; nothing without the indices or with --no-vindex. */
static void set_vindex(const options *o, avdb_builder_t *b, uint32_t dim_v)
{
    if (o->no_index || o->no_vindex) {
        note(b, "index_vw none\n");
        return;
    }
    float *wt = malloc(sizeof(float) * dim_v);
    char err[256];
    if (!wt)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t c = 0; c < dim_v; c++)
        wt[c] = c % 3 == 2 ? o->vindex_z : 1.0f;
    if (avdb_builder_vindex(b, wt, err, sizeof err))
        cli_die(EXIT_USAGE, "--vindex-z-weight %g: %s", (double)o->vindex_z, err);
    free(wt);
    note(b, "index_vw flann kdtree_single leaf_max_size 10 weights x 1 y 1 z %g\n",
         (double)o->vindex_z);
}

/* ---- --info ------------------------------------------------------------------------------- */

static int do_info(const options *o)
{
    char err[PATH_MAX + 256];
    avdb_t *db;
    if (avdb_load(o->info, &db, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    uint64_t n = avdb_n_frames(db);
    printf("file %s\n", o->info);
    printf("frames %llu (%.1f s at 100 Hz)\n", (unsigned long long)n, n / 100.0);
    printf("dim_a %u\ndim_v %u\nn_exp %u\n", avdb_dim_a(db), avdb_dim_v(db), avdb_n_exp(db));
    printf("index %s\n", avdb_has_index(db) ? "yes (KD-trees over a and v)" : "no");
    const float *vw = avdb_vindex_weights(db);
    if (vw) {
        /* lipregress's pattern (x, y weight 1, z W per lip vertex) by its W, else "custom" */
        uint32_t dv = avdb_dim_v(db), c = 0;
        float z = dv >= 3 ? vw[2] : 0;
        for (; c < dv; c++)
            if (vw[c] != (c % 3 == 2 ? z : 1.0f))
                break;
        if (c == dv && dv % 3 == 0)
            printf("index_vw yes (KD-tree over the weighted lip vectors: x, y 1, z %g)\n",
                   (double)vw[2]);
        else
            printf("index_vw yes (KD-tree over the weighted lip vectors: custom weights)\n");
    } else {
        printf("index_vw no\n");
    }
    printf("expressions");
    for (uint32_t j = 0; j < avdb_n_exp(db); j++)
        printf(" %s", avdb_exp_name(db, j));
    printf("\nsentences %u\n", avdb_n_sentences(db));
    for (uint32_t s = 0; s < avdb_n_sentences(db); s++) {
        uint64_t first, count;
        avdb_sentence(db, s, &first, &count);
        printf("  %s frames %llu..%llu (%.2f s)\n",
               avdb_sentence_name(db, s)[0] ? avdb_sentence_name(db, s) : "(unnamed)",
               (unsigned long long)first, (unsigned long long)(first + count - 1), count / 100.0);
    }
    printf("notes:\n%s", avdb_notes(db));
    size_t nl = strlen(avdb_notes(db));
    if (nl && avdb_notes(db)[nl - 1] != '\n')
        putchar('\n');
    avdb_free(db);
    if (fflush(stdout) || ferror(stdout))
        cli_die(EXIT_RUNTIME, "cannot write the summary: %s", strerror(errno));
    return EXIT_OK;
}

/* ---- --merge ------------------------------------------------------------------------------ */

static int do_merge(const options *o)
{
    char err[PATH_MAX + 256];
    avdb_builder_t *b = NULL;
    uint32_t dim_v = 0;
    double t0 = avf_wall_s();
    for (int k = 0; k < o->n_merge; k++) {
        avdb_t *db;
        if (avdb_load(o->merge[k], &db, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
        if (!b) {
            const char **names = malloc(avdb_n_exp(db) * sizeof *names);
            if (!names)
                cli_die(EXIT_RUNTIME, "out of memory");
            for (uint32_t j = 0; j < avdb_n_exp(db); j++)
                names[j] = avdb_exp_name(db, j);
            dim_v = avdb_dim_v(db);
            b = avdb_builder_new(avdb_dim_a(db), avdb_dim_v(db), avdb_n_exp(db), names, err,
                                 sizeof err);
            free(names);
            if (!b)
                cli_die(EXIT_RUNTIME, "%s: %s", o->merge[k], err);
            note(b, "program avdb-build --merge\n");
        }
        if (avdb_builder_add_db(b, db, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s does not fit %s: %s", o->merge[k], o->merge[0], err);
        note(b, "shard %s frames %llu sentences %u\n", o->merge[k],
             (unsigned long long)avdb_n_frames(db), avdb_n_sentences(db));
        /* the shard's own build parameters, indented under its name */
        const char *p = avdb_notes(db);
        while (*p) {
            const char *e = strchr(p, '\n');
            size_t l = e ? (size_t)(e - p) : strlen(p);
            note(b, "  %.*s\n", (int)l, p);
            p += l + (e ? 1 : 0);
        }
        avdb_free(db);
    }
    for (int k = 0; k < o->n_notes; k++)
        note(b, "note %s\n", o->notes[k]);
    note(b, "index %s\n", o->no_index ? "none" : "flann kdtree trees 4");
    set_vindex(o, b, dim_v);
    if (!o->quiet)
        fprintf(stderr, "avdb-build: %llu frames from %d shards; writing %s%s\n",
                (unsigned long long)avdb_builder_frames(b), o->n_merge, o->out,
                o->no_index    ? ""
                : o->no_vindex ? " (building the KD-tree indices)"
                               : " (building the KD-tree indices and the weighted lip vector "
                                 "index)");
    int rc = avdb_builder_write(b, o->out, !o->no_index, err, sizeof err);
    avdb_builder_free(b);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s", err);
    if (!o->quiet)
        fprintf(stderr, "avdb-build: wrote %s in %.1f s\n", o->out, avf_wall_s() - t0);
    return EXIT_OK;
}

/* ---- --add-vindex ------------------------------------------------------------------------- */

/* A database merged before section 11 existed gets it without a new merge (issue 9): its
 * randomized a- and v-trees stay, so lipregress's other searches give what they gave. */
static int do_add_vindex(const options *o)
{
    char err[PATH_MAX + 256], line[256];
    double t0 = avf_wall_s();
    avdb_t *db;
    if (avdb_load(o->add_vindex, &db, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    uint32_t dv = avdb_dim_v(db);
    float *wt = malloc(sizeof(float) * dv);
    if (!wt)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t c = 0; c < dv; c++)
        wt[c] = c % 3 == 2 ? o->vindex_z : 1.0f; /* lipregress --v-z-weight's, Sec. 5.3 */
    snprintf(line, sizeof line, "program avdb-build --add-vindex\nindex_vw flann kdtree_single "
             "leaf_max_size 10 weights x 1 y 1 z %g\n", (double)o->vindex_z);
    if (!o->quiet)
        fprintf(stderr, "avdb-build: adding the weighted lip vector index (z weight %g) to %s; "
                "writing %s\n", (double)o->vindex_z, o->add_vindex, o->out);
    int rc = avdb_write_vindex(db, wt, line, o->out, err, sizeof err);
    free(wt);
    avdb_free(db);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s", err);
    if (!o->quiet)
        fprintf(stderr, "avdb-build: wrote %s in %.1f s\n", o->out, avf_wall_s() - t0);
    return EXIT_OK;
}

/* ---- one session -------------------------------------------------------------------------- */

typedef struct {
    const char *const *labels; /* per track */
    float rate;
    long shown, limit;
} report_ctx;

static void show_repair(const tracks_repair_t *r, void *user)
{
    report_ctx *c = user;
    if (c->shown++ >= c->limit) {
        if (c->shown == c->limit + 1)
            cli_warn("further marker repairs not shown (the summary counts them)");
        return;
    }
    double t0 = r->first / c->rate, t1 = (r->first + r->count) / c->rate;
    if (r->kind == TRACKS_SKIPPED)
        cli_warn("marker frames %u..%u (%.2f-%.2f s): %s", r->first, r->first + r->count - 1,
                 t0, t1, tracks_kind_name(r->kind));
    else if (r->kind == TRACKS_SWAP)
        cli_warn("markers %s and %s, frames %u..%u (%.2f-%.2f s): %s", c->labels[r->marker],
                 c->labels[r->other], r->first, r->first + r->count - 1, t0, t1,
                 tracks_kind_name(r->kind));
    else
        cli_warn("marker %s, frames %u..%u (%.2f-%.2f s): %s", c->labels[r->marker], r->first,
                 r->first + r->count - 1, t0, t1, tracks_kind_name(r->kind));
}

/* marker_map.txt's labels that markers.c3d does not have: skipped, and said so. */
static void map_label_ignored(const char *path, long line, const char *label, void *user)
{
    (void)user;
    cli_warn("%s:%ld: marker %s is not in markers.c3d; ignored", path, line, label);
}

/* --sentences FILE (lib/mocap/session_files.h); opened here, for the message naming the
 * option. */
static mocap_sentence_t *read_sentences(const char *path, size_t *n_out)
{
    FILE *f = fopen(path, "r");
    if (!f)
        cli_die(EXIT_RUNTIME, "cannot open --sentences file %s: %s", path, strerror(errno));
    char err[PATH_MAX + 512];
    mocap_sentence_t *r;
    int rc = mocap_sentences_load_fp(f, path, &r, n_out, err, sizeof err);
    fclose(f);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s", err);
    return r;
}

/* The frames reconstructed, kept until the end: sentences by pauses need the whole session. */
typedef struct {
    size_t n, cap;
    int64_t *t;
    float *sil, *a, *v, *w;
} frames_t;

static void frames_add(frames_t *F, uint32_t da, uint32_t dv, uint32_t ne, int64_t t, float sil,
                       const float *a, const float *v, const float *w)
{
    size_t cap = F->cap;
    F->t = cli_grow(F->t, &cap, F->n + 1, sizeof *F->t, "frames");
    cap = F->cap;
    F->sil = cli_grow(F->sil, &cap, F->n + 1, sizeof *F->sil, "frames");
    cap = F->cap;
    F->a = cli_grow(F->a, &cap, F->n + 1, da * sizeof *F->a, "frames");
    cap = F->cap;
    F->v = cli_grow(F->v, &cap, F->n + 1, dv * sizeof *F->v, "frames");
    cap = F->cap;
    F->w = cli_grow(F->w, &cap, F->n + 1, ne * sizeof *F->w, "frames");
    F->cap = cap;
    F->t[F->n] = t;
    F->sil[F->n] = sil;
    memcpy(F->a + F->n * da, a, da * sizeof *a);
    memcpy(F->v + F->n * dv, v, dv * sizeof *v);
    memcpy(F->w + F->n * ne, w, ne * sizeof *w);
    F->n++;
}

static const char *base_name(const char *dir)
{
    static char buf[AVDB_NAME_MAX - 3];
    size_t l = strlen(dir);
    while (l > 1 && dir[l - 1] == '/')
        l--;
    size_t s = l;
    while (s > 0 && dir[s - 1] != '/')
        s--;
    size_t n = l - s;
    if (n >= sizeof buf)
        n = sizeof buf - 1;
    memcpy(buf, dir + s, n);
    buf[n] = 0;
    for (size_t i = 0; i < n; i++)
        if ((unsigned char)buf[i] < 0x20 || (unsigned char)buf[i] > 0x7e)
            buf[i] = '_';
    return n ? buf : "session";
}

static void progress(const options *o, size_t done, size_t total, double t0, int last)
{
    static double next;
    double t = avf_wall_s();
    if (o->quiet || (!last && t < next))
        return;
    next = t + (isatty(2) ? 0.5 : 5.0);
    double rate = done / (t - t0 + 1e-9);
    double eta = total > done && rate > 0 ? (total - done) / rate : 0;
    fprintf(stderr, "%savdb-build: %zu/%zu frames (%3d%%), %.0f frames/s, ETA %.0f s%s",
            isatty(2) ? "\r" : "", done, total, total ? (int)(100.0 * done / total) : 100, rate,
            eta, isatty(2) && !last ? " " : "\n");
    fflush(stderr);
}

/* The most neutral-looking marker frame: the one whose markers' pairwise distances differ
 * least, on average, from those of their vertices on the neutral scan (rigid motion leaves
 * distances unchanged, so no alignment is needed). Only frames with every marker valid (no
 * filled gap either way: valid after the repairs) compete; SIZE_MAX when there is none. */
static size_t pick_neutral(const float *pos, const uint8_t *valid, uint32_t F, uint32_t M,
                           const float *scan_v, const uint32_t *vert, float *score)
{
    float *ds = malloc((size_t)M * M * sizeof *ds);
    if (!ds)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t i = 0; i < M; i++)
        for (uint32_t j = i + 1; j < M; j++) {
            const float *a = scan_v + 3 * (size_t)vert[i], *b = scan_v + 3 * (size_t)vert[j];
            ds[(size_t)i * M + j] = sqrtf((a[0] - b[0]) * (a[0] - b[0]) +
                                          (a[1] - b[1]) * (a[1] - b[1]) +
                                          (a[2] - b[2]) * (a[2] - b[2]));
        }
    size_t best = SIZE_MAX;
    double best_e = INFINITY;
    for (uint32_t f = 0; f < F; f++) {
        uint32_t nv = 0;
        for (uint32_t i = 0; i < M; i++)
            nv += valid[(size_t)f * M + i];
        if (nv < M)
            continue;
        const float *p = pos + (size_t)f * M * 3;
        double e = 0;
        for (uint32_t i = 0; i < M; i++)
            for (uint32_t j = i + 1; j < M; j++) {
                const float *a = p + 3 * i, *b = p + 3 * j;
                float d = sqrtf((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                (a[2] - b[2]) * (a[2] - b[2]));
                e += fabsf(d - ds[(size_t)i * M + j]);
            }
        if (e < best_e) {
            best_e = e;
            best = f;
        }
    }
    free(ds);
    *score = best == SIZE_MAX ? -1 : (float)(best_e / (0.5 * M * (M - 1)));
    return best;
}

static frame_pspp_t g_pspp;

/* One session's state, stage by stage: inputs (session_open), marker tracks (session_tracks),
 * the reconstruction set up on the neutral frame (session_align), the frames paired with the
 * PSPP stream (session_read), then the builder (session_sentences, session_notes). */
typedef struct {
    const char *model_path;
    ml_model_t *m;
    c3d_t c;
    double to_cm;
    uint32_t *vertex_of, M, F;
    mesh_t scan;
    mocap_sentence_t *ranges;
    size_t n_ranges;
    /* the mapped markers' tracks (cm) and their checks */
    float *pos;
    uint8_t *valid, *frame_ok;
    uint32_t *vert;
    const char **labels;
    tracks_opts_t to;
    tracks_stats_t ts;
    /* the reconstruction */
    mocap_opts_t mo;
    mocap_t *mc;
    size_t nf;
    float neutral_score;
    uint32_t n_exp, dim_v, dim_a;
    float *w, *v;
    /* the frames paired with the PSPP stream */
    frames_t FR;
    size_t n_pspp, skip_before, skip_after, skip_markers, skip_fit, skipped;
    double fit_s, rms_sum, elapsed, cpu_elapsed;
    /* sentences */
    size_t dropped, n_sent;
} session_t;

/* Every input opened and checked before the first frame is read. */
static void session_open(const options *o, session_t *S)
{
    char err[PATH_MAX + 512], path[PATH_MAX];
    struct stat st;
    if (stat(o->session, &st) || !S_ISDIR(st.st_mode))
        cli_die(EXIT_RUNTIME, "--session %s is not a directory (want a recording made by "
                "avsynth or kinect-grab --record)", o->session);
    S->model_path = o->model ? o->model : cli_root_path("data/face.model");
    if (ml_load(S->model_path, &S->m, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s%s", err, o->model ? "" : " (build it with make face-model or "
                "give -m)");
    c3d_t *c = &S->c;
    c3d_init(c);
    snprintf(path, sizeof path, "%s/markers.c3d", o->session);
    if (c3d_read(path, c, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    S->to_cm = c3d_units_to_cm(c);
    if (S->to_cm <= 0)
        cli_die(EXIT_RUNTIME, "%s: unknown POINT:UNITS '%s' (want mm, cm or m)", path, c->units);
    if (!(c->rate > 0) || c->n_frames == 0 || c->n_points == 0)
        cli_die(EXIT_RUNTIME, "%s: no marker data (%u points, %u frames, rate %g)", path,
                c->n_points, c->n_frames, (double)c->rate);
    uint32_t nv = ml_n_vertices(S->m);
    S->vertex_of = malloc(c->n_points * sizeof *S->vertex_of);
    if (!S->vertex_of)
        cli_die(EXIT_RUNTIME, "out of memory");
    snprintf(path, sizeof path, "%s/marker_map.txt", o->session);
    int rc = mocap_marker_map_load(path, c, nv, S->vertex_of, &S->M, map_label_ignored, NULL,
                                   err, sizeof err);
    if (rc)
        cli_die(EXIT_RUNTIME, "%s%s", err,
                rc == AVF_EIO ? " (the session needs its marker_map.txt)" : "");
    if (S->M < 6)
        cli_die(EXIT_RUNTIME, "%s maps %u markers of markers.c3d, want at least 6", path, S->M);
    snprintf(path, sizeof path, "%s/neutral.obj", o->session);
    if (mesh_read_obj(path, MESH_POSITIONS_ONLY, &S->scan, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (the session needs its neutral scan)", err);
    if (S->scan.n_v != nv)
        cli_die(EXIT_RUNTIME, "%s has %u vertices, the face model %s has %u (the scan must be "
                "in the model's topology)", path, S->scan.n_v, S->model_path, nv);
    if (o->neutral_frame >= 0 && (uint64_t)o->neutral_frame >= c->n_frames)
        cli_die(EXIT_USAGE, "--neutral-frame %ld is past the session's last marker frame %u",
                o->neutral_frame, c->n_frames - 1);
    S->ranges = o->sentences ? read_sentences(o->sentences, &S->n_ranges) : NULL;
}

/* The mapped markers as tracks in cm, then the checks and repairs (lib/mocap/tracks). */
static void session_tracks(const options *o, session_t *S)
{
    char err[PATH_MAX + 512];
    const c3d_t *c = &S->c;
    const uint32_t F = S->F = c->n_frames, M = S->M;
    float *pos = S->pos = malloc((size_t)F * M * 3 * sizeof *pos);
    float *res = malloc((size_t)F * M * sizeof *res);
    S->valid = malloc((size_t)F * M), S->frame_ok = malloc(F);
    S->vert = malloc(M * sizeof *S->vert);
    S->labels = malloc(M * sizeof *S->labels);
    if (!pos || !res || !S->valid || !S->frame_ok || !S->vert || !S->labels)
        cli_die(EXIT_RUNTIME, "out of memory for %u x %u marker samples", F, M);
    for (uint32_t i = 0, k = 0; i < c->n_points; i++) {
        if (S->vertex_of[i] == UINT32_MAX)
            continue;
        S->vert[k] = S->vertex_of[i];
        S->labels[k] = c3d_label(c, i);
        for (uint32_t f = 0; f < F; f++) {
            const float *p = c3d_point(c, f, i);
            for (int d = 0; d < 3; d++)
                pos[((size_t)f * M + k) * 3 + d] = (float)(p[d] * S->to_cm);
            res[(size_t)f * M + k] = c3d_residual(c, f, i);
        }
        k++;
    }
    tracks_opts_default(&S->to);
    S->to.max_gap_frames = (uint32_t)o->max_gap;
    S->to.max_speed_cm_s = (float)o->max_speed;
    report_ctx rc_ctx = {S->labels, c->rate, 0, 200};
    if (tracks_repair(pos, S->valid, res, F, M, c->rate, &S->to, show_repair, &rc_ctx,
                      S->frame_ok, &S->ts, err, sizeof err))
        cli_die(EXIT_RUNTIME, "marker tracks: %s", err);
    const tracks_stats_t *ts = &S->ts;
    if (rc_ctx.shown || !o->quiet)
        cli_warn("markers: %u tracks x %u frames; %u non-finite, %u jumps, %u swaps, %u gaps "
                 "filled, %u gaps kept, %u frames skipped (< %u valid markers)", M, F,
                 ts->nonfinite, ts->jumps, ts->swaps, ts->filled, ts->gaps_kept,
                 ts->frames_skipped, S->to.min_valid);
    free(res);
}

/* The reconstruction (lib/mocap) set up and rigidly aligned on the neutral marker frame. */
static void session_align(const options *o, session_t *S)
{
    char err[PATH_MAX + 512];
    const uint32_t F = S->F, M = S->M;
    mocap_opts_default(&S->mo);
    S->mc = mocap_new(S->m, S->scan.v, M, S->vert, &S->mo, err, sizeof err);
    if (!S->mc)
        cli_die(EXIT_RUNTIME, "cannot set up the marker reconstruction: %s", err);
    S->neutral_score = -1;
    S->nf = o->neutral_frame >= 0 ? (size_t)o->neutral_frame
                                  : pick_neutral(S->pos, S->valid, F, M, S->scan.v, S->vert,
                                                 &S->neutral_score);
    size_t nf = S->nf;
    if (nf == SIZE_MAX)
        cli_die(EXIT_RUNTIME, "no marker frame has every marker valid, so none can be picked as "
                "the neutral one: give --neutral-frame K");
    if (S->neutral_score >= 0 && !o->quiet)
        cli_warn("neutral frame %zu (%.2f s): markers' pairwise distances within %.3f cm of the "
                 "scan's on average", nf, nf / S->c.rate, (double)S->neutral_score);
    if (!S->frame_ok[nf])
        cli_die(EXIT_RUNTIME, "marker frame %zu (--neutral-frame) has too few valid markers; "
                "pick another with --neutral-frame", nf);
    if (mocap_align_neutral(S->mc, S->pos + nf * M * 3, S->valid + nf * M, err, sizeof err))
        cli_die(EXIT_RUNTIME, "neutral alignment on marker frame %zu: %s", nf, err);
    uint32_t n_mouth;
    S->n_exp = ml_n_exp(S->m);
    ml_mouth_vertices(S->m, &n_mouth);
    S->dim_v = 3 * n_mouth;
    S->w = malloc(S->n_exp * sizeof *S->w), S->v = malloc(S->dim_v * sizeof *S->v);
    if (!S->w || !S->v)
        cli_die(EXIT_RUNTIME, "out of memory");
}

/* The first PSPP frame fixes dim_a; every later one must match it. */
static void check_pspp(session_t *S, const frame_t *fr)
{
    if (!S->dim_a) {
        S->dim_a = g_pspp.n_classes;
        if (!S->dim_a)
            cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has no classes", (long long)fr->t_us);
    } else if (g_pspp.n_classes != S->dim_a) {
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has %u classes, the first had %u",
                (long long)fr->t_us, g_pspp.n_classes, S->dim_a);
    }
}

/* The PSPP frame at t on marker frame k: the marker fit (cached for the PSPP frames sharing
 * k; *cached_k = -1 after a refusal) and, when it succeeds, the database frame. */
static void pair_frame(session_t *S, long k, long *cached_k, int64_t t)
{
    char err[PATH_MAX + 512];
    int ok = 1;
    if (k != *cached_k) {
        double t0 = avf_cpu_s();
        float rms;
        int mrc = mocap_frame(S->mc, S->pos + (size_t)k * S->M * 3, S->valid + (size_t)k * S->M,
                              S->w, S->v, NULL, &rms, err, sizeof err);
        S->fit_s += avf_cpu_s() - t0;
        if (mrc == MOCAP_ESOLVE)
            cli_die(EXIT_RUNTIME, "marker frame %ld: %s", k, err);
        ok = mrc == 0;
        if (ok) {
            *cached_k = k;
            S->rms_sum += rms;
        } else {
            *cached_k = -1;
        }
    }
    if (!ok) {
        S->skip_fit++;
        return;
    }
    for (uint32_t j = 0; j < S->dim_a; j++)
        if (!isfinite(g_pspp.posteriors[j]))
            cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has a non-finite posterior",
                    (long long)t);
    if (!isfinite(g_pspp.silence))
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has a non-finite silence", (long long)t);
    frames_add(&S->FR, S->dim_a, S->dim_v, S->n_exp, t, g_pspp.silence, g_pspp.posteriors, S->v,
               S->w);
}

/* The PSPP stream on stdin, each frame paired with the marker frame at or before it (the
 * marker frames offered as MARKERS events to lib/frame/sync: seq = frame index, history 2,
 * the match and the frame after it pushed so that the match is final). */
static void session_read(const options *o, session_t *S)
{
    char err[PATH_MAX + 512];
    const uint32_t F = S->F;
    frame_sync_t *sync = frame_sync_new(0);
    if (!sync || frame_sync_track(sync, FRAME_MARKERS, 2))
        cli_die(EXIT_RUNTIME, "out of memory");
    const double period_us = 1e6 / S->c.rate;
    uint32_t next_marker = 0;
    size_t expect = (size_t)(F * 100.0 / S->c.rate);
    long cached_k = -1;
    double t_start = avf_wall_s(), cpu_start = avf_cpu_s();
    frame_reader_t *r = cli_reader_open(0, "stdin");
    frame_t fr;
    frame_init(&fr);
    while (cli_read(r, &fr)) {
        if (fr.type == FRAME_END)
            break;
        if (fr.type != FRAME_PSPP)
            continue;
        if (frame_pspp_decode(&fr, &g_pspp, err, sizeof err))
            cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld: %s", (long long)fr.t_us, err);
        check_pspp(S, &fr);
        S->n_pspp++;
        int64_t t = fr.t_us;
        /* offer the marker frames up to t and one beyond (so the match is final) */
        while (next_marker < F) {
            int64_t tm = (int64_t)llround(next_marker * period_us);
            frame_t mf;
            frame_init(&mf);
            mf.type = FRAME_MARKERS;
            mf.t_us = tm;
            mf.seq = next_marker;
            if (frame_sync_push(sync, &mf))
                cli_die(EXIT_RUNTIME, "internal: marker frames out of order");
            next_marker++;
            if (tm > t)
                break;
        }
        const frame_t *mk = frame_sync_at(sync, FRAME_MARKERS, t, 0);
        if (!mk)
            S->skip_before++;
        else if ((double)(t - mk->t_us) > 1.5 * period_us)
            S->skip_after++;
        else if (!S->frame_ok[mk->seq])
            S->skip_markers++;
        else
            pair_frame(S, (long)mk->seq, &cached_k, t);
        frame_pspp_release(&g_pspp);
        progress(o, S->n_pspp, expect > S->n_pspp ? expect : S->n_pspp, t_start, 0);
    }
    S->elapsed = avf_wall_s() - t_start, S->cpu_elapsed = avf_cpu_s() - cpu_start;
    frame_free(&fr);
    cli_reader_close(r);
    frame_sync_free(sync);
    if (!S->n_pspp)
        cli_die(EXIT_RUNTIME, "no PSPP frames on stdin (pipe wav2frames | plp-extract | dnn-pspp "
                "into it)");
    progress(o, S->n_pspp, S->n_pspp, t_start, 1);
    S->skipped = S->skip_before + S->skip_after + S->skip_markers + S->skip_fit;
    if (S->skipped)
        cli_warn("%zu of %zu PSPP frames skipped: %zu before the first marker frame, %zu after "
                 "the last, %zu on marker frames with too few valid markers, %zu where the "
                 "reconstruction refused the markers", S->skipped, S->n_pspp, S->skip_before,
                 S->skip_after, S->skip_markers, S->skip_fit);
    if (!S->FR.n)
        cli_die(EXIT_RUNTIME, "no frame could be reconstructed (see the messages above)");
}

static void add_frame(avdb_builder_t *b, const session_t *S, size_t i)
{
    char err[PATH_MAX + 512];
    const frames_t *FR = &S->FR;
    if (avdb_builder_add(b, FR->t[i], FR->a + i * S->dim_a, FR->sil[i], FR->v + i * S->dim_v,
                         FR->w + i * S->n_exp, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
}

static void start_sentence(avdb_builder_t *b, session_t *S, const char *name)
{
    char err[PATH_MAX + 512];
    if (avdb_builder_sentence(b, name, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    S->n_sent++;
}

/* --sentences: the given ranges; frames outside every range dropped and counted. */
static void sentences_from_ranges(const options *o, session_t *S, avdb_builder_t *b)
{
    size_t s = 0;
    long cur = -1;
    for (size_t i = 0; i < S->FR.n; i++) {
        double ts_s = S->FR.t[i] / 1e6;
        while (s < S->n_ranges && ts_s >= S->ranges[s].end)
            s++;
        if (s == S->n_ranges || ts_s < S->ranges[s].start) {
            S->dropped++;
            continue;
        }
        if ((long)s != cur) {
            start_sentence(b, S, S->ranges[s].name);
            cur = (long)s;
        }
        add_frame(b, S, i);
    }
    if (S->dropped)
        cli_warn("%zu frames outside every --sentences range dropped", S->dropped);
    if (!avdb_builder_frames(b))
        cli_die(EXIT_RUNTIME, "no frame falls in a --sentences range of %s", o->sentences);
}

/* A pause = a run of silence > P lasting >= S; the sentences split in its middle (a pause at
 * the very start or end of the session splits nothing); named SESSION/NNN. */
static void sentences_from_pauses(const options *o, session_t *S, avdb_builder_t *b)
{
    const frames_t *FR = &S->FR;
    size_t *cut = NULL, n_cut = 0, cap_cut = 0;
    for (size_t j = 0; j < FR->n;) {
        if (!(FR->sil[j] > o->pause_silence)) {
            j++;
            continue;
        }
        size_t e = j;
        while (e < FR->n && FR->sil[e] > o->pause_silence)
            e++;
        double dur = (double)(FR->t[e - 1] - FR->t[j]) / 1e6 + 0.01;
        if (dur >= o->pause_min_s && j > 0 && e < FR->n) {
            cut = cli_grow(cut, &cap_cut, n_cut + 1, sizeof *cut, "sentences");
            cut[n_cut++] = j + (e - j) / 2;
        }
        j = e;
    }
    const char *sess = base_name(o->session);
    char nm[AVDB_NAME_MAX + 1];
    for (size_t s = 0; s <= n_cut; s++) {
        size_t first = s ? cut[s - 1] : 0, end = s < n_cut ? cut[s] : FR->n;
        snprintf(nm, sizeof nm, "%s/%03zu", sess, s);
        start_sentence(b, S, nm);
        for (size_t k = first; k < end; k++)
            add_frame(b, S, k);
    }
    free(cut);
}

/* The build parameters, in the database's notes. */
static void session_notes(const options *o, const session_t *S, avdb_builder_t *b)
{
    char path[PATH_MAX];
    note(b, "program avdb-build\n");
    note(b, "session %s\n", o->session);
    note_file(b, "face_model", S->model_path, "");
    if (o->acoustic)
        note_file(b, "acoustic_model", o->acoustic, " (as given; not checked against the PSPP)");
    else if (access(cli_root_path("data/acoustic.model"), R_OK) == 0)
        note_file(b, "acoustic_model", cli_root_path("data/acoustic.model"),
                  " (default, assumed; not checked against the PSPP)");
    snprintf(path, sizeof path, "%s/markers.c3d", o->session);
    note_file(b, "markers", path, "");
    snprintf(path, sizeof path, "%s/neutral.obj", o->session);
    note_file(b, "neutral_scan", path, "");
    note(b, "markers_used %u of %u rate %g units %s\n", S->M, S->c.n_points, (double)S->c.rate,
         S->c.units);
    if (S->neutral_score >= 0)
        note(b, "neutral_frame %zu auto pairwise_distance_diff_cm %.4f\n", S->nf,
             (double)S->neutral_score);
    else
        note(b, "neutral_frame %zu\n", S->nf);
    const tracks_opts_t *to = &S->to;
    const tracks_stats_t *ts = &S->ts;
    const mocap_opts_t *mo = &S->mo;
    note(b, "tracks max_gap %u max_speed_cm_s %g swap_min_cm %g min_valid %u cubic %d\n",
         to->max_gap_frames, (double)to->max_speed_cm_s, (double)to->swap_min_cm, to->min_valid,
         to->cubic);
    note(b, "repairs nonfinite %u jumps %u swaps %u filled %u gaps_kept %u marker_frames_skipped "
         "%u\n", ts->nonfinite, ts->jumps, ts->swaps, ts->filled, ts->gaps_kept,
         ts->frames_skipped);
    note(b, "mocap constraint_weight %g region_radius_cm %g exp_reg %g pose_iterations %d "
         "outlier_cm %g\n", (double)mo->constraint_weight, (double)mo->region_radius_cm,
         (double)mo->exp_reg, mo->pose_iterations, (double)mo->outlier_cm);
    if (o->sentences)
        note(b, "sentences from %s (%zu ranges, %zu frames outside dropped)\n", o->sentences,
             S->n_ranges, S->dropped);
    else
        note(b, "sentences pauses silence > %g for >= %g s (%zu sentences)\n", o->pause_silence,
             o->pause_min_s, S->n_sent);
    note(b, "frames pspp %zu kept %llu skipped %zu mean_marker_rms_cm %.4f\n", S->n_pspp,
         (unsigned long long)avdb_builder_frames(b), S->skipped,
         S->FR.n ? S->rms_sum / S->FR.n : 0.0);
    note(b, "index %s\n", o->no_index ? "none" : "flann kdtree trees 4");
    set_vindex(o, b, S->dim_v);
    for (int k = 0; k < o->n_notes; k++)
        note(b, "note %s\n", o->notes[k]);
}

static void session_free(session_t *S)
{
    mocap_free(S->mc);
    free(S->FR.t);
    free(S->FR.sil);
    free(S->FR.a);
    free(S->FR.v);
    free(S->FR.w);
    free(S->w);
    free(S->v);
    free(S->ranges);
    free(S->pos);
    free(S->valid);
    free(S->frame_ok);
    free(S->vert);
    free(S->labels);
    free(S->vertex_of);
    mesh_free(&S->scan);
    c3d_free(&S->c);
    ml_free(S->m);
}

/* Sec. 4.2 for one session: markers -> (w_i, v_i), paired with the PSPP a_i on stdin. */
static int do_session(const options *o)
{
    char err[PATH_MAX + 512];
    session_t S = {0};
    session_open(o, &S);
    session_tracks(o, &S);
    session_align(o, &S);
    session_read(o, &S);

    const char **names = malloc(S.n_exp * sizeof *names);
    if (!names)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (uint32_t j = 0; j < S.n_exp; j++)
        names[j] = ml_expr_name(S.m, j);
    avdb_builder_t *b = avdb_builder_new(S.dim_a, S.dim_v, S.n_exp, names, err, sizeof err);
    free(names);
    if (!b)
        cli_die(EXIT_RUNTIME, "%s", err);
    if (S.ranges)
        sentences_from_ranges(o, &S, b);
    else
        sentences_from_pauses(o, &S, b);
    session_notes(o, &S, b);

    if (avdb_builder_write(b, o->out, !o->no_index, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    if (!o->quiet)
        fprintf(stderr, "avdb-build: wrote %s: %llu frames, %zu sentences; %.0f frames/s "
                "(%.0f per CPU second; %.2f CPU ms per marker fit)\n", o->out,
                (unsigned long long)avdb_builder_frames(b), S.n_sent,
                S.n_pspp / (S.elapsed + 1e-9), S.n_pspp / (S.cpu_elapsed + 1e-9),
                S.FR.n ? 1e3 * S.fit_s / S.FR.n : 0.0);
    avdb_builder_free(b);
    session_free(&S);
    return EXIT_OK;
}

int main(int argc, char **argv)
{
    cli_init("avdb-build");
    options o = parse_cmdline(argc, argv);
    if (o.info)
        return do_info(&o);
    if (o.n_merge)
        return do_merge(&o);
    if (o.add_vindex)
        return do_add_vindex(&o);
    return do_session(&o);
}
