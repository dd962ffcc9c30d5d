/* lipregress: PSPP + FIT -> MOUTH, the lip motion regression of paper Sec. 5.3 (lib/lipreg)
 * on the audio-visual database of Sec. 4.2 (lib/avdb). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avdb/avdb.h"
#include "common/cli.h"
#include "common/opts.h"
#include "frame/sync.h"
#include "frame_schema.h"
#include "lipreg/adapt.h"
#include "lipreg/lipreg.h"
#include "model/model.h"
#include "util/clock.h"

typedef enum { M_FUSED, M_AUDIO_ONLY, M_VISUAL_ONLY, M_VISUAL_KNN, M_BLEND } mode_e;

typedef struct {
    const char *db, *model;
    lipreg_opts_t lr;
    lipreg_adapt_opts_t ad;
    int adapt;
    float adapt_apply_cv;
    mode_e mode;
    int n_modes, dp, stats, paper, preset, no_depth;
    long max_wait_ms, no_video_ms;
    double pspp_period_ms, audio_lag_ms;
    long random_n, random_da;
} options;

static void set_mode(options *o, mode_e m)
{
    o->mode = m;
    o->n_modes++;
}
static void opt_mode(void *op, const char *opt, const char *val)
{
    (void)val;
    set_mode(op, !strcmp(opt, "--audio-only")    ? M_AUDIO_ONLY
                 : !strcmp(opt, "--visual-only") ? M_VISUAL_ONLY
                 : !strcmp(opt, "--visual-knn")  ? M_VISUAL_KNN
                                                 : M_BLEND);
}
static void opt_random_db(void *op, const char *opt, const char *v)
{
    (void)opt;
    options *o = op;
    char *end;
    o->random_n = strtol(v, &end, 10);
    o->random_da = 120;
    if (*end == ':')
        o->random_da = strtol(end + 1, &end, 10);
    if (*end || o->random_n < 1 || o->random_n > 100000000 || o->random_da < 1 ||
        o->random_da > 100000)
        cli_usage_error("--random-db wants N or N:DIM_A (e.g. 200000:120), got '%s'", v);
}

/* --tuned: avface's measured settings, chosen on the tune take and the fusion job's own
 * gestural render (scripts/bench.d/fusion.sh). The paper's beta: session 6's beta rule
 * (--beta-power 2 --beta-scale 3.3) won colour on the old held-out takes but lost RGB-D on the
 * alt- ones; the session-7 hypothesis "it helps colour-only FIT and hurts RGB-D FIT" failed on
 * four new held-out takes (n7-, fusion.sh FUSION_PARTS=beta): colour 0.2317 cm without the
 * rule, 0.2336 with it (it won the two cohen-massaro takes, lost the two gestural ones). */
#define TUNED_AVERAGE 10
#define TUNED_SMOOTH_MS 20.0f
/* Session 8: the fused mode's KNN mean over K = 40 per tree, the 40 best of Eq. 3 (chosen on
 * tune and gtune: lower fused Avd on both with each camera), then held on the three new held-out
 * takes n8-scot, n8-gcathy, n8-far (fusion.sh FUSION_PARTS=knn): fused Avd lower on every one
 * with each camera (RGB-D pooled 0.1366 -> 0.1358 cm, colour 0.2126 -> 0.2102). Not for the
 * audio-only regression (--audio-only, --blend's audio half), where it lost on those takes
 * (Cor 0.480 -> 0.479 RGB-D, 0.474 colour), nor the untested --visual-knn: those keep K 20 and
 * the mean of 10. */
/* Session 9: --v-trust 5000 (beta x min(1, S / O), the lips' running agreement with the
 * audio's database frames), chosen on tune, gtune, look-1 and look-4, failed its rule fixed
 * before the held-out n9- takes were scored (fusion.sh FUSION_PARTS=trust): colour fused Avd
 * 0.2550 -> 0.2400 cm, but RGB-D 0.1468 -> 0.1500 (more than the 0.002 allowed; n9-gcathy,
 * gestural, 0.1486 -> 0.1567: a speaker whose style the database lacks looks like a bad fit
 * with depth too). An option, not in --tuned. */
#define TUNED_FUSED_K 40
#define TUNED_FUSED_AVERAGE 40
/* Session 9, second round: --v-trust 5000 --v-trust-mix (beta x (c^v + (1 - c^v) f), f the
 * lips' running agreement with the audio's database frames), chosen on tune, gtune, look-1 and
 * look-4, passed its rule fixed before the held-out n9b- takes were scored (fusion.sh
 * FUSION_PARTS=trust, TAKES="n9b-lanc n9b-gcathy n9b-gdim"): colour fused Avd 0.2614 ->
 * 0.2574 cm, RGB-D 0.1951 -> 0.1937, clear frames below visual-only with each camera. Fused
 * KD-tree search only (not --full-search); a given --v-trust MS is kept. */
#define TUNED_V_TRUST_MS 5000.0f
/* Session 10: --tuned --no-depth (the FIT from a colour-only fit, mlfit --no-depth) takes the
 * plain factor beta x min(1, S / O) instead of the mix. Hypothesis from n9 (colour 0.2550 ->
 * 0.2400 cm plain, 0.2505 mixed) and n9b; its rule (bench.d/fusion-camtrust.sh), committed
 * before the seven held-out n10-/n10b- takes were scored with it: pooled colour fused Avd
 * 0.2596 -> 0.2478 cm (lower on every take), clear frames 0.2489 against visual-only's 0.2830.
 * RGB-D keeps the mix (there the plain factor lost on n9: 0.1468 -> 0.1500; on n10 0.1837
 * both). With mlfit's identity refit (its default since 9794ea3) on the same takes: colour
 * 0.2492 -> 0.2416, every take lower; RGB-D 0.1652 mixed, 0.1681 plain. The FIT stream does
 * not say whether depth was used, hence the option.
 * Session 14: the mix again for colour-only FITs, now that their front is facemark
 * --refine-lips with a c^v trained on the measured occlusion label (clear c^v 0.59 -> 0.77,
 * better calibrated): its rule (bench.d/colour-mix15.sh, committed before the six held-out
 * n15- takes were rendered; the hypothesis from the spent n13- takes, 0.2059 -> 0.2036 cm):
 * pooled colour fused Avd 0.1800 -> 0.1781 cm, clear 0.1726 against visual-only's 0.1927, no
 * take above +0.008. So the mix is in --tuned with either camera; --no-depth keeps
 * --v-z-weight 0. */
