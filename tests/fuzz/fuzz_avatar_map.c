/* libFuzzer target: the avatar rig map (lib/avatar avatar_map_load: vmc-send --map FILE and
 * face2csv --map FILE; "source target" or "source -" lines) on arbitrary bytes, through its
 * stream entry point (fmemopen: no file per execution), applied to the map of the 53
 * expression names of data/face.model, as ARKit names (the programs' default) for inputs of
 * even size and as the model's names (--model-names) for odd ones. Whatever is accepted must
 * keep its promises: at most one target per source, target names non-empty, at most
 * AVATAR_NAME_MAX bytes, distinct, each the target of at least one source and numbered in order
 * of its first source; avatar_map_apply gives the mean of each target's sources (weights in
 * [0, 1] in, in [0, 1] out). A refusal is one line naming the file and leaves the map as it
 * was. Bounded work: one pass over the bytes, 53 names. */
// fuzz-link: lib/avatar/avatar.c
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avatar/avatar.h"
#include "fuzz_exp_names.h"


/* The map's targets and each source's target, to compare before and after a refusal. */
typedef struct {
    uint32_t n;
    char name[N_EXP][AVATAR_NAME_MAX + 1];
    int of[N_EXP];
} snapshot_t;

static void take(const avatar_map_t *m, snapshot_t *s)
{
    memset(s, 0, sizeof *s);
    s->n = avatar_map_n_targets(m);
    if (s->n > N_EXP)
        abort();
    for (uint32_t k = 0; k < s->n; k++)
        snprintf(s->name[k], sizeof s->name[k], "%s", avatar_map_target(m, k));
    for (uint32_t i = 0; i < N_EXP; i++)
        s->of[i] = avatar_map_target_of(m, i);
}

static int by_name(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* Every promise of an accepted (or untouched) map. Linear but for one sort of the names (the
 * checks are most of an execution's work). */
static void check_map(const avatar_map_t *m)
{
    uint32_t n = avatar_map_n_targets(m), count[N_EXP] = {0};
    if (n > N_EXP || avatar_map_target(m, n) || avatar_map_target_of(m, N_EXP) != -1)
        abort();
    const char *names[N_EXP];
    for (uint32_t k = 0; k < n; k++) {
        const char *t = names[k] = avatar_map_target(m, k);
        size_t len = t ? strnlen(t, AVATAR_NAME_MAX + 1) : 0;
        if (!len || len > AVATAR_NAME_MAX)
            abort();
    }
    qsort(names, n, sizeof *names, by_name);
    for (uint32_t k = 1; k < n; k++)
        if (!strcmp(names[k - 1], names[k]))
            abort(); /* distinct */
    float w[N_EXP], out[N_EXP + 1];
    double sum[N_EXP] = {0};
    int next = 0; /* targets numbered in order of their first source */
    for (uint32_t i = 0; i < N_EXP; i++) {
        int k = avatar_map_target_of(m, i);
        w[i] = (float)((i * 37u) % 101u) / 100.0f;
        if (k < -1 || k >= (int)n || k > next)
            abort();
        if (k == next)
            next++;
        if (k >= 0)
            count[k]++, sum[k] += w[i];
    }
    if (next != (int)n)
        abort();
    out[n] = -7; /* apply writes n values, no more */
    avatar_map_apply(m, w, out);
    if (out[n] != -7)
        abort();
    for (uint32_t k = 0; k < n; k++)
        if (!count[k] || !(out[k] >= 0 && out[k] <= 1) || fabs(out[k] - sum[k] / count[k]) > 1e-5)
            abort();
}

/* The fresh maps' snapshots, ARKit names [1] and the model's [0]: taken once. */
static snapshot_t fresh[2];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc, (void)argv;
    for (int arkit = 0; arkit < 2; arkit++) {
        char err[512];
        avatar_map_t *m = avatar_map_new(fuzz_exp_names, N_EXP, arkit, err, sizeof err);
        if (!m)
            abort();
        check_map(m);
        take(m, &fresh[arkit]);
        avatar_map_free(m);
    }
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char err[512] = "";
    int arkit = !(size & 1);
    avatar_map_t *m = avatar_map_new(fuzz_exp_names, N_EXP, arkit, err, sizeof err);
    if (!m)
        abort();
    FILE *fp = fmemopen((void *)data, size, "r");
    if (!fp) {
        avatar_map_free(m);
        return 0;
    }
    static snapshot_t after;
    int rc = avatar_map_load_fp(m, fp, "FUZZ", err, sizeof err);
    fclose(fp);
    if (rc) {
        if ((rc != AVATAR_EFORMAT && rc != AVATAR_EIO && rc != AVATAR_ENOMEM) || !err[0] ||
            strchr(err, '\n') || (!strstr(err, "FUZZ") && !strstr(err, "out of memory")))
            abort();
        take(m, &after);
        if (memcmp(&fresh[arkit], &after, sizeof after))
            abort(); /* a refusal leaves the map as it was */
    }
    check_map(m);
    avatar_map_free(m);
    return 0;
}
