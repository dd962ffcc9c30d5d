/* lib/fit's model-file readers (fit_cv_load: data/fit-cv.txt; fit_prior_load:
 * data/fit-mouth-prior.txt): NULL with a message a caller can tell apart (a file that cannot be
 * opened "cannot open ...", a bad line naming the file and line) and the values read (through
 * lib/fit/models_int.h: the models are opaque in fit.h). */
#include "check.h"

#include "fit/fit.h"
#include "fit/models_int.h"
#include "model/model.h"

static char tmpdir[] = "/tmp/test_fit_files.XXXXXX";
static ml_model_t *model;

/* Write text to the temporary file name (under tmpdir) and return its path. */
static const char *put(const char *name, const char *text)
{
    return check_put_file(tmpdir, name, text, -1);
}

static void test_cv_missing_is_eio(void)
{
    char err[512] = "", path[600];
    snprintf(path, sizeof path, "%s/no-such-file.txt", tmpdir);
    CHECK(fit_cv_load(path, err, sizeof err) == NULL);
    CHECK(FIT_EIO == AVF_EIO);
    CHECK(strstr(err, "cannot open") && strstr(err, path));
}

static void test_cv_bad_lines_are_eformat(void)
{
    char err[512] = "";
    const char *p = put("cv1.txt", "mode rgbd\nbias 1\nnot_a_cue 2\nmode colour\n");
    CHECK(fit_cv_load(p, err, sizeof err) == NULL);
    CHECK(FIT_EFORMAT == AVF_EFORMAT);
    CHECK(strstr(err, p) && strstr(err, "line 3") && strstr(err, "unknown cue name"));
    p = put("cv2.txt", "mode rgbd\nbias 1\n");
    CHECK(fit_cv_load(p, err, sizeof err) == NULL);
    CHECK(strstr(err, "both 'mode rgbd' and 'mode colour'"));
    p = put("cv3.txt", "bias 1\n");
    CHECK(fit_cv_load(p, err, sizeof err) == NULL);
    CHECK(strstr(err, "line 1") && strstr(err, "before any 'mode'"));
    p = put("cv4.txt", "mode rgbd\nbias 1e9\nmode colour\n");
    CHECK(fit_cv_load(p, err, sizeof err) == NULL && strstr(err, "line 2"));
}

static void test_cv_values(void)
{
    char err[512] = "";
    const char *p = put("cv5.txt", "# a comment\nmode colour\nbias -0.5\neq2 2.25 # why\n"
                                   "mode rgbd\nbias 1.5\nseen 3\n");
    fit_cv_model_t *m = fit_cv_load(p, err, sizeof err);
    CHECK(m != NULL);
    if (!m)
        return;
    CHECK_NEAR(m->bias[0], 1.5, 0);
    CHECK_NEAR(m->bias[1], -0.5, 0);
    CHECK_NEAR(m->w[1][FIT_CUE_EQ2], 2.25, 0);
    CHECK_NEAR(m->w[0][FIT_CUE_SEEN], 3, 0);
    CHECK_NEAR(m->w[0][FIT_CUE_EQ2], 0, 0); /* not named: 0 */
    fit_cv_free(m);
    CHECK(!strcmp(fit_cue_name(FIT_CUE_SEEN), "seen") && !fit_cue_name(FIT_N_CUES));
}