/* Session 11: --v-z-weight 0 (the lips' depth left out of Eq. 1, the v-tree and --v-trust's S
 * and O: a colour-only fit infers it, the camera did not see it), chosen on the ten tuning
 * takes for colour-only FITs (fused Avd 0.2333 -> 0.2244 cm; RGB-D worse at every weight
 * below 1). Round 1 (bench.d/fusion-vz.sh) failed on the seven held-out n11- takes: pooled
 * colour 0.2363 -> 0.2316 cm and clear frames below visual-only, but n11-gcathy +0.0102 cm
 * (more than the 0.01 allowed). Round 2, the same rule committed before its takes were scored,
 * on the eight n11v-/n11w- takes with mlfit's colour-only output map (0b31d9d): passed, colour
 * 0.2044 -> 0.2014 cm, clear 0.2014 vs visual-only 0.2247, no take above +0.007. So --tuned
 * --no-depth's fused greedy search has it (unless --v-z-weight is given). */
#define TUNED_NO_DEPTH_V_Z_WEIGHT 0.0f

#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("--db", "FILE", CLI_STR, db, 0, 0,
        "audio-visual database (default build/avdb/default.avdb; make avdb\nbuilds it)"),
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model, for the neutral lip vector v(0) of the neutral\ncandidate (default "
        "data/face.model)"),
    OPT("-K", "N", CLI_INT, lr.K, 1, LIPREG_MAX_K,
        "nearest neighbours per KD-tree (default 20: 2K candidates)"),
    OPT("-f", "N", CLI_INT, lr.f, 0, LIPREG_MAX_F,
        "backward PSPP neighbours in Eq. 1 and half length of a candidate\nsequence k-f..k+f "
        "(default 2)"),
    OPT("--alpha", "A", CLI_FLOAT, lr.alpha, 0, 1e9, "smoothness weight of Eq. 3 (default 5)"),
    OPT("--beta-scale", "S", CLI_FLOAT, lr.beta_scale, 0, 1e9,
        "beta = S exp(-c^a / c^v) in Eq. 1 (default 2.7; c^v = 0: beta 0)"),
    OPT("--beta-power", "P", CLI_FLOAT, lr.beta_power, 0.01, 16,
        "beta = S exp(-c^a / (c^v)^P) (default 1 = the paper; above 1 the\nlips' weight falls "
        "faster with c^v)"),
    OPT("--silence-threshold", "X", CLI_FLOAT, lr.silence_threshold, 0, 1,
        "c^a = 0 when the PSPP silence element > X (default 0.4)"),
    OPT("--cv-threshold", "X", CLI_FLOAT, lr.cv_threshold, 0, 1,
        "c^a = 0 and c^v < X: the neutral sequence is the only candidate,\nsource 1 (default "
        "0.5)"),
    OPT("--average", "M", CLI_INT, lr.average, 1, 2 * LIPREG_MAX_K,
        "greedy output: the mean w of the M candidates of smallest Eq. 3\n(the path still "
        "follows the best one; default 1 = the paper)"),
    OPT("--smooth", "MS", CLI_FLOAT, lr.smooth_ms, 0, 1e6,
        "greedy output: causal exponential smoothing of w^M, time\nconstant MS (default 0 = "
        "none, the paper)"),
    OPT("--silence-relax", "MS", CLI_FLOAT, lr.silence_relax_ms, 0, 1e6,
        "greedy output: when the neutral sequence is chosen (silence, no\nusable lips) relax "
        "from the previous output to w = 0 with time\nconstant MS instead of jumping (default "
        "0 = jump, the paper;\n100 helps on actors with the database's coarticulation model "
        "and\nhurts on others: not in --tuned, may be added to it)"),
    OPT("--silence-relax-damped", NULL, CLI_FLAG, lr.silence_relax_damped, 0, 0,
        "with --silence-relax MS: the pause model (not the paper; off by\ndefault): a critically "
        "damped relaxation w_s (1 + L/tau) exp(-L/tau)\nfrom the last speech output w_s, L the "
        "time since it, tau = MS: the\nmouth holds, then closes, as in the database's own "
        "pauses (MS 90\nfits them: bench.d/fusion-pause.sh)"),
    OPT("--pause-mean", NULL, CLI_FLAG, lr.pause_mean, 0, 0,
        "greedy output: the neutral choice (silence, no usable lips) gives\nthe database's "
        "mean mouth m(L) at the same time L into its pauses\n(its pause gestures' expected "
        "shape) instead of w = 0; with\n--silence-relax the last output's offset from m "
        "decays onto it (not\nthe paper; off by default)"),
    OPT("--v-trust", "MS", CLI_FLOAT, lr.v_trust_ms, 0, 1e9,
        "Eq. 1's beta x min(1, S / O) (not the paper; off by default): over\nspeech frames "
        "with c^v >= --v-trust-cv, causal running means\n(time constant MS) of S, the spread "
        "in v of a_t's K nearest\ndatabase frames around their mean v^a, and O = ||v_t - "
        "v^a||^2:\nlips far from every sound's database frames weigh less (issue 9,\n"
        "session 9; alone it lost RGB-D on the held-out n9- takes; --tuned has\nit with "
        "--v-trust-mix)"),
    OPT("--v-trust-cv", "X", CLI_FLOAT, lr.v_trust_cv, 0, 1,
        "--v-trust learns from speech frames with c^v >= X (default 0.3)"),
    OPT("--v-trust-mix", NULL, CLI_FLAG, lr.v_trust_mix, 0, 0,
        "--v-trust's factor f as c^v + (1 - c^v) f: lips right (probability\nc^v) keep "
        "the paper's beta, their distance the speaker's style"),
    OPT("--v-trust-scale", "C", CLI_FLOAT, lr.v_trust_scale, 1e-6, 1e6,
        "--v-trust's factor is min(1, C S / O) (default 1)"),
    OPT("--v-z-weight", "W", CLI_FLOAT, lr.v_z_weight, 0, 1e6,
        "lambda_z, the weight of the lips' depth (z) where the tracked lips\nmeet the "
        "database's: Eq. 1's beta ||v_t - v_k||^2 with each vertex's\ndz^2 x W, the v-tree's "
        "K nearest under that distance (an index\nloaded from the database when it stores "
        "one for W, as avdb-build\n--merge does for 0, else built at start-up, ~1.3 s) and "
        "--v-trust's\nS and O (not the paper; default 1; 0 = z ignored: a colour-only fit\n"
        "sees x and y, not depth; issue 9, session 11: 0 is in --tuned\n--no-depth, passed "
        "on the held-out n11v-/n11w- takes,\nbench.d/fusion-vz.sh round 2)"),
    OPT("--no-depth", NULL, CLI_FLAG, no_depth, 0, 0,
        "with --tuned: the FIT comes from a colour-only fit (mlfit\n--no-depth, a webcam): "
        "the fused mode's --v-z-weight is 0 (session 11:\n0.2044 -> 0.2014 cm on eight "
        "held-out takes, bench.d/fusion-vz.sh);\n--v-trust-mix as with depth (session 14: "
        "0.1800 -> 0.1781 cm on the\nsix held-out n15- takes, bench.d/colour-mix15.sh; "
        "sessions 10-13\ntook the plain factor here); other modes unchanged"),
    OPT("--tuned", NULL, CLI_FLAG, preset, 0, 0,
        "--average 10 --smooth 20 (fused: -K 40 --average 40 --smooth 20\n--v-trust 5000 "
        "--v-trust-mix; --no-depth: --v-z-weight 0): avface's\nmeasured settings, chosen "
        "on the tune takes (what scripts/demo and\nscripts/live run; bench.d/fusion.sh; the "
        "paper's beta: the beta rule\nlost on held-out takes)"),
    OPT("--paper", NULL, CLI_FLAG, paper, 0, 0,
        "Sec. 5.3 exactly: --average 1 --smooth 0 --silence-relax 0 (the\ndefaults; every "
        "constant above defaults to the paper's value)"),
    OPT("--adapt", NULL, CLI_FLAG, adapt, 0, 0,
        "per-user adaptation of the audio half (not the paper; off by\ndefault, not in "
        "--tuned: it did not win on the tuning takes):\nwhile c^v >= --adapt-learn-cv learn "
        "an affine map per coefficient\nfrom the audio-only search's w to the FIT's w_exp, "
        "and apply it\nwhere audio drives the result (fused: c^v < --adapt-apply-cv;\n"
        "--audio-only, --blend: the audio half of every speech frame)"),
    OPT("--adapt-tau", "MS", CLI_FLOAT, ad.tau_ms, 0, 1e9,
        "--adapt forgets with this time constant (default 0 = never)"),
    OPT("--adapt-prior", "P", CLI_FLOAT, ad.prior, 1e-3, 1e9,
        "--adapt's prior towards the identity map, in trusted frames\n(default 50)"),
    OPT("--adapt-learn-cv", "X", CLI_FLOAT, ad.learn_cv, 0, 1,
        "--adapt learns from speech frames with c^v >= X (default 0.8)"),
    OPT("--adapt-apply-cv", "X", CLI_FLOAT, adapt_apply_cv, 0, 1.01,
        "--adapt maps the fused result where c^v < X (default 0.5)"),
    OPT("--checks", "N", CLI_INT, lr.checks, 0, 1000000,
        "FLANN search effort, leaves visited (default 128; 0 = exact scan)"),
    OPT("--full-search", NULL, CLI_FLAG, lr.full_search, 0, 0,
        "exact Eq. 1 over all N database frames, the 2K best (Fig. 4's\nreference; slow) "
        "instead of the two KD-trees"),
    OPT("--dp", NULL, CLI_FLAG, dp, 0, 0,
        "offline: dynamic programming (Viterbi) over each whole segment\n(up to END) "
        "minimising the sum of Eq. 3; its MOUTH frames come\nwhen the segment ends, memory "
        "grows with it (default: greedy)"),
    CLI_OPT_CALL("--audio-only", NULL, opt_mode,
                 "beta = 0, candidates from the a-tree only; needs no video (works\non a "
                 "PSPP-only stream; silence gives the neutral mouth)"),
    CLI_OPT_CALL("--visual-only", NULL, opt_mode,
                 "the visual tracking baseline (Sec. 6.1.2): w^M = the FIT's w_exp"),
    CLI_OPT_CALL("--visual-knn", NULL, opt_mode,
                 "database regression with the audio term dropped, candidates from\nthe "
                 "v-tree (c^a counts as 0)"),
    CLI_OPT_CALL("--blend", NULL, opt_mode,
                 "comparison baseline, not the paper's method: naive confidence\nblending "
                 "(c^a w_audio + c^v w_visual) / (c^a + c^v) of the\n--audio-only regression "
                 "and the FIT's w_exp, neutral when both 0"),
    OPT("--max-wait-ms", "MS", CLI_LONG, max_wait_ms, 0, 60000,
        "a FIT waits at most this much stream time for its PSPP match\n(default 100)"),
    OPT("--no-video-ms", "MS", CLI_LONG, no_video_ms, 0, 60000,
        "a PSPP frame with no FIT within MS of it gets its own MOUTH\n(default 100)"),
    OPT("--pspp-period-ms", "P", CLI_DOUBLE, pspp_period_ms, 0, 1000,
        "PSPP frames come P ms apart (default 10, dnn-pspp's 100 Hz): a\nFIT's match is final "
        "as soon as the newest PSPP is within P of its\ntime, without waiting for a later one "
        "(same results; a PSPP closer\nthan P to the previous one that would have changed a "
        "match already\nwritten is an error); 0 = wait for a PSPP later than the FIT"),
    OPT("--audio-lag", "MS", CLI_DOUBLE, audio_lag_ms, 0, 1000,
        "low latency (live): match a FIT at t with the PSPP at or before\nt - MS (default 0). "
        "A PSPP frame describes the 25 ms window centred\non its time, so the exact match "
        "waits for audio up to 12.5 ms after\nthe FIT plus the capture's audio chunk; MS >= "
        "that waits for none.\nResults depend on time stamps only: a replay of a live "
        "session\ngives the live output"),
    OPT("--stats", NULL, CLI_FLAG, stats, 0, 0,
        "at the end, one line on stderr: frames, CPU ms per frame of the\nregression, AvE "
        "(average per-frame energy of the chosen path,\nTable 1); then the start-up time "
        "and, with --v-z-weight, whether its\nv-tree was loaded from the database or built; "
        "with --adapt a line:\nframes learned and mapped"),
    CLI_OPT_CALL("--random-db", "N[:DIM_A]", opt_random_db,
                 "benchmark aid: instead of --db, a synthetic random database of\nN frames "
                 "(sentences of 250; w random, v from the face model;\nDIM_A posteriors, "
                 "default 120), with its KD-trees"),
};
static const cli_cmd_t cmdline = {
    "lipregress: regress the mouth shape w^M from speech and lip tracking (paper Sec. 5.3).\n"
    "Usage: lipregress [options] < FRAMES > FRAMES\n",
    opt_table, CLI_NOPTS(opt_table), 21,
    "Every input frame passes through unchanged. A MOUTH frame (c^a, c^v, beta, source, w^M)\n"
    "is added for each FIT frame, at the FIT's t_us, none dropped: Eq. 1 uses the FIT's lip\n"
    "vector v_t and c^v (0 when tracked = 0) and the PSPP frame at or before its time with\n"
    "the f PSPP frames before that one (the first one stands in for missing history; no\n"
    "PSPP at all: c^a = 0, no audio term). Without video, a PSPP frame with no FIT within\n"
    "--no-video-ms of it gets its own MOUTH at its t_us (100 Hz): an audio-only stream gives\n"
    "one MOUTH per PSPP frame. Consecutive outputs Delta = round(dt / 10 ms) apart compare\n"
    "their candidate sequences shifted by Delta in Eq. 3 (Delta = 1 at 100 Hz: the paper's).\n"
    "Lookahead (greedy): a FIT's MOUTH is written once its PSPP match is final: the newest\n"
    "PSPP is less than --pspp-period-ms before the FIT's time (less --audio-lag) or later\n"
    "than it, at END, or once a FIT more than --max-wait-ms (100 ms) later has arrived.\n"
    "The PSPP at t needs audio up to t + 12.5 ms (dnn-pspp's causal model; its two-sided\n"
    "model 50 ms more), so a FIT waits for about that much audio after its time; with\n"
    "--audio-lag L it waits for L less. An audio-only MOUTH once a PSPP --no-video-ms (100 "
    "ms) later has arrived or a\nFIT near it shows there is video. END ends a segment: "
    "pending MOUTHs are written before\nit and the search starts afresh. --adapt's map is "
    "kept across segments (one speaker).\nDatabase, face model, FIT and PSPP must agree: "
    "n_exp, expression names, dim_v = 3 n_lip,\ndim_a = PSPP n_classes.\n"};

