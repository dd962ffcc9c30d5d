/* mlshape: face model weights -> OBJ meshes, to inspect models and fits in any 3D tool. */
#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "common/cli.h"
#include "common/opts.h"
#include "frame_schema.h"
#include "mesh/mesh.h"
#include "model/model.h"
#include "util/quat.h"

typedef struct {
    const char *model, *out, *out_dir, *w_id, *exp, *w_exp, *regions;
    long id_seed; /* -1 = none */
    double id_sigma;
    int pose, no_uv, list;
} options;


#define OPT(...) CLI_OPT(options, __VA_ARGS__)
static const cli_opt_t opt_table[] = {
    OPT("-m, --model", "FILE", CLI_STR, model, 0, 0,
        "face model (default $AVFACE_ROOT/data/face.model)"),
    OPT("--id-seed", "N", CLI_LONG, id_seed, 0, 2147483647.0,
        "identity weights drawn from N(0, sigma^2), seed N (deterministic)"),
    OPT("--id-sigma", "S", CLI_DOUBLE, id_sigma, 0, 10,
        "standard deviation for --id-seed (default 1)"),
    OPT("--w-id", "a,b,...", CLI_STR, w_id, 0, 0, "identity weights, the first ones (the rest 0)"),
    OPT("--exp", "NAME=V,...", CLI_STR, exp, 0, 0,
        "expression weights by name, e.g. jawOpen=0.8,mouthSmile_L=0.3"),
    OPT("--w-exp", "a,b,...", CLI_STR, w_exp, 0, 0, "expression weights by position (the rest 0)"),
    OPT("--region", "NAME,...", CLI_STR, regions, 0, 0,
        "write only triangles whose vertices all lie in these regions\n"
        "(e.g. face,mouth; --list shows the names)"),
    OPT("--no-uv", NULL, CLI_FLAG, no_uv, 0, 0, "leave out texture coordinates"),
    OPT("-o, --output", "FILE", CLI_STR, out, 0, 0,
        "OBJ to write ('.gz' compresses, '-' is stdout)"),
    OPT("--out-dir", "DIR", CLI_STR, out_dir, 0, 0,
        "frame mode: read frames on stdin, write DIR/frame_NNNNNN.obj for\n"
        "the N-th FIT or FACE frame (other frames are skipped). FIT frames\n"
        "give w_id and w_exp, FACE frames w_exp (identity from the options);\n"
        "--w-id / --id-seed override a FIT frame's w_id"),
    OPT("--pose", NULL, CLI_FLAG, pose, 0, 0,
        "frame mode: apply the frame's head pose (camera coordinates)"),
    OPT("--list", NULL, CLI_FLAG, list, 0, 0,
        "print the model's dimensions, expression and region names, exit"),
};
static const cli_cmd_t cmdline = {
    "mlshape: face model identity and expression weights -> OBJ meshes.\n"
    "Usage: mlshape [options] -o FILE.obj            one mesh from the weights given\n"
    "       mlshape [options] --out-dir DIR < FRAMES  one mesh per FIT or FACE frame\n",
    opt_table, CLI_NOPTS(opt_table), 23,
    "Units: centimetres, +y up, +z towards the viewer (the model's frame, or the camera's with\n"
    "--pose).\n"};

static options parse_cmdline(int argc, char **argv)
{
    options o = {0};
    o.id_seed = -1;
    o.id_sigma = 1.0;
    int pos[1];
    if (cli_opts_parse(&cmdline, argc, argv, &o, pos, 1))
        cli_usage_error("unknown option '%s'", argv[pos[0]]);
    if (o.w_id && o.id_seed >= 0)
        cli_usage_error("give --w-id or --id-seed, not both");
    if (!o.list && !o.out == !o.out_dir)
        cli_usage_error("give exactly one of -o FILE (weights from options) or --out-dir DIR "
                        "(frames on stdin)");
    if (o.pose && !o.out_dir)
        cli_usage_error("--pose needs frames (--out-dir DIR)");
    return o;
}


/* "name=v,name=v" into w by expression name. */
static void parse_named(const ml_model_t *m, const char *s, float *w)
{
    char *copy = strdup(s);
    if (!copy)
        cli_die(EXIT_RUNTIME, "out of memory");
    for (char *tok = strtok(copy, ","); tok; tok = strtok(NULL, ",")) {
        char *eq = strchr(tok, '=');
        if (!eq)
            cli_usage_error("--exp wants NAME=VALUE pairs, got '%s'", tok);
        *eq = 0;
        int j = ml_expr_index(m, tok);
        if (j < 0)
            cli_usage_error("--exp: no expression '%s' in the model (see mlshape --list)", tok);
        char *end;
        errno = 0;
        double v = strtod(eq + 1, &end);
        if (end == eq + 1 || *end || errno || !isfinite(v))
            cli_usage_error("--exp %s= wants a number, got '%s'", tok, eq + 1);
        w[j] = (float)v;
    }
    free(copy);
}

/* Deterministic N(0,1) draws: splitmix64 and Box-Muller, so a seed names one identity on
 * every machine. */