static void test_prior_codes_and_values(void)
{
    if (!model)
        SKIP("no data/face.model");
    char err[512] = "", path[600];
    fit_prior_t *pr;
    snprintf(path, sizeof path, "%s/no-such-prior.txt", tmpdir);
    CHECK((pr = fit_prior_load(path, model, err, sizeof err)) == NULL);
    CHECK(strstr(err, "cannot open the mouth prior"));
    const char *p = put("pr1.txt", "mean jawOpen 0.2\nmean noSuchShape 0.1\n");
    CHECK((pr = fit_prior_load(p, model, err, sizeof err)) == NULL);
    CHECK(strstr(err, "line 2") && strstr(err, "no such expression"));
    p = put("pr2.txt", "mean jawOpen 0.2\n");
    CHECK((pr = fit_prior_load(p, model, err, sizeof err)) == NULL);
    CHECK(strstr(err, "no 'prec' line"));
    p = put("pr3.txt", "mean jawOpen 0.2\nprec jawOpen mouthClose 0.5\nprec jawOpen jawOpen 2\n");
    CHECK((pr = fit_prior_load(p, model, err, sizeof err)) != NULL);
    if (!pr)
        return;
    int j = ml_expr_index(model, "jawOpen"), c = ml_expr_index(model, "mouthClose");
    uint32_t NE = ml_n_exp(model);
    int ok = pr->n_exp == NE && j >= 0 && c >= 0 && pr->mean[j] == 0.2f &&
             pr->prec[(size_t)j * NE + c] == 0.5f && pr->prec[(size_t)c * NE + j] == 0.5f &&
             pr->prec[(size_t)j * NE + j] == 2.0f && pr->prec[(size_t)c * NE + c] == 0;
    fit_prior_free(pr);
    CHECK(ok);
}

/* A prior value that is not a finite number within +-1e4 is refused (a NaN precision made every
 * weight of the expression solve NaN). */
static void test_prior_values_finite(void)
{
    if (!model)
        SKIP("no data/face.model");
    const char *bad[] = {"mean jawOpen nan\n", "mean jawOpen inf\n", "prec jawOpen jawOpen nan\n",
                         "prec jawOpen mouthClose -inf\n", "prec jawOpen jawOpen 1e5\n",
                         "mean jawOpen -2e4\n"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char text[128], err[512] = "";
        snprintf(text, sizeof text, "prec jawOpen jawOpen 1\n%s", bad[k]);
        const char *p = put("pr4.txt", text);
        fit_prior_t *pr = fit_prior_load(p, model, err, sizeof err);
        fit_prior_free(pr);
        CHECK(!pr && strstr(err, "line 2") && strstr(err, "not a finite number within +-1e4"));
    }
    char err[512] = "";
    const char *p = put("pr5.txt", "prec jawOpen jawOpen 1e4\nmean jawOpen -1e4\n");
    fit_prior_t *pr = fit_prior_load(p, model, err, sizeof err);
    CHECK(pr);
    fit_prior_free(pr);
}

/* The three readers' lines: a comment of any length is skipped whole (fgets used to hand its
 * tail over as the next line, read as data), a data line longer than the 256-byte buffer or
 * with a NUL byte is refused naming the line; each from a stream too. */