/* The cross-option rules, after the table has filled o. */
static void check_options(options *o)
{
    int tuned = cli_opts_given(&cmdline, "--average") || cli_opts_given(&cmdline, "--smooth");
    int relax = cli_opts_given(&cmdline, "--silence-relax") || o->lr.pause_mean;
    if (o->lr.silence_relax_damped && !(o->lr.silence_relax_ms > 0))
        cli_usage_error("--silence-relax-damped shapes --silence-relax MS: give --silence-relax "
                        "with MS > 0 too");
    if (o->paper && (tuned || relax))
        cli_usage_error("--paper sets --average 1 --smooth 0 --silence-relax 0, no --pause-mean: "
                        "give either --paper or those");
    if (o->preset && (tuned || o->paper))
        cli_usage_error("--tuned sets --average 10 --smooth 20 (fused: -K 40 --average 40 "
                        "--v-trust 5000 --v-trust-mix): give either --tuned or those (or --paper)");
    if (o->no_depth && !o->preset)
        cli_usage_error("--no-depth selects --tuned's colour-only settings: give --tuned too "
                        "(or spell them: -K 40 --average 40 --smooth 20 --v-trust 5000)");
    if (o->preset) {
        o->lr.average = TUNED_AVERAGE;
        o->lr.smooth_ms = TUNED_SMOOTH_MS;
        if (o->mode == M_FUSED) {
            o->lr.average = TUNED_FUSED_AVERAGE;
            if (!cli_opts_given(&cmdline, "-K"))
                o->lr.K = TUNED_FUSED_K;
            if (!o->lr.full_search) {
                if (!cli_opts_given(&cmdline, "--v-trust"))
                    o->lr.v_trust_ms = TUNED_V_TRUST_MS;
                o->lr.v_trust_mix = 1; /* both cameras (session 14, above) */
                if (o->no_depth && !cli_opts_given(&cmdline, "--v-z-weight"))
                    o->lr.v_z_weight = TUNED_NO_DEPTH_V_Z_WEIGHT;
            }
        }
    }
    if (o->n_modes > 1)
        cli_usage_error("--audio-only, --visual-only, --visual-knn and --blend exclude each "
                        "other: give one");
    if (o->lr.v_trust_ms > 0 && (o->mode != M_FUSED || o->lr.full_search))
        cli_usage_error("--v-trust weighs the lips of the fused KD-tree search: not with "
                        "--audio-only, --visual-only, --visual-knn, --blend or --full-search");
    if (o->lr.v_z_weight != 1.0f &&
        (o->mode == M_AUDIO_ONLY || o->mode == M_VISUAL_ONLY || o->mode == M_BLEND))
        cli_usage_error("--v-z-weight %g weighs the lips the database search compares: not "
                        "with --audio-only, --visual-only or --blend", (double)o->lr.v_z_weight);
    if (o->dp && (o->mode == M_VISUAL_ONLY || o->mode == M_BLEND))
        cli_usage_error("--dp searches the database: not with --visual-only or --blend");
    if (o->adapt && (o->dp || o->mode == M_VISUAL_ONLY || o->mode == M_VISUAL_KNN))
        cli_usage_error("--adapt adapts the audio half of the greedy search: not with --dp, "
                        "--visual-only or --visual-knn");
    if (o->db && o->random_n)
        cli_usage_error("--db and --random-db exclude each other");
}

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    /* Every constant defaults to the paper's value (issue 9); --tuned adds the KNN mean and
     * smoothing measured in scripts/bench.d/fusion.sh. */
    lipreg_opts_default(&o.lr);
    lipreg_adapt_opts_default(&o.ad);
    o.adapt_apply_cv = 0.5f;
    o.max_wait_ms = 100;
    o.no_video_ms = 100;
    o.pspp_period_ms = 10;
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unexpected argument '%s' (lipregress reads frames on stdin)",
                        argv[pos[0]]);
    check_options(&o);
    o.lr.mode = o.mode == M_AUDIO_ONLY || o.mode == M_BLEND ? LIPREG_AUDIO_ONLY
                : o.mode == M_VISUAL_KNN                    ? LIPREG_VISUAL_KNN
                                                            : LIPREG_FUSED;
    return o;
}

