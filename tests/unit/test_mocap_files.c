/* lib/mocap/session_files (a session's marker_map.txt and avdb-build's --sentences file) on
 * files written here: good files with comments, blank lines, CRLF ends and leading blanks; each
 * kind of refusal with the message avdb-build prints (file:line, the bad value); duplicates,
 * labels markers.c3d does not have (reported, skipped), overlapping and unsorted ranges, lines
 * past the length limit, NUL bytes; the path-taking and the stream readers. */
#include "check.h"

#include "c3d/c3d.h"
#include "mocap/session_files.h"

static char tmpdir[] = "/tmp/test_mocap_files.XXXXXX";
static c3d_t c3d; /* points M001, M002, M003, LIP_UP */

/* Write text (len bytes; -1: strlen) to tmpdir/name; its path (one of four buffers). */
static const char *put_n(const char *name, const char *text, long len)
{
    return check_put_file(tmpdir, name, text, len);
}
static const char *put(const char *name, const char *text) { return put_n(name, text, -1); }

/* The ignored-label reports: count, and the last one's line and label. */
static int n_ignored;
static long ignored_line;
static char ignored_label[64];
static void on_ignored(const char *path, long line, const char *label, void *user)
{
    (void)path;
    ++*(int *)user;
    n_ignored++;
    ignored_line = line;
    snprintf(ignored_label, sizeof ignored_label, "%s", label);
}

static uint32_t vertex_of[4], n_mapped;
static char err[1024];

static int map(const char *path, uint32_t n_vertices)
{
    n_ignored = 0, ignored_line = 0, ignored_label[0] = 0, err[0] = 0;
    int user = 0;
    int rc = mocap_marker_map_load(path, &c3d, n_vertices, vertex_of, &n_mapped, on_ignored,
                                   &user, err, sizeof err);
    return user == n_ignored ? rc : 999; /* user reaches the callback */
}

static void test_map_good(void)
{
    const char *p = put("map1.txt", "# marker label -> face model vertex index\n"
                                     "M001 10\n"
                                     "\n"
                                     "   \t\n"
                                     "  M003\t30\r\n"
                                     "   # an indented comment\n"
                                     "\r\n"
                                     "LIP_UP 0\n"
                                     "NOSE 5\n"
                                     "M002 10"); /* no final newline; vertex shared with M001 */
    CHECK(map(p, 100) == 0);
    CHECK(n_mapped == 4);
    CHECK(vertex_of[0] == 10 && vertex_of[1] == 10 && vertex_of[2] == 30 && vertex_of[3] == 0);
    CHECK(n_ignored == 1 && ignored_line == 9 && !strcmp(ignored_label, "NOSE"));
    /* points the map does not name stay unmapped; a map of comments only maps nothing */
    p = put("map2.txt", "M002 99\n");
    CHECK(map(p, 100) == 0 && n_mapped == 1);
    CHECK(vertex_of[0] == UINT32_MAX && vertex_of[1] == 99 && vertex_of[3] == UINT32_MAX);
    p = put("map3.txt", "# nothing\n\n");
    CHECK(map(p, 100) == 0 && n_mapped == 0 && vertex_of[1] == UINT32_MAX);
    /* no callback: the unknown label is still skipped */
    p = put("map4.txt", "X 1\nM001 2\n");
    CHECK(mocap_marker_map_load(p, &c3d, 100, vertex_of, &n_mapped, NULL, NULL, err,
                                sizeof err) == 0 && n_mapped == 1 && vertex_of[0] == 2);
}

static void test_map_refusals(void)
{
    char want[1200];
    /* avdb-build's message, word for word (tests/cmd/avdb-build.sh greps it) */
    const char *p = put("bad1.txt", "M001 1\n  M002 99999999\n");
    CHECK(map(p, 100) == AVF_EFORMAT && n_mapped == 0);
    snprintf(want, sizeof want, "%s:2: want \"LABEL vertex\" with a vertex below 100, got "
             "'M002 99999999'", p);
    CHECK(!strcmp(err, want));
    const char *bad[] = {"M001 100",  "M001 -1",    "M001",         "M001 5 6", "M001 5abc",
                         "M001 0x10", "M001 5.0",   "M001 +",       "5",        "M001 # 5",
                         "M001 99999999999999999999", "M001 5 # a trailing comment"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char text[128];
        snprintf(text, sizeof text, "M003 3\n%s\n", bad[k]);
        p = put("bad2.txt", text);
        CHECK(map(p, 100) == AVF_EFORMAT);
        snprintf(want, sizeof want, "%s:2: want \"LABEL vertex\" with a vertex below 100, got "
                 "'%s'", p, bad[k]);
        if (strcmp(err, want))
            printf("  %s: got \"%s\"\n", bad[k], err);
        CHECK(!strcmp(err, want));
    }
    /* a bad vertex is refused even for a label the C3D does not have */
    p = put("bad3.txt", "NOSE 1000\n");
    CHECK(map(p, 100) == AVF_EFORMAT && n_ignored == 0 && strstr(err, ":1: want"));
    /* the quoted line is cut at 60 bytes and a control byte shows as '?' */
    p = put("bad4.txt", "M001 1\x1b[2J 0123456789012345678901234567890123456789012345678901234567"
                        "89\n");
    CHECK(map(p, 100) == AVF_EFORMAT);
    const char *got = strstr(err, "got '");
    CHECK(got && !strncmp(got, "got 'M001 1?[2J 0123", 20) && strlen(got) == 5 + 60 + 1);
    /* one point, two vertices */
    p = put("dup.txt", "M001 1\nM002 2\n# again\nM001 1\n");
    CHECK(map(p, 100) == AVF_EFORMAT && n_mapped == 0);
    snprintf(want, sizeof want, "%s:4: marker M001 mapped twice", p);
    CHECK(!strcmp(err, want));
    /* the file cannot be opened */
    snprintf(want, sizeof want, "%s/none.txt", tmpdir);
    CHECK(map(want, 100) == AVF_EIO && strstr(err, "cannot open") && strstr(err, want) &&
          strstr(err, "No such file"));
}

