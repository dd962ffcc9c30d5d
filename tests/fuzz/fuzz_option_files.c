/* libFuzzer target: the option values and option files the programs read themselves (issue
 * 12: "every parser with a fuzz target"), through their stream or buffer entry points on the
 * input (fmemopen: no file per execution): mlfit --pose-oracle's "t_us qw qx qy qz tx ty tz"
 * lines (lib/fit fit_pose_table_load_fp), dnn-pspp's --silence-weights and
 * --silence-head-weights lists (lib/dnn dnn_sil_config_parse, dnn_sil_head_parse, then the
 * scorer that takes them), the --size WxH of kinect-grab, mlcorrespond and view (cmd/common
 * cli_size_parse), and dnn-align's --text-file and --transcripts DIR/ID.txt (lib/align
 * align_transcripts_read_fp, all lines or the first). The first byte picks the reader (its
 * value mod 6: '0' pose table, '1' --silence-weights, '2' --silence-head-weights, '3' --size,
 * '4' --text-file, '5' a --transcripts file, as the seeds start); the rest is the file or the
 * option's value (an option value ends at a NUL byte, as argv's do; the list readers also get
 * the whole buffer, NUL bytes and all). Whatever is accepted must keep its promises: the pose
 * table non-empty, times increasing within +-1e18, every value finite, the quaternions unit
 * and the translation within 1e5 cm, an interpolated pose at any time again finite and unit;
 * the weight lists of a count the options take, and what the scorer then accepts finite; a
 * size digits x digits, each side in range and the pixel count within the frame limit; the
 * transcripts no longer than ALIGN_TRANSCRIPT_MAX, without CR or control bytes, non-blank
 * (all lines) or at most one (the first). Every refusal is one line of printable ASCII
 * (raw bytes are never echoed) naming the file ("FUZZ") or what is wrong. Bounded work: one
 * pass over the bytes (the head list: at most DNN_SIL_HEAD_WEIGHTS(64) numbers read).
 *
 * cmd/common/opts.c's option-table parser is not called here: the cli.c functions it refers
 * to are stubs that abort (fuzz_cli.h), so that the target needs neither cli.c nor what it
 * links. */
// fuzz-link: lib/fit/posetab.c lib/util/quat.c lib/util/textline.c lib/dnn/silence.c lib/dnn/silence_parse.c lib/align/transcripts.c cmd/common/opts.c
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "align/align.h"
#include "dnn/silence.h"
#include "fit/fit.h"
#include "fuzz_cli.h"
#include "image/image.h"

static int unit(const float q[4])
{
    double n = sqrt((double)q[0] * q[0] + (double)q[1] * q[1] + (double)q[2] * q[2] +
                    (double)q[3] * q[3]);
    return fabs(n - 1) < 1e-4;
}

static void pose_table(FILE *fp)
{
    fit_pose_table_t pt = {12345, (int64_t *)&pt, (float *)&pt}; /* must be reset */
    char err[512] = "";
    int rc = fit_pose_table_load_fp(fp, "FUZZ", &pt, err, sizeof err);
    if (rc) {
        fuzz_check_refusal(rc, err, "FUZZ");
        if (pt.n || pt.t || pt.p)
            abort();
        return;
    }
    if (!pt.n || !pt.t || !pt.p)
        abort();
    for (size_t k = 0; k < pt.n; k++) {
        const float *v = pt.p + 7 * k;
        if ((k && pt.t[k] <= pt.t[k - 1]) || llabs(pt.t[k]) > FIT_POSE_MAX_T_US || !unit(v))
            abort();
        for (int i = 0; i < 7; i++)
            if (!isfinite(v[i]) || (i >= 4 && !(fabsf(v[i]) <= FIT_POSE_MAX_T)))
                abort();
    }
    const int64_t at[] = {INT64_MIN, pt.t[0] - 1, pt.t[0], pt.t[pt.n / 2] + 1,
                          pt.t[pt.n - 1], INT64_MAX};
    for (size_t i = 0; i < sizeof at / sizeof *at; i++) {
        float q[4], T[3];
        fit_pose_table_at(&pt, at[i], q, T);
        if (!unit(q) || !isfinite(T[0]) || !isfinite(T[1]) || !isfinite(T[2]))
            abort();
    }
    fit_pose_table_free(&pt);
}