/* ---- the synthetic database of --random-db ---------------------------------------------- */

static uint64_t rng_state = 0x9e3779b97f4a7c15ull;
static double urand(void)
{
    rng_state ^= rng_state << 13, rng_state ^= rng_state >> 7, rng_state ^= rng_state << 17;
    return (rng_state >> 11) * (1.0 / 9007199254740992.0);
}

/* Phone-state-like posteriors (a state held 3-10 frames, most mass on it) and smoothly
 * wandering expression weights, v from the face model on the neutral identity. */
static avdb_t *random_db(long n, long da, const ml_model_t *m)
{
    uint32_t ne = ml_n_exp(m), nl;
    const uint32_t *mouth = ml_mouth_vertices(m, &nl);
    const char **names = malloc(sizeof(char *) * ne);
    float *a = malloc(sizeof(float) * (size_t)da), *w = calloc(ne, sizeof(float)),
          *goal = calloc(ne, sizeof(float)), *v = malloc(sizeof(float) * 3 * nl),
          *w_id = calloc(ml_n_id(m) + 1, sizeof(float));
    char err[512];
    if (!names || !a || !w || !goal || !v || !w_id)
        cli_die(EXIT_RUNTIME, "out of memory (--random-db)");
    for (uint32_t j = 0; j < ne; j++)
        names[j] = ml_expr_name(m, j);
    ml_subset_t *sub = ml_subset_new(m, mouth, nl, w_id, err, sizeof err);
    avdb_builder_t *b = sub ? avdb_builder_new((uint32_t)da, 3 * nl, ne, names, err, sizeof err)
                            : NULL;
    if (!b)
        cli_die(EXIT_RUNTIME, "--random-db: %s", err);
    long state = 0, hold = 0;
    for (long i = 0; i < n; i++) {
        if (i % 250 == 0) {
            char name[32];
            snprintf(name, sizeof name, "random/%ld", i / 250);
            if (avdb_builder_sentence(b, name, err, sizeof err))
                cli_die(EXIT_RUNTIME, "--random-db: %s", err);
        }
        if (hold-- <= 0) {
            state = (long)(urand() * da) % da;
            hold = 3 + (long)(urand() * 8);
            for (uint32_t j = 0; j < ne; j++)
                goal[j] = urand() < 0.15 ? (float)urand() : 0.0f;
        }
        float s = 0;
        for (long c = 0; c < da; c++)
            s += a[c] = (float)(0.02 * urand());
        a[state] += 1.0f - s > 0.3f ? 1.0f - s : 0.3f;
        s = 0;
        for (long c = 0; c < da; c++)
            s += a[c];
        for (long c = 0; c < da; c++)
            a[c] /= s;
        for (uint32_t j = 0; j < ne; j++)
            w[j] += 0.3f * (goal[j] - w[j]);
        ml_subset_eval(sub, w, v);
        if (avdb_builder_add(b, i * 10000, a, state < da / 20 ? a[state] : 0.0f, v, w, err,
                             sizeof err))
            cli_die(EXIT_RUNTIME, "--random-db: %s", err);
    }
    const char *tmp = getenv("TMPDIR");
    char path[512];
    snprintf(path, sizeof path, "%s/lipregress-random-%ld.avdb", tmp && *tmp ? tmp : "/tmp",
             (long)getpid());
    avdb_t *db;
    if (avdb_builder_write(b, path, 1, err, sizeof err) || avdb_load(path, &db, err, sizeof err)) {
        unlink(path);
        cli_die(EXIT_RUNTIME, "--random-db: %s", err);
    }
    unlink(path); /* the mapping stays valid */
    avdb_builder_free(b);
    ml_subset_free(sub);
    free(names), free(a), free(w), free(goal), free(v), free(w_id);
    return db;
}