static void test_long_lines_and_streams(void)
{
    char err[512] = "";
    static char text[2048];
    int k = snprintf(text, sizeof text, "# ");
    while (k < 300)
        text[k++] = 'c';
    /* what the tail of the comment would have been read as: a weight of the colour mode */
    k += snprintf(text + k, sizeof text - (size_t)k,
                  " eq2 7\nmode rgbd\nbias 1\nmode colour\nbias 2\n");
    FILE *fp = fmemopen(text, (size_t)k, "r");
    CHECK(fp);
    fit_cv_model_t *m = fit_cv_load_fp(fp, "CV", err, sizeof err);
    fclose(fp);
    CHECK(m && m->bias[1] == 2 && m->w[0][FIT_CUE_EQ2] == 0 && m->w[1][FIT_CUE_EQ2] == 0);
    fit_cv_free(m);
    k = snprintf(text, sizeof text, "mode rgbd\nbias 1");
    while (k < 300)
        text[k++] = ' ';
    k += snprintf(text + k, sizeof text - (size_t)k, "\nmode colour\n");
    fp = fmemopen(text, (size_t)k, "r");
    CHECK(fp);
    m = fit_cv_load_fp(fp, "CV", err, sizeof err);
    fclose(fp);
    CHECK(!m && strstr(err, "'CV' line 2: longer than 255 bytes"));
    static const char nul[] = "mode rgbd\nbias 1\0 junk\nmode colour\n";
    fp = fmemopen((void *)nul, sizeof nul - 1, "r");
    CHECK(fp);
    m = fit_cv_load_fp(fp, "CV", err, sizeof err);
    fclose(fp);
    CHECK(!m && strstr(err, "'CV' line 2: a NUL byte"));
    static const char nulc[] = "mode rgbd # a \0 in a comment\nbias 1\nmode colour\n";
    fp = fmemopen((void *)nulc, sizeof nulc - 1, "r");
    CHECK(fp);
    m = fit_cv_load_fp(fp, "CV", err, sizeof err);
    fclose(fp);
    CHECK(m && m->bias[0] == 1);
    fit_cv_free(m);
    if (!model)
        SKIP("no data/face.model");
    /* a comment with a NUL byte used to make the output map skip the line after it */
    static const char map[] = "# \0\nmap jawOpen jawOpen 0.5\n";
    fp = fmemopen((void *)map, sizeof map - 1, "r");
    CHECK(fp);
    float *C = fit_exp_map_load_fp(fp, "MAP", model, err, sizeof err);
    fclose(fp);
    int j = ml_expr_index(model, "jawOpen");
    uint32_t NE = ml_n_exp(model);
    CHECK(C && j >= 0 && C[(size_t)j * NE + j] == 0.5f);
    free(C);
    k = snprintf(text, sizeof text, "# ");
    while (k < 300)
        text[k++] = 'c';
    k += snprintf(text + k, sizeof text - (size_t)k, " prec jawOpen jawOpen 5\n"
                  "prec jawOpen jawOpen 2\n");
    fp = fmemopen(text, (size_t)k, "r");
    CHECK(fp);
    fit_prior_t *pr = fit_prior_load_fp(fp, "PR", model, err, sizeof err);
    fclose(fp);
    CHECK(pr && pr->prec[(size_t)j * NE + j] == 2);
    fit_prior_free(pr);
}

/* mlfit --pose-oracle's table (fit_pose_table_load): comments anywhere, whole lines, every
 * value finite, a unit quaternion (normalised within 1%), times increasing, a bounded t_us;
 * a refusal names the file, the line and the value (its bytes escaped). */