static void silence_weights(const char *s, size_t len)
{
    dnn_sil_config_t c;
    char err[512] = "";
    int rc = dnn_sil_config_parse(s, len, &c, err, sizeof err);
    if (rc) {
        fuzz_check_refusal(rc, err, "wants six numbers");
        return;
    }
    dnn_sil_t *sc = dnn_sil_new(&c, err, sizeof err);
    if (!sc) {
        /* its own words: "noise floor rise ...", "silence hold ..." */
        fuzz_check_refusal(-1, err, "");
        return;
    }
    const double *v = &c.bias;
    for (int i = 0; i < 12; i++)
        if (!isfinite(v[i]))
            abort();
    dnn_sil_free(sc);
}

static void silence_head(const char *s, size_t len)
{
    static double w[DNN_SIL_HEAD_WEIGHTS(DNN_SIL_HEAD_MAX_HIDDEN)];
    int hidden = -1, layout = -1;
    char err[512] = "";
    int rc = dnn_sil_head_parse(s, len, w, (int)(sizeof w / sizeof *w), &hidden, &layout, err,
                                sizeof err);
    if (rc) {
        fuzz_check_refusal(rc, err, "wants ");
        return;
    }
    if (hidden < 0 || hidden > DNN_SIL_HEAD_MAX_HIDDEN || layout < 0 || layout > 2)
        abort();
    dnn_sil_config_t c = dnn_sil_default_config();
    dnn_sil_t *sc = dnn_sil_new(&c, err, sizeof err);
    if (!sc)
        abort();
    rc = (layout == 1 ? dnn_sil_set_head_v1 : layout == 2 ? dnn_sil_set_head_v2
                                                          : dnn_sil_set_head)(sc, w, hidden, err,
                                                                              sizeof err);
    if (rc) {
        fuzz_check_refusal(rc, err, "silence head weight");
    } else {
        const int nf = layout == 1   ? DNN_SIL_HEAD_FEATS_V1
                       : layout == 2 ? DNN_SIL_HEAD_FEATS_V2
                                     : DNN_SIL_HEAD_FEATS;
        int n = hidden ? hidden * (nf + 2) + 1 : nf + 1;
        for (int i = 0; i < n; i++)
            if (!(fabs(w[i]) <= 1000))
                abort();
    }
    dnn_sil_free(sc);
}

static void transcripts(FILE *fp, int first_only)
{
    char **it = (char **)&it, err[512] = "";
    size_t n = 12345;
    int rc = align_transcripts_read_fp(fp, "FUZZ", first_only, &it, &n, err, sizeof err);
    if (rc) {
        fuzz_check_refusal(rc, err, "FUZZ");
        if (it || n)
            abort();
        return;
    }
    if ((first_only && n > 1) || !n != !it)
        abort();
    for (size_t k = 0; k < n; k++) {
        size_t len = strlen(it[k]);
        if (len > ALIGN_TRANSCRIPT_MAX || (!first_only && !it[k][strspn(it[k], " \t")]))
            abort();
        for (size_t i = 0; i < len; i++) {
            unsigned char c = (unsigned char)it[k][i];
            if ((c < 0x20 && c != '\t') || c == 0x7f)
                abort();
        }
    }
    align_transcripts_free(it, n);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    const char *rest = (const char *)data + 1;
    size_t len = size - 1;
    int which = data[0] % 6;
    if (which == 0 || which >= 4) {
        FILE *fp = fmemopen((void *)rest, len, "r");
        if (!fp)
            return 0;
        if (which == 0)
            pose_table(fp);
        else
            transcripts(fp, which == 5);
        fclose(fp);
        return 0;
    }
    char *arg = fuzz_option_value(rest, len);
    if (!arg)
        return 0;
    switch (which) {
    case 1:
        silence_weights(arg, strlen(arg));
        silence_weights(rest, len);
        break;
    case 2:
        silence_head(arg, strlen(arg));
        silence_head(rest, len);
        break;
    default: fuzz_check_size(arg, 16, 8192, IMAGE_MAX_PIXELS); break;
    }
    free(arg);
    return 0;
}