/* ---- setup ------------------------------------------------------------------------------- */

static avdb_t *open_db(const options *o, const char **path_out)
{
    const char *path = o->db ? o->db : cli_root_path("build/avdb/default.avdb");
    *path_out = path;
    if (access(path, R_OK))
        cli_die(EXIT_RUNTIME, "cannot read the database '%s': make avdb builds the default one "
                "(or pass --db FILE)", path);
    char err[1024];
    avdb_t *db;
    if (avdb_load(path, &db, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s (make avdb rebuilds the default database)", err);
    /* a shard written without its KD-trees: build them here rather than refuse it */
    if (!avdb_has_index(db) && o->lr.checks > 0 && !o->lr.full_search &&
        avdb_build_index(db, err, sizeof err))
        cli_die(EXIT_RUNTIME, "database '%s': %s", path, err);
    return db;
}

/* v(0): the mouth vertices of w = 0 on the neutral identity; checks the model against db. */
static float *neutral_lips(const ml_model_t *m, const char *mpath, const avdb_t *db,
                           const char *dbpath)
{
    uint32_t nl;
    const uint32_t *mouth = ml_mouth_vertices(m, &nl);
    if (ml_n_exp(m) != avdb_n_exp(db))
        cli_die(EXIT_RUNTIME, "face model '%s' has n_exp = %u, the database '%s' n_exp = %u: "
                "pass the face model the database was built with (-m)", mpath, ml_n_exp(m),
                dbpath, avdb_n_exp(db));
    for (uint32_t j = 0; j < ml_n_exp(m); j++)
        if (strcmp(ml_expr_name(m, j), avdb_exp_name(db, j)))
            cli_die(EXIT_RUNTIME, "expression %u is '%s' in face model '%s' but '%s' in the "
                    "database '%s': pass the face model the database was built with (-m)", j,
                    ml_expr_name(m, j), mpath, avdb_exp_name(db, j), dbpath);
    if (3 * nl != avdb_dim_v(db))
        cli_die(EXIT_RUNTIME, "face model '%s' has %u lip vertices (dim_v %u), the database "
                "'%s' dim_v = %u: pass the face model the database was built with (-m)", mpath,
                nl, 3 * nl, dbpath, avdb_dim_v(db));
    float *v0 = malloc(sizeof(float) * 3 * nl + 1);
    float *w_id = calloc(ml_n_id(m) + 1, sizeof(float));
    float *w = calloc(ml_n_exp(m) + 1, sizeof(float));
    if (!v0 || !w_id || !w || ml_eval_subset(m, w_id, w, mouth, nl, v0))
        cli_die(EXIT_RUNTIME, "out of memory");
    free(w_id), free(w);
    return v0;
}

/* ---- events -------------------------------------------------------------------------------- */

enum { EV_FIT, EV_PSPP };

/* A FIT waiting for its PSPP match, or a PSPP frame that may need its own (audio-only) MOUTH. */
typedef struct {
    int kind;
    int64_t t;
    uint32_t tracked;
    float c_visual;
    float *v, *w_exp; /* FIT only, owned */
} event_t;

typedef struct {
    options o;
    avdb_t *db;
    const char *dbpath;
    uint32_t da, dv, ne; /* expected dimensions (from db; visual-only: from the first FIT) */
    lipreg_t *lr;
    lipreg_t *lr_audio;  /* --adapt in the fused mode: the audio-only search beside it */
    lipreg_adapt_t *ad;  /* --adapt: the per-user map of the audio half */
    float *wad;          /* its output */
    uint64_t n_learned, n_adapted;
    frame_sync_t *sync;
    frame_writer_t *w;
    event_t *ev;
    size_t n_ev, cap_ev;
    int ended;
    int have_pspp;
    int64_t newest_pspp;
    int have_last, have_fit_done;
    int64_t last_t, last_fit_done;
    /* the PSPP period rule: the latest matched time decided before a PSPP later than it
     * had arrived (a PSPP at or before it arriving after that would have changed it) */
    int have_early;
    int64_t last_early, period_us, lag_us;
    /* DP: the segment's event times */
    int64_t *dp_t;
    size_t dp_cap;
    /* stats */
    uint64_t n_out;
    double cpu_s;
    double startup_s, startup_cpu_s; /* main() to the first frame read: database, trees */
    float *wbuf;
} state_t;

/* Decoded payloads at file scope, so that an error exit with one decoded is no leak report. */
static frame_fit_t g_fit;
static frame_pspp_t g_pspp, g_hist[LIPREG_MAX_F + 1];

static state_t g; /* file scope: reachable on an error exit (no false leak report) */

static void new_sync(state_t *s)
{
    frame_sync_free(s->sync);
    s->sync = frame_sync_new(s->o.max_wait_ms * 1000);
    /* a PSPP frame waits for one --no-video-ms later; 1 s more covers audio running ahead
     * of the video in the stream */
    unsigned hist = (unsigned)(s->o.no_video_ms / 10 + s->o.audio_lag_ms / 10 + s->o.lr.f + 100);
    if (!s->sync || frame_sync_track(s->sync, FRAME_PSPP, hist))
        cli_die(EXIT_RUNTIME, "out of memory");
}

static void write_mouth(state_t *s, int64_t t, float ca, float cv, float beta, uint32_t source,
                        const float *w)
{
    frame_mouth_t m = {ca, cv, beta, source, s->ne, (float *)w};
    char err[256] = "";
    int rc = frame_mouth_write(s->w, t, &m, err, sizeof err);
    if (rc == FRAME_ESCHEMA)
        cli_die(EXIT_RUNTIME, "internal: cannot encode MOUTH frame: %s", err);
    cli_check_write(s->w, rc, "MOUTH frame");
    s->n_out++;
}

static void check_pspp(const state_t *s, const frame_pspp_t *p, int64_t t)
{
    if (s->db && p->n_classes != s->da)
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld has n_classes = %u, the database '%s' "
                "dim_a = %u: use a database built with the acoustic model dnn-pspp runs "
                "(make avdb rebuilds the default)", (long long)t, p->n_classes, s->dbpath,
                s->da);
}

/* The time whose PSPP an event is matched with: a FIT's t less --audio-lag. */
static int64_t match_time(const state_t *s, const event_t *e)
{
    return e->kind == EV_FIT ? e->t - s->lag_us : e->t;
}

/* --adapt: learn the map from the audio half x (the audio-only search's w) to the FIT's w_exp
 * on this frame when the video is trusted, and return x mapped (s->wad) when audio drives the
 * result (the audio-only modes: every speech frame; the fused mode: c^v below
 * --adapt-apply-cv), else w unchanged. Learning comes after the map is applied (causal). */
static const float *adapt_frame(state_t *s, const event_t *e, const lipreg_frame_t *in,
                                const lipreg_out_t *out, const float *x)
{
    int fit = e->kind == EV_FIT;
    const float *w = out->w;
    int drive = out->c_audio > 0 && out->source == 0 &&
                (s->o.mode != M_FUSED || out->c_visual < s->o.adapt_apply_cv);
    if (drive) {
        lipreg_adapt_apply(s->ad, w, s->wad);
        w = s->wad;
        s->n_adapted++;
    }
    float cv = fit && e->tracked ? e->c_visual : 0.0f;
    if (lipreg_adapt_observe(s->ad, x, fit ? e->w_exp : NULL, out->c_audio, cv, in->delta))
        s->n_learned++;
    return w;
}

/* The greedy search (and the blending baseline) on one event, with --adapt's map. */
static void greedy(state_t *s, const event_t *e, const lipreg_frame_t *in)
{
    char err[512];
    lipreg_out_t out, aout;
    int fit = e->kind == EV_FIT;
    double t0 = avf_cpu_s();
    if (lipreg_push(s->lr, in, &out, err, sizeof err))
        cli_die(EXIT_RUNTIME, "frame at t_us=%lld: %s", (long long)e->t, err);
    const float *w = out.w;
    if (s->ad) {
        const float *x = out.w;
        if (s->lr_audio) {
            if (lipreg_push(s->lr_audio, in, &aout, err, sizeof err))
                cli_die(EXIT_RUNTIME, "frame at t_us=%lld: %s", (long long)e->t, err);
            x = aout.w;
        }
        w = adapt_frame(s, e, in, &out, x);
    }
    if (s->o.mode == M_BLEND) {
        /* Naive blending baseline: the audio-only result with the visual w_exp. */
        float cv = fit && e->tracked ? e->c_visual : 0.0f;
        int neutral = lipreg_blend(out.c_audio, w, cv, fit ? e->w_exp : w, s->ne, s->wbuf);
        s->cpu_s += avf_cpu_s() - t0;
        write_mouth(s, e->t, out.c_audio, cv, 0.0f, neutral ? 1 : 0, s->wbuf);
    } else {
        s->cpu_s += avf_cpu_s() - t0;
        write_mouth(s, e->t, out.c_audio, out.c_visual, out.beta, out.source, w);
    }
}

/* Process one event: the regression (or baseline) and its MOUTH frame. */
static void process(state_t *s, const event_t *e)
{
    int f = s->o.lr.f;
    frame_pspp_t *p = g_hist;
    int np = 0;
    char err[512];
    for (; np <= f; np++) {
        const frame_t *pf = frame_sync_at(s->sync, FRAME_PSPP, match_time(s, e), (unsigned)np);
        if (!pf)
            break;
        if (frame_pspp_decode(pf, &p[np], err, sizeof err))
            cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld: %s", (long long)pf->t_us, err);
    }
    lipreg_frame_t in = {0};
    for (int j = 0; j < np; j++)
        in.a[j] = p[j].posteriors;
    in.silence = np ? p[0].silence : 1.0f;
    int fit = e->kind == EV_FIT;
    in.v = fit ? e->v : NULL;
    in.c_visual = fit && e->tracked ? e->c_visual : 0.0f;
    in.delta = s->have_last ? (int)lrint((double)(e->t - s->last_t) / 10000.0) : 1;
    s->have_last = 1;
    s->last_t = e->t;

    if (s->o.mode == M_VISUAL_ONLY) {
        float ca = np && !(in.silence > s->o.lr.silence_threshold) ? 1.0f : 0.0f;
        if (fit)
            write_mouth(s, e->t, ca, in.c_visual, 0.0f, 0, e->w_exp);
        else
            write_mouth(s, e->t, ca, 0.0f, 0.0f, 1, s->wbuf); /* no video: neutral */
    } else if (s->o.dp) {
        double t0 = avf_cpu_s();
        if (lipreg_dp_push(s->lr, &in, err, sizeof err))
            cli_die(EXIT_RUNTIME, "frame at t_us=%lld: %s", (long long)e->t, err);
        s->cpu_s += avf_cpu_s() - t0;
        size_t n = lipreg_dp_frames(s->lr);
        s->dp_t = cli_grow(s->dp_t, &s->dp_cap, n, sizeof *s->dp_t, "DP frames");
        s->dp_t[n - 1] = e->t;
    } else {
        greedy(s, e, &in);
    }
    for (int j = 0; j < np; j++)
        frame_pspp_release(&p[j]);
}

/* A FIT known within --no-video-ms of t: video is there, t needs no MOUTH of its own. */
static int fit_near(const state_t *s, int64_t t)
{
    int64_t N = s->o.no_video_ms * 1000;
    if (s->have_fit_done && s->last_fit_done >= t - N)
        return 1;
    for (size_t i = 0; i < s->n_ev; i++)
        if (s->ev[i].kind == EV_FIT)
            return s->ev[i].t <= t + N && s->ev[i].t >= t - N;
    return 0;
}

static void pop_event(state_t *s)
{
    free(s->ev[0].v);
    free(s->ev[0].w_exp);
    memmove(s->ev, s->ev + 1, (s->n_ev - 1) * sizeof *s->ev);
    s->n_ev--;
}

/* Process the pending events whose matches are final, in time order (schemas/README.md,
 * "Matching frames by time"). */
static void drain(state_t *s)
{
    int64_t N = s->o.no_video_ms * 1000;
    while (s->n_ev) {
        event_t *e = &s->ev[0];
        if (e->kind == EV_FIT) {
            int64_t tm = match_time(s, e);
            if (!s->ended && !frame_sync_ready(s->sync, FRAME_PSPP, tm)) {
                /* PSPP frames are --pspp-period-ms apart: none later than the newest can be
                 * at or before tm once the newest is within one period of it */
                if (!(s->period_us > 0 && s->have_pspp && s->newest_pspp <= tm &&
                      s->newest_pspp + s->period_us > tm))
                    return;
                if (!s->have_early || tm > s->last_early)
                    s->last_early = tm;
                s->have_early = 1;
            }
            process(s, e);
            s->have_fit_done = 1;
            s->last_fit_done = e->t;
        } else if (!fit_near(s, e->t)) {
            if (!s->ended && !(s->have_pspp && s->newest_pspp >= e->t + N))
                return;
            process(s, e);
        }
        pop_event(s);
    }
}

static void add_event(state_t *s, const event_t *e)
{
    s->ev = cli_grow(s->ev, &s->cap_ev, s->n_ev + 1, sizeof *s->ev, "pending frames");
    size_t i = s->n_ev;
    while (i > 0 && s->ev[i - 1].t > e->t)
        i--;
    memmove(s->ev + i + 1, s->ev + i, (s->n_ev - i) * sizeof *s->ev);
    s->ev[i] = *e;
    s->n_ev++;
}

static void end_segment(state_t *s)
{
    s->ended = 1;
    drain(s);
    if (s->o.dp && s->lr) {
        char err[256];
        double t0 = avf_cpu_s();
        if (lipreg_dp_solve(s->lr, err, sizeof err))
            cli_die(EXIT_RUNTIME, "%s", err);
        s->cpu_s += avf_cpu_s() - t0;
        size_t n = lipreg_dp_frames(s->lr);
        for (size_t t = 0; t < n; t++) {
            lipreg_out_t out;
            lipreg_dp_result(s->lr, t, &out);
            write_mouth(s, s->dp_t[t], out.c_audio, out.c_visual, out.beta, out.source, out.w);
        }
    }
    if (s->lr)
        lipreg_reset(s->lr);
    if (s->lr_audio)
        lipreg_reset(s->lr_audio);
    new_sync(s);
    s->ended = 0;
    s->have_pspp = s->have_last = s->have_fit_done = s->have_early = 0;
}

static void on_fit(state_t *s, const frame_t *f)
{
    frame_fit_t fit;
    char err[512];
    if (frame_fit_decode(f, &g_fit, err, sizeof err))
        cli_die(EXIT_RUNTIME, "FIT frame at t_us=%lld: %s", (long long)f->t_us, err);
    fit = g_fit;
    if (!s->db && !s->ne)
        s->ne = fit.n_exp, s->dv = 3 * fit.n_lip;
    if (fit.n_exp != s->ne)
        cli_die(EXIT_RUNTIME, "FIT frame at t_us=%lld has n_exp = %u, %s n_exp = %u: use a "
                "database built with the face model mlfit uses (make avdb rebuilds the "
                "default)", (long long)f->t_us, fit.n_exp,
                s->db ? "the database has" : "earlier FIT frames have", s->ne);
    if (3 * fit.n_lip != s->dv)
        cli_die(EXIT_RUNTIME, "FIT frame at t_us=%lld has n_lip = %u (dim_v %u), %s dim_v = "
                "%u: use a database built with the face model mlfit uses (make avdb "
                "rebuilds the default)", (long long)f->t_us, fit.n_lip, 3 * fit.n_lip,
                s->db ? "the database has" : "earlier FIT frames have", s->dv);
    for (uint32_t i = 0; i < 3 * fit.n_lip; i++)
        if (!isfinite(fit.lip[i]))
            cli_die(EXIT_RUNTIME, "FIT frame at t_us=%lld: lip vector element %u is not "
                    "finite", (long long)f->t_us, i);
    event_t e = {EV_FIT, f->t_us, fit.tracked, isfinite(fit.c_visual) ? fit.c_visual : 0.0f,
                 malloc(sizeof(float) * (s->dv + 1)), malloc(sizeof(float) * (s->ne + 1))};
    if (!e.v || !e.w_exp)
        cli_die(EXIT_RUNTIME, "out of memory");
    memcpy(e.v, fit.lip, sizeof(float) * s->dv);
    memcpy(e.w_exp, fit.w_exp, sizeof(float) * s->ne);
    frame_fit_release(&g_fit);
    frame_sync_note_event(s->sync, f->t_us);
    add_event(s, &e);
}

static void on_pspp(state_t *s, const frame_t *f)
{
    char err[512];
    if (frame_pspp_decode(f, &g_pspp, err, sizeof err))
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld: %s", (long long)f->t_us, err);
    frame_pspp_t p = g_pspp;
    check_pspp(s, &p, f->t_us);
    for (uint32_t i = 0; i < p.n_classes; i++)
        if (!isfinite(p.posteriors[i]))
            cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld: posterior %u is not finite",
                    (long long)f->t_us, i);
    frame_pspp_release(&g_pspp);
    if (s->have_early && f->t_us <= s->last_early)
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld came after the match of a FIT at "
                "t_us=%lld was made with the PSPP at t_us=%lld, less than --pspp-period-ms "
                "%g before it: PSPP frames closer than that period need --pspp-period-ms 0",
                (long long)f->t_us, (long long)(s->last_early + s->lag_us),
                (long long)s->newest_pspp, s->o.pspp_period_ms);
    if (frame_sync_push(s->sync, f) == FRAME_ESCHEMA)
        cli_die(EXIT_RUNTIME, "PSPP frame at t_us=%lld is older than the one before it "
                "(t_us=%lld): frames of one type must be in time order", (long long)f->t_us,
                (long long)s->newest_pspp);
    s->have_pspp = 1;
    s->newest_pspp = f->t_us;
    event_t e = {EV_PSPP, f->t_us, 0, 0, NULL, NULL};
    add_event(s, &e);
}