static void test_pose_table(void)
{
    char err[512] = "";
    fit_pose_table_t pt;
    const char *p = put("pose.txt", "# t q T\n  # indented comment\n\n"
                                    "0 1 0 0 0 0 0 -60 # inline\n"
                                    "2000000 0 0 1.005 0 10 0 -80\n");
    CHECK(fit_pose_table_load(p, &pt, err, sizeof err) == 0);
    CHECK(pt.n == 2 && pt.t[1] == 2000000);
    CHECK(fabsf(pt.p[7 + 2] - 1) < 1e-6f && pt.p[7 + 4] == 10);
    float q[4], T[3];
    fit_pose_table_at(&pt, 1000000, q, T);
    CHECK(fabsf(T[0] - 5) < 1e-4f && fabsf(T[2] + 70) < 1e-4f);
    CHECK(fabsf(q[0] - q[2]) < 1e-5f && fabsf(q[0] * q[0] + q[2] * q[2] - 1) < 1e-5f);
    fit_pose_table_at(&pt, -5, q, T);
    CHECK(q[0] == 1 && T[2] == -60);
    fit_pose_table_free(&pt);
    CHECK(pt.n == 0 && !pt.t);

    /* a comment line over the buffer is one line, whatever it holds */
    char big[2000];
    memset(big, 'x', sizeof big);
    big[0] = '#';
    memcpy(big + 1500, "\n5 1 0 0 0 0 0 0\n", 18);
    CHECK(fit_pose_table_load(put("pose.txt", big), &pt, err, sizeof err) == 0 && pt.n == 1 &&
          pt.t[0] == 5);
    fit_pose_table_free(&pt);

    static const struct {
        const char *text, *want;
    } refused[] = {
        {"0 1 0 0\n", "line 1: want 't_us qw qx qy qz tx ty tz', times increasing (4 fields"},
        {"0 1 0 0 0 0 0 0 7\n", "line 1: want 't_us qw qx qy qz tx ty tz', times increasing (over 8"},
        {"5 1 0 0 0 0 0 0\n5 1 0 0 0 0 0 0\n", "line 2: want 't_us qw qx qy qz tx ty tz', times increasing (t_us 5 after 5)"},
        {"9 1 0 0 0 0 0 0\n3 1 0 0 0 0 0 0\n", "line 2: want 't_us qw qx qy qz tx ty tz', times increasing (t_us 3 after 9)"},
        {"0 nan 0 0 0 0 0 0\n", "line 1: a quaternion element not finite within +-1: 'nan'"},
        {"0 1 0 0 0 inf 0 0\n", "line 1: a translation not finite within +-1e5 cm: 'inf'"},
        {"0 1 0 0 0 1e300 0 0\n", "line 1: a translation not finite within +-1e5 cm: '1e300'"},
        {"0 0 0 0 0 0 0 0\n", "line 1: the quaternion (qw qx qy qz) has norm 0, not 1"},
        {"0 0.5 0 0 0 0 0 0\n", "line 1: the quaternion (qw qx qy qz) has norm 0.5, not 1"},
        {"99999999999999999999 1 0 0 0 0 0 0\n", "line 1: t_us beyond +-1e18: '99999999999999999999'"},
        {"2000000000000000000 1 0 0 0 0 0 0\n", "line 1: t_us beyond +-1e18"},
        {"1.5 1 0 0 0 0 0 0\n", "t_us is not an integer: '1.5'"},
        {"0 1 0 0 0 0 0 0x\n", "line 1: want 't_us qw qx qy qz tx ty tz', times increasing: not a number: '0x'"},
        {"0 1 0 0 0 0 0 \x01\xff\n", "not a number: '\\x01\\xff'"},
        {"# only a comment\n\n", "': no pose"},
        {"", "': no pose"},
    };
    for (size_t i = 0; i < sizeof refused / sizeof *refused; i++) {
        err[0] = 0;
        p = put("pose.txt", refused[i].text);
        CHECK(fit_pose_table_load(p, &pt, err, sizeof err) == FIT_EFORMAT && pt.n == 0);
        CHECK(strstr(err, refused[i].want) && strstr(err, p) && !strchr(err, '\n'));
        for (const char *c = err; *c; c++)
            CHECK((unsigned char)*c >= 0x20 && (unsigned char)*c < 0x7f);
        if (!strstr(err, refused[i].want))
            printf("  case %zu: %s\n", i, err);
    }
    /* a data line over 511 bytes, a NUL byte: refused, not split */
    char longl[700];
    memset(longl, ' ', sizeof longl);
    memcpy(longl, "0 1 0 0 0 0 0 0", 15);
    longl[sizeof longl - 1] = 0;
    CHECK(fit_pose_table_load(put("pose.txt", longl), &pt, err, sizeof err) == FIT_EFORMAT &&
          strstr(err, "line 1: longer than 511 bytes"));
    FILE *f = fmemopen((char[]){"0 1 0 0\0 0 0 0 0\n"}, 17, "r");
    CHECK(f && fit_pose_table_load_fp(f, "mem", &pt, err, sizeof err) == FIT_EFORMAT &&
          strstr(err, "'mem' line 1: a NUL byte"));
    if (f)
        fclose(f);
    char path[600];
    snprintf(path, sizeof path, "%s/no-such-pose.txt", tmpdir);
    CHECK(fit_pose_table_load(path, &pt, err, sizeof err) == FIT_EIO &&
          strstr(err, "cannot open the pose oracle"));
}

int main(void)
{
    if (!mkdtemp(tmpdir)) {
        printf("FAIL setup: cannot make %s\n", tmpdir);
        return 1;
    }
    char mpath[512], err[512];
    check_root_path("data/face.model", mpath, sizeof mpath);
    if (ml_load(mpath, &model, err, sizeof err))
        model = NULL;
    RUN(test_cv_missing_is_eio);
    RUN(test_cv_bad_lines_are_eformat);
    RUN(test_cv_values);
    RUN(test_prior_codes_and_values);
    RUN(test_prior_values_finite);
    RUN(test_long_lines_and_streams);
    RUN(test_pose_table);
    ml_free(model);
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd))
        printf("  could not remove %s\n", tmpdir);
    CHECK_EXIT();
}