static uint64_t splitmix(uint64_t *s)
{
    uint64_t z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

static void draw_identity(long seed, double sigma, float *w, uint32_t n)
{
    uint64_t s = (uint64_t)seed * 0x2545f4914f6cdd1dull + 1;
    for (uint32_t i = 0; i < n; i += 2) {
        double u1 = ((splitmix(&s) >> 11) + 1.0) / 9007199254740993.0;
        double u2 = (splitmix(&s) >> 11) / 9007199254740992.0;
        double r = sqrt(-2.0 * log(u1));
        w[i] = (float)(sigma * r * cos(2 * M_PI * u2));
        if (i + 1 < n)
            w[i + 1] = (float)(sigma * r * sin(2 * M_PI * u2));
    }
}

static const char *default_model_path(void)
{
    static char p[4096];
    const char *root = getenv("AVFACE_ROOT");
    if (root && *root) {
        snprintf(p, sizeof p, "%s/data/face.model", root);
        return p;
    }
    return "data/face.model";
}

/* Triangles kept by --region (all, when no regions are named). */
typedef struct {
    uint32_t n;
    uint32_t *v, *vt; /* vt NULL without UVs */
} tris_t;

static tris_t select_triangles(const ml_model_t *m, const char *regions, int no_uv)
{
    tris_t t = {0};
    uint32_t nt;
    const uint32_t *tv = ml_triangles(m, &nt), *tt = no_uv ? NULL : ml_tri_uvs(m);
    uint32_t want = 0;
    if (regions) {
        char *copy = strdup(regions);
        if (!copy)
            cli_die(EXIT_RUNTIME, "out of memory");
        for (char *tok = strtok(copy, ","); tok; tok = strtok(NULL, ",")) {
            int r = ml_region_index(m, tok);
            if (r < 0)
                cli_usage_error("--region: no region '%s' in the model (see mlshape --list)", tok);
            want |= 1u << r;
        }
        free(copy);
    }
    t.v = malloc((3 * (size_t)nt + 1) * sizeof *t.v);
    t.vt = tt ? malloc((3 * (size_t)nt + 1) * sizeof *t.vt) : NULL;
    if (!t.v || (tt && !t.vt))
        cli_die(EXIT_RUNTIME, "out of memory");
    const uint32_t *mask = ml_region_masks(m);
    for (uint32_t i = 0; i < nt; i++) {
        const uint32_t *a = tv + 3 * i;
        if (want && (!(mask[a[0]] & want) || !(mask[a[1]] & want) || !(mask[a[2]] & want)))
            continue;
        memcpy(t.v + 3 * t.n, a, 3 * sizeof *a);
        if (t.vt)
            memcpy(t.vt + 3 * t.n, tt + 3 * i, 3 * sizeof *tt);
        t.n++;
    }
    return t;
}

static void write_mesh(const ml_model_t *m, const tris_t *t, const float *verts,
                       const char *path, const char *comment)
{
    uint32_t nuv;
    const float *uv = ml_uvs(m, &nuv);
    char err[512];
    if (mesh_write_obj(path, verts, ml_n_vertices(m), t->vt ? uv : NULL, nuv, t->v, t->vt, t->n,
                       comment, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
}

/* p_cam = R(q) p + T for every vertex; q = (w, x, y, z), normalised by quat_to_matrix. */
static void apply_pose(float *v, uint32_t n, const float q_in[4], const float tr[3])
{
    double R[9];
    quat_to_matrix(q_in, R);
    for (uint32_t i = 0; i < n; i++) {
        double p[3] = {v[3 * i], v[3 * i + 1], v[3 * i + 2]};
        for (int r = 0; r < 3; r++)
            v[3 * i + r] = (float)(R[3 * r] * p[0] + R[3 * r + 1] * p[1] + R[3 * r + 2] * p[2] +
                                   tr[r]);
    }
}

static void list_model(const ml_model_t *m)
{
    uint32_t nt, nuv, nl, nmo, nr, ncr, ncl;
    ml_triangles(m, &nt);
    ml_uvs(m, &nuv);
    ml_landmarks(m, &nl);
    ml_mouth_vertices(m, &nmo);
    ml_rigid_vertices(m, &nr);
    ml_contour(m, &ncr, &ncl);
    printf("kind %s\nunits %s\nvertices %u\ntriangles %u\nuvs %u\nid %u\nexp %u\n"
           "landmarks %u\ncontour %u+%u\nmouth_vertices %u\nrigid_vertices %u\n",
           ml_kind(m) == ML_KIND_ADDITIVE ? "additive" : "tucker", ml_units(m),
           ml_n_vertices(m), nt, nuv, ml_n_id(m), ml_n_exp(m), nl, ncr, ncl, nmo, nr);
    for (uint32_t j = 0; j < ml_n_exp(m); j++)
        printf("exp %u %s\n", j, ml_expr_name(m, j));
    const uint32_t *lm = ml_landmarks(m, &nl), *mo = ml_mouth_vertices(m, &nmo);
    printf("landmark_vertices");
    for (uint32_t i = 0; i < nl; i++)
        printf(" %u", lm[i]);
    printf("\nmouth_vertex_list");
    for (uint32_t i = 0; i < nmo; i++)
        printf(" %u", mo[i]);
    printf("\n");
    const uint32_t *mask = ml_region_masks(m);
    for (uint32_t r = 0; r < ml_n_regions(m); r++) {
        uint32_t c = 0;
        for (uint32_t v = 0; v < ml_n_vertices(m); v++)
            c += (mask[v] >> r) & 1u;
        printf("region %u %s %u\n", r, ml_region_name(m, r), c);
    }
}

int main(int argc, char **argv)
{
    cli_init("mlshape");
    options o = parse_cmdline(argc, argv);
    const char *mpath = o.model ? o.model : default_model_path();
    ml_model_t *m;
    char err[512];
    if (ml_load(mpath, &m, err, sizeof err))
        cli_die(EXIT_RUNTIME, "%s", err);
    if (o.list) {
        list_model(m);
        ml_free(m);
        return EXIT_OK;
    }
    uint32_t NI = ml_n_id(m), NE = ml_n_exp(m), V = ml_n_vertices(m);
    float *wid = calloc(NI + 1, sizeof *wid), *wexp = calloc(NE + 1, sizeof *wexp);
    float *verts = malloc(3 * (size_t)V * sizeof *verts);
    if (!wid || !wexp || !verts)
        cli_die(EXIT_RUNTIME, "out of memory");
    int id_given = o.w_id || o.id_seed >= 0;
    if (o.w_id)
        cli_parse_float_list("--w-id", o.w_id, wid, NI, -1e30, 1e30);
    if (o.id_seed >= 0)
        draw_identity(o.id_seed, o.id_sigma, wid, NI);
    if (o.w_exp)
        cli_parse_float_list("--w-exp", o.w_exp, wexp, NE, -1e30, 1e30);
    if (o.exp)
        parse_named(m, o.exp, wexp);
    tris_t t = select_triangles(m, o.regions, o.no_uv);

    if (o.out) {
        if (ml_eval(m, wid, wexp, verts))
            cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
        char comment[4200];
        snprintf(comment, sizeof comment, "mlshape: %s, units cm", mpath);
        write_mesh(m, &t, verts, o.out, comment);
    } else {
        if (mkdir(o.out_dir, 0755) && errno != EEXIST)
            cli_die(EXIT_RUNTIME, "cannot create directory '%s': %m", o.out_dir);
        frame_reader_t *r = cli_reader_open(0, "stdin");
        frame_t f;
        frame_init(&f);
        unsigned long long n = 0;
        float *fwid = calloc(NI + 1, sizeof *fwid);
        if (!fwid)
            cli_die(EXIT_RUNTIME, "out of memory");
        while (cli_read(r, &f)) {
            const float *w_exp_f, *w_id_f = wid, *rot, *tr;
            uint32_t n_exp;
            frame_fit_t fit;
            frame_face_t face;
            int is_fit = f.type == FRAME_FIT;
            if (is_fit) {
                CLI_DECODE(fit, &f, &fit, "stdin");
                if (!id_given) {
                    if (fit.n_id > NI)
                        cli_die(EXIT_RUNTIME, "FIT frame %llu has %u identity weights, the model "
                                "%u: a different model?", n, fit.n_id, NI);
                    memset(fwid, 0, NI * sizeof *fwid);
                    memcpy(fwid, fit.w_id, fit.n_id * sizeof *fwid);
                    w_id_f = fwid;
                }
                w_exp_f = fit.w_exp;
                n_exp = fit.n_exp;
                rot = fit.rotation;
                tr = fit.translation;
            } else if (f.type == FRAME_FACE) {
                CLI_DECODE(face, &f, &face, "stdin");
                w_exp_f = face.w_exp;
                n_exp = face.n_exp;
                rot = face.rotation;
                tr = face.translation;
            } else {
                continue;
            }
            if (n_exp != NE)
                cli_die(EXIT_RUNTIME, "%s frame %llu has %u expression weights, the model %u: "
                        "a different model? (pass it with -m)", is_fit ? "FIT" : "FACE", n,
                        n_exp, NE);
            if (ml_eval(m, w_id_f, w_exp_f, verts))
                cli_die(EXIT_RUNTIME, "out of memory evaluating the model");
            if (o.pose)
                apply_pose(verts, V, rot, tr);
            char path[4200], comment[128];
            snprintf(path, sizeof path, "%s/frame_%06llu.obj", o.out_dir, n);
            snprintf(comment, sizeof comment, "mlshape: %s frame %llu, t_us %lld, units cm",
                     is_fit ? "FIT" : "FACE", n, (long long)f.t_us);
            write_mesh(m, &t, verts, path, comment);
            if (is_fit)
                frame_fit_release(&fit);
            else
                frame_face_release(&face);
            n++;
        }
        frame_free(&f);
        cli_reader_close(r);
        free(fwid);
        fprintf(stderr, "mlshape: wrote %llu meshes to '%s'\n", n, o.out_dir);
    }
    free(t.v);
    free(t.vt);
    free(wid);
    free(wexp);
    free(verts);
    ml_free(m);
    return EXIT_OK;
}