/* A line over the limit is one line, refused when it is data and skipped when a comment; a NUL
 * byte in a data line is refused (fgets would have cut the line there). */
static void test_map_long_lines_and_nul(void)
{
    static char text[4096];
    size_t n = 0;
    n += (size_t)snprintf(text + n, sizeof text - n, "#");
    for (int k = 0; k < 700; k++)
        text[n++] = 'x';
    n += (size_t)snprintf(text + n, sizeof text - n, " M002 7\nM001 5\n");
    const char *p = put("long1.txt", text);
    CHECK(map(p, 100) == 0 && n_mapped == 1 && vertex_of[0] == 5 && vertex_of[1] == UINT32_MAX);
    /* exactly MOCAP_MAP_LINE_MAX bytes of data: read; one more: refused */
    char line[MOCAP_MAP_LINE_MAX + 8];
    memset(line, ' ', sizeof line);
    memcpy(line, "M001 5", 6);
    snprintf(line + MOCAP_MAP_LINE_MAX, 8, "\n");
    p = put("long2.txt", line);
    CHECK(map(p, 100) == 0 && n_mapped == 1);
    line[MOCAP_MAP_LINE_MAX] = ' ';
    snprintf(line + MOCAP_MAP_LINE_MAX + 1, 7, "\n");
    p = put("long3.txt", line);
    CHECK(map(p, 100) == AVF_EFORMAT);
    char want[700];
    snprintf(want, sizeof want, "%s:1: longer than %d bytes", p, MOCAP_MAP_LINE_MAX);
    CHECK(!strcmp(err, want));
    p = put_n("nul.txt", "M001 5\0M002 6\nM003 3\n", 21);
    CHECK(map(p, 100) == AVF_EFORMAT && strstr(err, ":1: a NUL byte"));
    p = put_n("nul2.txt", "# a comment\0 with a NUL\nM003 3\n", 31);
    CHECK(map(p, 100) == 0 && n_mapped == 1 && vertex_of[2] == 3);
}

static mocap_sentence_t *s;
static size_t n_s;

static int sentences(const char *path)
{
    free(s);
    s = NULL;
    err[0] = 0;
    return mocap_sentences_load(path, &s, &n_s, err, sizeof err);
}

static void test_sentences_good(void)
{
    const char *p = put("s1.txt", "# start end name\n"
                                   "0.5 2.0 first\n"
                                   "\n"
                                   "  2.0\t4 second # ends where the next starts\r\n"
                                   "4 1e1 kal16/arctic_a0001\n");
    CHECK(sentences(p) == 0 && n_s == 3);
    CHECK(s[0].start == 0.5 && s[0].end == 2.0 && !strcmp(s[0].name, "first"));
    CHECK(s[1].start == 2.0 && s[1].end == 4 && !strcmp(s[1].name, "second"));
    CHECK(s[2].start == 4 && s[2].end == 10 && !strcmp(s[2].name, "kal16/arctic_a0001"));
    /* a name of exactly 63 characters, the database's limit */
    char text[128], name[MOCAP_SENTENCE_NAME_MAX + 1];
    memset(name, 'n', MOCAP_SENTENCE_NAME_MAX);
    name[MOCAP_SENTENCE_NAME_MAX] = 0;
    snprintf(text, sizeof text, "0 1 %s\n", name);
    p = put("s2.txt", text);
    CHECK(sentences(p) == 0 && n_s == 1 && !strcmp(s[0].name, name));
    /* from a stream */
    static const char mem[] = "1 2 a\n3 4 b\n";
    FILE *fp = fmemopen((void *)mem, sizeof mem - 1, "r");
    CHECK(fp);
    free(s);
    int rc = mocap_sentences_load_fp(fp, "MEM", &s, &n_s, err, sizeof err);
    fclose(fp);
    CHECK(rc == 0 && n_s == 2 && s[1].start == 3 && !strcmp(s[1].name, "b"));
}