/* --adapt: the map and, in the fused mode, the audio-only search whose output it learns from
 * (same options, audio only). */
static void open_adapt(state_t *s, const float *v0)
{
    char err[512];
    s->ad = lipreg_adapt_new(s->ne, &s->o.ad, err, sizeof err);
    s->wad = calloc(s->ne + 1, sizeof(float));
    if (!s->ad || !s->wad)
        cli_die(EXIT_RUNTIME, "--adapt: %s", s->ad ? "out of memory" : err);
    if (s->o.mode == M_FUSED) {
        lipreg_opts_t ao = s->o.lr;
        ao.mode = LIPREG_AUDIO_ONLY;
        s->lr_audio = lipreg_new(s->db, v0, &ao, err, sizeof err);
        if (!s->lr_audio)
            cli_die(EXIT_RUNTIME, "%s (database '%s')", err, s->dbpath);
    }
}

int main(int argc, char **argv)
{
    double t_start = avf_wall_s(), cpu_start = avf_cpu_s();
    cli_init("lipregress");
    state_t *s = &g;
    s->o = parse_cmdline(argc, argv);
    const options *o = &s->o;
    char err[1024];
    ml_model_t *model = NULL;
    float *v0 = NULL;
    if (o->mode != M_VISUAL_ONLY) {
        const char *mpath = o->model ? o->model : cli_root_path("data/face.model");
        if (o->random_n) {
            if (ml_load(mpath, &model, err, sizeof err))
                cli_die(EXIT_RUNTIME, "%s (pass the face model with -m)", err);
            s->db = random_db(o->random_n, o->random_da, model);
            s->dbpath = "--random-db";
        } else {
            s->db = open_db(o, &s->dbpath);
            if (ml_load(mpath, &model, err, sizeof err))
                cli_die(EXIT_RUNTIME, "%s (pass the face model with -m: it gives the neutral "
                        "lip vector v(0))", err);
        }
        v0 = neutral_lips(model, mpath, s->db, s->dbpath);
        ml_free(model);
        s->da = avdb_dim_a(s->db), s->dv = avdb_dim_v(s->db), s->ne = avdb_n_exp(s->db);
        s->lr = lipreg_new(s->db, v0, &o->lr, err, sizeof err);
        if (!s->lr)
            cli_die(EXIT_RUNTIME, "%s (database '%s')", err, s->dbpath);
        if (o->adapt)
            open_adapt(s, v0);
    }
    s->wbuf = calloc(s->ne + 4096, sizeof(float));
    if (!s->wbuf)
        cli_die(EXIT_RUNTIME, "out of memory");
    s->period_us = llround(o->pspp_period_ms * 1000);
    s->lag_us = llround(o->audio_lag_ms * 1000);
    new_sync(s);
    s->startup_s = avf_wall_s() - t_start, s->startup_cpu_s = avf_cpu_s() - cpu_start;

    frame_reader_t *r = cli_reader_open(0, "stdin");
    s->w = cli_writer_open(1);
    frame_t f;
    frame_init(&f);
    while (cli_read(r, &f)) {
        if (f.type == FRAME_END) {
            end_segment(s);
        } else {
            if (f.type == FRAME_FIT)
                on_fit(s, &f);
            else if (f.type == FRAME_PSPP)
                on_pspp(s, &f);
        }
        cli_check_write(s->w, frame_write_frame(s->w, &f), "frame");
        drain(s);
        cli_flush(s->w);
    }
    end_segment(s);
    cli_close_writer(s->w);
    if (o->stats) {
        uint64_t ne = s->lr ? lipreg_energy_frames(s->lr) : 0;
        fprintf(stderr, "lipregress: %llu frames, %.4f ms per frame (regression CPU), AvE %.4f "
                "(%s, N = %llu)\n", (unsigned long long)s->n_out,
                s->n_out ? 1e3 * s->cpu_s / (double)s->n_out : 0.0,
                ne ? lipreg_energy(s->lr) / (double)ne : 0.0, o->dp ? "dp" : "greedy",
                (unsigned long long)(s->db ? avdb_n_frames(s->db) : 0));
        /* issue 9: what start-up cost, and whether --v-z-weight's tree came with the database
         * (avdb-build --merge stores the one for --v-z-weight 0) or was built here */
        const avdb_vindex_t *vx = s->lr ? lipreg_vindex(s->lr) : NULL;
        char vt[160] = "";
        if (vx)
            snprintf(vt, sizeof vt, "; v-tree (z weight %g): %s, %.0f ms CPU",
                     (double)o->lr.v_z_weight,
                     avdb_vindex_stored(vx)     ? "loaded from the database"
                     : avdb_vindex_has_tree(vx) ? "built at start-up"
                                                : "none (exact scan)",
                     1e3 * avdb_vindex_setup_s(vx));
        fprintf(stderr, "lipregress: start-up %.2f s (%.2f s CPU)%s\n", s->startup_s,
                s->startup_cpu_s, vt);
        double S, O;
        uint64_t nv;
        float fv;
        if (s->lr && lipreg_v_trust(s->lr, &S, &O, &nv, &fv) == 0)
            fprintf(stderr, "lipregress: --v-trust S %.4g O %.4g over %llu frames, beta x %.3f\n",
                    S, O, (unsigned long long)nv, (double)fv);
        if (s->ad)
            fprintf(stderr, "lipregress: --adapt learned on %llu frames, applied on %llu\n",
                    (unsigned long long)s->n_learned, (unsigned long long)s->n_adapted);
    }
    frame_free(&f);
    cli_reader_close(r);
    lipreg_free(s->lr);
    lipreg_free(s->lr_audio);
    lipreg_adapt_free(s->ad);
    free(s->wad);
    avdb_free(s->db);
    frame_sync_free(s->sync);
    free(v0);
    free(s->wbuf);
    free(s->ev);
    free(s->dp_t);
    return EXIT_OK;
}