static void test_sentences_refusals(void)
{
    char want[1200];
    /* the overlap message of tests/cmd/avdb-build.sh, word for word */
    const char *p = put("ov.txt", "2.0 3.0 a\n1.0 2.5 b\n");
    CHECK(sentences(p) == AVF_EFORMAT && !s && n_s == 0);
    snprintf(want, sizeof want, "%s:2: sentence 'b' starts at 1 s, before the previous one ends "
             "(3 s): sort the lines and remove overlaps", p);
    CHECK(!strcmp(err, want));
    p = put("ov2.txt", "0 1 a\n0.5 0.8 inside\n");
    CHECK(sentences(p) == AVF_EFORMAT && strstr(err, ":2: sentence 'inside' starts at 0.5 s"));
    const char *bad[] = {"1 1 same", "2 1 backwards", "-1 1 negative", "nan 1 x",  "0 inf x",
                         "0 1",      "0 x y",         "first 0 1",     "0,1 2 x", "1e999 2e999 x"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char text[128];
        snprintf(text, sizeof text, "# header\n%s\n", bad[k]);
        p = put("bad.txt", text);
        CHECK(sentences(p) == AVF_EFORMAT && !s);
        snprintf(want, sizeof want, "%s:2: want \"start_s end_s name\" with start < end, got "
                 "'%s'", p, bad[k]);
        if (strcmp(err, want))
            printf("  %s: got \"%s\"\n", bad[k], err);
        CHECK(!strcmp(err, want));
    }
    char text[200], name[MOCAP_SENTENCE_NAME_MAX + 2];
    memset(name, 'n', sizeof name - 1);
    name[sizeof name - 1] = 0;
    snprintf(text, sizeof text, "0 1 %s\n", name);
    p = put("long.txt", text);
    CHECK(sentences(p) == AVF_EFORMAT);
    snprintf(want, sizeof want, "%s:1: sentence name '%s' is longer than 63 characters", p, name);
    CHECK(!strcmp(err, want));
    p = put("np.txt", "0 1 caf\xc3\xa9\n");
    CHECK(sentences(p) == AVF_EFORMAT &&
          strstr(err, ":1: sentence name 'caf\xc3\xa9' is not printable ASCII"));
    p = put("np2.txt", "0 1 a\x01" "b\n");
    CHECK(sentences(p) == AVF_EFORMAT && strstr(err, "'a?b' is not printable"));
    p = put("empty.txt", "# only a comment\n\n");
    CHECK(sentences(p) == AVF_EFORMAT);
    snprintf(want, sizeof want, "%s lists no sentences", p);
    CHECK(!strcmp(err, want));
    p = put("empty2.txt", "");
    CHECK(sentences(p) == AVF_EFORMAT && strstr(err, "lists no sentences"));
    static char big[2048];
    memset(big, ' ', sizeof big);
    memcpy(big, "0 1 a", 5);
    big[sizeof big - 1] = 0;
    p = put("big.txt", big);
    CHECK(sentences(p) == AVF_EFORMAT);
    snprintf(want, sizeof want, "%s:1: longer than %d bytes", p, MOCAP_SENTENCES_LINE_MAX);
    CHECK(!strcmp(err, want));
    p = put_n("nul.txt", "0 1 a\0b\n", 8);
    CHECK(sentences(p) == AVF_EFORMAT && strstr(err, ":1: a NUL byte"));
    snprintf(want, sizeof want, "%s/none.txt", tmpdir);
    CHECK(sentences(want) == AVF_EIO && strstr(err, "cannot open") && strstr(err, want));
}

int main(void)
{
    if (!mkdtemp(tmpdir)) {
        printf("FAIL setup: cannot make %s\n", tmpdir);
        return 1;
    }
    c3d_init(&c3d);
    if (c3d_alloc(&c3d, 4, 1, 0, 0)) {
        printf("FAIL setup: c3d_alloc\n");
        return 1;
    }
    const char *labels[] = {"M001", "M002", "M003", "LIP_UP"};
    for (int i = 0; i < 4; i++)
        snprintf(c3d.labels + (size_t)i * C3D_LABEL_STRIDE, C3D_LABEL_STRIDE, "%s", labels[i]);
    RUN(test_map_good);
    RUN(test_map_refusals);
    RUN(test_map_long_lines_and_nul);
    RUN(test_sentences_good);
    RUN(test_sentences_refusals);
    free(s);
    c3d_free(&c3d);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd))
        printf("  could not remove %s\n", tmpdir);
    CHECK_EXIT();
}
