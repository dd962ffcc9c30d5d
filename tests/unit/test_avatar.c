/* lib/avatar: the ARKit name rule by hand; the face model's 53 expressions against ARKit's
 * 52 (which map to what, what has no counterpart); averaging of shapes sharing a target; map
 * files (renames, leaving out, every error with its file:line); the head-pose conversion to
 * Unity's convention checked by its effect on directions (an independent quaternion-to-
 * matrix formula); and the VMC sender against a UDP socket on 127.0.0.1 whose datagrams are
 * parsed here by hand from the OSC 1.0 layout (not by liblo). */
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "avatar/avatar.h"
#include "check.h"
#include "model/model.h"

static ml_model_t *model; /* data/face.model, or NULL (cases that need it skip) */

static void test_arkit_name_rule(void)
{
    char out[64];
    CHECK(avatar_arkit_name("eyeBlink_L", out, sizeof out) == 0 && !strcmp(out, "eyeBlinkLeft"));
    CHECK(avatar_arkit_name("mouthSmile_R", out, sizeof out) == 0 &&
          !strcmp(out, "mouthSmileRight"));
    CHECK(avatar_arkit_name("jawOpen", out, sizeof out) == 0 && !strcmp(out, "jawOpen"));
    CHECK(avatar_arkit_name("browInnerUp_L", out, sizeof out) == 0 && !strcmp(out, "browInnerUp"));
    CHECK(avatar_arkit_name("cheekPuff_R", out, sizeof out) == 0 && !strcmp(out, "cheekPuff"));
    CHECK(avatar_arkit_name("cheekSquint_R", out, sizeof out) == 0 &&
          !strcmp(out, "cheekSquintRight"));
    CHECK(avatar_arkit_name("foo_X", out, sizeof out) == 0 && !strcmp(out, "foo_X"));
    CHECK(avatar_arkit_name("_L", out, sizeof out) == 0 && !strcmp(out, "_L"));
    CHECK(avatar_arkit_name("eyeBlink_L", out, 12) == AVATAR_EARG); /* "eyeBlinkLeft" needs 13 */
    CHECK(avatar_arkit_name("eyeBlink_L", out, 13) == 0);
    CHECK(avatar_arkit_name("", out, sizeof out) == AVATAR_EARG);
}

static void test_arkit_table(void)
{
    uint32_t n;
    const char *const *a = avatar_arkit_names(&n);
    CHECK(n == 52);
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = i + 1; j < n; j++)
            CHECK(strcmp(a[i], a[j]));
    /* spot checks of Apple's spelling */
    int seen = 0;
    for (uint32_t i = 0; i < n; i++)
        seen += !strcmp(a[i], "mouthLowerDownRight") + !strcmp(a[i], "tongueOut") +
                !strcmp(a[i], "cheekPuff") + !strcmp(a[i], "browInnerUp");
    CHECK(seen == 4);
}

static int arkit_index(const char *name)
{
    uint32_t n;
    const char *const *a = avatar_arkit_names(&n);
    for (uint32_t i = 0; i < n; i++)
        if (!strcmp(a[i], name))
            return (int)i;
    return -1;
}

static avatar_map_t *model_map(int arkit)
{
    uint32_t ne = ml_n_exp(model);
    const char *names[64];
    for (uint32_t i = 0; i < ne && i < 64; i++)
        names[i] = ml_expr_name(model, i);
    char err[256];
    return avatar_map_new(names, ne, arkit, err, sizeof err);
}

/* The model's 53 against ARKit's 52: 49 one to one, browInnerUp and cheekPuff from two
 * halves each, tongueOut from nothing. */
static void test_model_against_arkit(void)
{
    if (!model)
        SKIP("no data/face.model");
    CHECK(ml_n_exp(model) == 53);
    avatar_map_t *m = model_map(1);
    CHECK(m);
    CHECK(avatar_map_n_targets(m) == 51);
    int from[52] = {0};
    for (uint32_t i = 0; i < 53; i++) {
        int t = avatar_map_target_of(m, i);
        CHECK(t >= 0);
        int a = arkit_index(avatar_map_target(m, (uint32_t)t));
        if (a < 0)
            printf("  %s -> %s is not an ARKit name\n", ml_expr_name(model, i),
                   avatar_map_target(m, (uint32_t)t));
        CHECK(a >= 0);
        from[a]++;
    }
    for (int a = 0; a < 52; a++) {
        const char *name = avatar_arkit_names(NULL)[a];
        int want = !strcmp(name, "tongueOut") ? 0
                   : (!strcmp(name, "browInnerUp") || !strcmp(name, "cheekPuff")) ? 2 : 1;
        if (from[a] != want)
            printf("  ARKit %s has %d model shapes, want %d\n", name, from[a], want);
        CHECK(from[a] == want);
    }
    int i = ml_expr_index(model, "eyeBlink_L");
    CHECK(i >= 0 && !strcmp(avatar_map_target(m, (uint32_t)avatar_map_target_of(m, (uint32_t)i)),
                            "eyeBlinkLeft"));
    i = ml_expr_index(model, "mouthSmile_R");
    CHECK(i >= 0 && !strcmp(avatar_map_target(m, (uint32_t)avatar_map_target_of(m, (uint32_t)i)),
                            "mouthSmileRight"));
    avatar_map_free(m);
    /* --model-names: the 53 as they are */
    m = model_map(0);
    CHECK(m && avatar_map_n_targets(m) == 53);
    CHECK(!strcmp(avatar_map_target(m, 10), ml_expr_name(model, 10)));
    avatar_map_free(m);
}

static const char *const toy[5] = {"jawOpen", "browInnerUp_L", "browInnerUp_R", "eyeBlink_L",
                                   "mouthClose"};

static void test_apply_averages_shared_targets(void)
{
    char err[256];
    avatar_map_t *m = avatar_map_new(toy, 5, 1, err, sizeof err);
    CHECK(m && avatar_map_n_targets(m) == 4);
    CHECK(!strcmp(avatar_map_target(m, 0), "jawOpen"));
    CHECK(!strcmp(avatar_map_target(m, 1), "browInnerUp"));
    CHECK(!strcmp(avatar_map_target(m, 2), "eyeBlinkLeft"));
    CHECK(!strcmp(avatar_map_target(m, 3), "mouthClose"));
    CHECK(avatar_map_target(m, 4) == NULL && avatar_map_target_of(m, 5) == -1);
    const float w[5] = {0.5f, 0.2f, 0.6f, 0.9f, 0.1f};
    float out[4];
    avatar_map_apply(m, w, out);
    CHECK_NEAR(out[0], 0.5, 1e-7);
    CHECK_NEAR(out[1], 0.4, 1e-7);
    CHECK_NEAR(out[2], 0.9, 1e-7);
    CHECK_NEAR(out[3], 0.1, 1e-7);
    avatar_map_free(m);
}

static char tmpdir[] = "/tmp/test_avatar.XXXXXX";

static const char *write_file(const char *name, const char *text)
{
    static char path[256];
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        return NULL;
    fputs(text, f);
    fclose(f);
    return path;
}

static void test_map_file(void)
{
    char err[512];
    avatar_map_t *m = avatar_map_new(toy, 5, 1, err, sizeof err);
    CHECK(m);
    const char *p = write_file("ok.map", "# VRM 0.x presets\n\n"
                                         "jawOpen A   # mouth open\n"
                                         "  mouthClose\t-\n"
                                         "eyeBlink_L Blink_L\n"
                                         "browInnerUp_R A\n");
    CHECK(p && avatar_map_load(m, p, err, sizeof err) == 0);
    /* jawOpen and browInnerUp_R share A; browInnerUp_L keeps its default; mouthClose out */
    CHECK(avatar_map_n_targets(m) == 3);
    CHECK(!strcmp(avatar_map_target(m, 0), "A"));
    CHECK(!strcmp(avatar_map_target(m, 1), "browInnerUp"));
    CHECK(!strcmp(avatar_map_target(m, 2), "Blink_L"));
    CHECK(avatar_map_target_of(m, 4) == -1 && avatar_map_target_of(m, 2) == 0);
    const float w[5] = {0.5f, 0.2f, 0.1f, 0.9f, 0.7f};
    float out[3];
    avatar_map_apply(m, w, out);
    CHECK_NEAR(out[0], 0.3, 1e-7); /* mean of jawOpen 0.5 and browInnerUp_R 0.1 */
    CHECK_NEAR(out[1], 0.2, 1e-7);
    CHECK_NEAR(out[2], 0.9, 1e-7);
    /* from a stream: the same reader (the fuzz target's way in) */
    static const char more[] = "eyeBlink_L -\n";
    FILE *fp = fmemopen((void *)more, sizeof more - 1, "r");
    CHECK(fp);
    int rc = avatar_map_load_fp(m, fp, "MEM", err, sizeof err);
    fclose(fp);
    CHECK(rc == 0 && avatar_map_n_targets(m) == 2 && avatar_map_target_of(m, 3) == -1);
    avatar_map_free(m);
}

/* Each bad line: the error names file:line and what, and the map is left as it was. */
static void test_map_file_errors(void)
{
    static const struct {
        const char *text, *want;
    } bad[] = {
        {"jawOpen A\nnoseWrinkle B\n", ":2: 'noseWrinkle' is not one of the model's 5"},
        {"# x\njawOpen\n", ":2: 'jawOpen' has no target"},
        {"jawOpen A B\n", ":1: more than two fields"},
        {"jawOpen A\n\njawOpen B\n", ":3: 'jawOpen' is mapped twice (line 1 too)"},
        {"jawOpen AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA\n",
         ":1: target name longer than 63"},
    };
    char err[512];
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        avatar_map_t *m = avatar_map_new(toy, 5, 1, err, sizeof err);
        CHECK(m);
        const char *p = write_file("bad.map", bad[k].text);
        CHECK(p);
        err[0] = 0;
        int rc = avatar_map_load(m, p, err, sizeof err);
        if (rc != AVATAR_EFORMAT || !strstr(err, bad[k].want) || strncmp(err, p, strlen(p)))
            printf("  case %zu: rc %d, err '%s', want '%s%s'\n", k, rc, err, p, bad[k].want);
        CHECK(rc == AVATAR_EFORMAT && strstr(err, bad[k].want) && !strncmp(err, p, strlen(p)));
        CHECK(avatar_map_n_targets(m) == 4 && !strcmp(avatar_map_target(m, 0), "jawOpen") &&
              avatar_map_target_of(m, 4) == 3);
        avatar_map_free(m);
    }
    avatar_map_t *m = avatar_map_new(toy, 5, 1, err, sizeof err);
    CHECK(avatar_map_load(m, "/nonexistent/x.map", err, sizeof err) == AVATAR_EIO);
    CHECK(strstr(err, "/nonexistent/x.map"));
    avatar_map_free(m);
}

/* Rotation matrix of unit quaternion (w, x, y, z), the textbook formula (Unity uses the same
 * one in its left-handed frame). */
static void quat_matrix(double w, double x, double y, double z, double R[3][3])
{
    R[0][0] = 1 - 2 * (y * y + z * z), R[0][1] = 2 * (x * y - w * z), R[0][2] = 2 * (x * z + w * y);
    R[1][0] = 2 * (x * y + w * z), R[1][1] = 1 - 2 * (x * x + z * z), R[1][2] = 2 * (y * z - w * x);
    R[2][0] = 2 * (x * z - w * y), R[2][1] = 2 * (y * z + w * x), R[2][2] = 1 - 2 * (x * x + y * y);
}

static void rotate(double R[3][3], const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2];
}

static void test_pose_translation(void)
{
    const float q[4] = {1, 0, 0, 0}, t[3] = {10, -5, -60};
    float p[3], u[4];
    avatar_pose_to_vmc(q, t, p, u);
    /* the head 10 cm towards the camera's right = the performer's left = the avatar's -x;
     * 5 cm down; 60 cm from the camera along our -z = behind the avatar's rest facing */
    CHECK_NEAR(p[0], -0.10, 1e-7);
    CHECK_NEAR(p[1], -0.05, 1e-7);
    CHECK_NEAR(p[2], -0.60, 1e-7);
    CHECK(u[0] == 0 && u[1] == 0 && u[2] == 0 && u[3] == 1); /* x y z w order */
}

static void test_pose_turn_left(void)
{
    /* The performer turns 30 degrees to their left: in our frame the face's forward (+z,
     * towards the camera) swings towards the performer's left, the camera's +x. */
    const double th = 30 * M_PI / 180;
    const float q[4] = {(float)cos(th / 2), 0, (float)sin(th / 2), 0}, t[3] = {0, 0, -60};
    double R[3][3], fwd[3], f[3] = {0, 0, 1};
    quat_matrix(q[0], q[1], q[2], q[3], R);
    rotate(R, f, fwd);
    CHECK_NEAR(fwd[0], 0.5, 1e-6); /* the test's premise: ours turns +z towards +x */
    float p[3], u[4];
    avatar_pose_to_vmc(q, t, p, u);
    /* In Unity the avatar faces +z and its left is -x: the forward must swing to -x. */
    quat_matrix(u[3], u[0], u[1], u[2], R);
    rotate(R, f, fwd);
    CHECK_NEAR(fwd[0], -0.5, 1e-6);
    CHECK_NEAR(fwd[1], 0, 1e-6);
    CHECK_NEAR(fwd[2], sqrt(3) / 2, 1e-6);
    /* and its up stays up */
    const double up[3] = {0, 1, 0};
    double nu[3];
    rotate(R, up, nu);
    CHECK_NEAR(nu[1], 1, 1e-6);
}

static void test_pose_nod_and_tilt(void)
{
    /* Nod: chin down, our forward +z swings towards -y (+20 deg about our +x); the avatar's
     * forward must swing down too. Tilt: head towards the performer's left shoulder, our up
     * (+y) swings towards +x (a negative turn about our +z); the avatar's up must swing to
     * its left, -x. */
    const double a = 20 * M_PI / 180;
    float q[4] = {(float)cos(a / 2), (float)sin(a / 2), 0, 0}, t[3] = {0}, p[3], u[4];
    double R[3][3], v[3];
    const double fwd[3] = {0, 0, 1}, up[3] = {0, 1, 0};
    avatar_pose_to_vmc(q, t, p, u);
    quat_matrix(u[3], u[0], u[1], u[2], R);
    rotate(R, fwd, v);
    CHECK_NEAR(v[1], -sin(a), 1e-6);
    CHECK_NEAR(v[0], 0, 1e-6);
    q[0] = (float)cos(a / 2), q[1] = 0, q[2] = 0, q[3] = (float)-sin(a / 2);
    quat_matrix(q[0], q[1], q[2], q[3], R);
    rotate(R, up, v);
    CHECK_NEAR(v[0], sin(a), 1e-6); /* premise: ours tilts up towards +x */
    avatar_pose_to_vmc(q, t, p, u);
    quat_matrix(u[3], u[0], u[1], u[2], R);
    rotate(R, up, v);
    CHECK_NEAR(v[0], -sin(a), 1e-6);
    CHECK_NEAR(v[1], cos(a), 1e-6);
}

/* A general rotation: the converted matrix is M R M with M = diag(-1, 1, 1). */
static void test_pose_general_is_mirror_conjugate(void)
{
    double w = 0.8, x = 0.3, y = -0.4, z = 0.2, nrm = sqrt(w * w + x * x + y * y + z * z);
    float q[4] = {(float)(w / nrm), (float)(x / nrm), (float)(y / nrm), (float)(z / nrm)};
    float t[3] = {1, 2, 3}, p[3], u[4];
    double R[3][3], U[3][3];
    quat_matrix(q[0], q[1], q[2], q[3], R);
    avatar_pose_to_vmc(q, t, p, u);
    quat_matrix(u[3], u[0], u[1], u[2], U);
    const double M[3] = {-1, 1, 1};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            CHECK_NEAR(U[i][j], M[i] * R[i][j] * M[j], 1e-6);
    CHECK_NEAR(p[0], -0.01, 1e-7);
    CHECK_NEAR(p[1], 0.02, 1e-7);
    CHECK_NEAR(p[2], 0.03, 1e-7);
}

/* ---- OSC by hand (OSC 1.0: strings NUL-terminated and padded to 4 bytes, big-endian int32
 * and float32, "#bundle" + 8-byte time tag + (int32 size, element) ...) ------------------ */

typedef struct {
    char path[64], tags[16], str[64];
    float f[8];
    int nf;
} osc_msg_t;

static int osc_string(const uint8_t *b, size_t n, size_t *off, char *out, size_t outsz)
{
    size_t s = *off;
    while (*off < n && b[*off])
        (*off)++;
    if (*off >= n || *off - s >= outsz)
        return -1;
    memcpy(out, b + s, *off - s);
    out[*off - s] = 0;
    *off = (*off + 4) & ~(size_t)3;
    return *off <= n ? 0 : -1;
}

static int osc_message(const uint8_t *b, size_t n, osc_msg_t *m)
{
    size_t off = 0;
    memset(m, 0, sizeof *m);
    if (osc_string(b, n, &off, m->path, sizeof m->path) ||
        osc_string(b, n, &off, m->tags, sizeof m->tags) || m->tags[0] != ',')
        return -1;
    for (const char *t = m->tags + 1; *t; t++) {
        if (*t == 's') {
            if (osc_string(b, n, &off, m->str, sizeof m->str))
                return -1;
        } else if (*t == 'f' && off + 4 <= n && m->nf < 8) {
            uint32_t v;
            memcpy(&v, b + off, 4);
            v = ntohl(v);
            memcpy(&m->f[m->nf++], &v, 4);
            off += 4;
        } else {
            return -1;
        }
    }
    return off == n ? 0 : -1;
}

/* Split one datagram into messages (a bundle's elements, or the datagram itself). */
static int osc_datagram(const uint8_t *b, size_t n, osc_msg_t *out, int max)
{
    if (n >= 16 && !memcmp(b, "#bundle\0", 8)) {
        size_t off = 16;
        int k = 0;
        while (off < n) {
            uint32_t len;
            if (off + 4 > n || k >= max)
                return -1;
            memcpy(&len, b + off, 4);
            len = ntohl(len);
            off += 4;
            if (len > n - off || osc_message(b + off, len, &out[k++]))
                return -1;
            off += len;
        }
        return k;
    }
    return osc_message(b, n, &out[0]) ? -1 : 1;
}

static int udp_listener(int *port)
{
    int s = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a = {0};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0; /* ephemeral */
    socklen_t al = sizeof a;
    if (s < 0 || bind(s, (struct sockaddr *)&a, sizeof a) ||
        getsockname(s, (struct sockaddr *)&a, &al)) {
        if (s >= 0)
            close(s);
        return -1;
    }
    *port = ntohs(a.sin_port);
    return s;
}

/* Receive one datagram (waiting at most 2 s: loopback delivers at once; this only bounds a
 * failing test). Returns its length or -1. */
static long udp_recv(int s, uint8_t *buf, size_t n)
{
    struct pollfd pf = {s, POLLIN, 0};
    if (poll(&pf, 1, 2000) != 1)
        return -1;
    return (long)recv(s, buf, n, 0);
}

static const char *const names3[3] = {"jawOpen", "eyeBlinkLeft", "browInnerUp"};
static const float vals3[3] = {0.25f, 1.0f, 0.125f};
static const float pos3[3] = {-0.1f, 0.02f, -0.6f}, quat3[4] = {0.1f, -0.2f, 0.3f, 0.9f};

static int check_face_messages(const osc_msg_t *m, int n, int with_pose)
{
    if (n != 4 + with_pose)
        return 0;
    for (int k = 0; k < 3; k++)
        if (strcmp(m[k].path, "/VMC/Ext/Blend/Val") || strcmp(m[k].tags, ",sf") ||
            strcmp(m[k].str, names3[k]) || m[k].f[0] != vals3[k])
            return 0;
    if (strcmp(m[3].path, "/VMC/Ext/Blend/Apply") || strcmp(m[3].tags, ","))
        return 0;
    if (with_pose) {
        if (strcmp(m[4].path, "/VMC/Ext/Bone/Pos") || strcmp(m[4].tags, ",sfffffff") ||
            strcmp(m[4].str, "Head"))
            return 0;
        for (int k = 0; k < 3; k++)
            if (m[4].f[k] != pos3[k] || m[4].f[3 + k] != quat3[k])
                return 0;
        if (m[4].f[6] != quat3[3])
            return 0;
    }
    return 1;
}

static void test_vmc_bundle(void)
{
    int port, s = udp_listener(&port);
    CHECK(s >= 0);
    char err[256];
    avatar_vmc_t *v;
    CHECK(avatar_vmc_open("127.0.0.1", port, 1, &v, err, sizeof err) == 0);
    CHECK(!strcmp(avatar_vmc_address(v), "127.0.0.1"));
    int rc = avatar_vmc_send(v, names3, vals3, 3, pos3, quat3, err, sizeof err);
    uint8_t buf[4096];
    long n = udp_recv(s, buf, sizeof buf);
    osc_msg_t m[8];
    int nm = n > 0 ? osc_datagram(buf, (size_t)n, m, 8) : -1;
    avatar_vmc_free(v);
    close(s);
    CHECK(rc == 0);
    CHECK(n > 0 && !memcmp(buf, "#bundle\0", 8));
    /* immediate time tag: 0x0000000000000001 */
    static const uint8_t tt[8] = {0, 0, 0, 0, 0, 0, 0, 1};
    CHECK(!memcmp(buf + 8, tt, 8));
    CHECK(check_face_messages(m, nm, 1));
}

static void test_vmc_messages(void)
{
    int port, s = udp_listener(&port);
    CHECK(s >= 0);
    char err[256];
    avatar_vmc_t *v;
    CHECK(avatar_vmc_open("localhost", port, 0, &v, err, sizeof err) == 0);
    int rc = avatar_vmc_send(v, names3, vals3, 3, pos3, quat3, err, sizeof err);
    osc_msg_t m[8];
    int nm = 0;
    uint8_t buf[4096];
    for (int k = 0; k < 5; k++) {
        long n = udp_recv(s, buf, sizeof buf);
        if (n <= 0 || osc_datagram(buf, (size_t)n, &m[nm], 1) != 1)
            break;
        nm++;
    }
    /* without a pose: no Bone/Pos */
    int rc2 = avatar_vmc_send(v, names3, vals3, 3, NULL, NULL, err, sizeof err);
    osc_msg_t m2[8];
    int nm2 = 0;
    for (int k = 0; k < 4; k++) {
        long n = udp_recv(s, buf, sizeof buf);
        if (n <= 0 || osc_datagram(buf, (size_t)n, &m2[nm2], 1) != 1)
            break;
        nm2++;
    }
    avatar_vmc_free(v);
    close(s);
    CHECK(rc == 0 && rc2 == 0);
    CHECK(check_face_messages(m, nm, 1));
    CHECK(check_face_messages(m2, nm2, 0));
}

static void test_vmc_open_errors(void)
{
    char err[256];
    avatar_vmc_t *v = (avatar_vmc_t *)1;
    CHECK(avatar_vmc_open("", 39539, 1, &v, err, sizeof err) == AVATAR_EARG && v == NULL);
    CHECK(avatar_vmc_open("bad host", 39539, 1, &v, err, sizeof err) == AVATAR_EARG);
    CHECK(strstr(err, "'bad host'"));
    CHECK(avatar_vmc_open("127.0.0.1", 0, 1, &v, err, sizeof err) == AVATAR_EARG);
    CHECK(avatar_vmc_open("127.0.0.1", 65536, 1, &v, err, sizeof err) == AVATAR_EARG);
    CHECK(strstr(err, "65536"));
    CHECK(avatar_vmc_open("::1", 39539, 1, &v, err, sizeof err) == AVATAR_EARG);
    CHECK(avatar_vmc_open("nonexistent.invalid", 39539, 1, &v, err, sizeof err) == AVATAR_ERESOLVE);
    CHECK(strstr(err, "nonexistent.invalid"));
    /* nobody listening: UDP sends still succeed */
    int port, s = udp_listener(&port);
    CHECK(s >= 0);
    close(s);
    CHECK(avatar_vmc_open("127.0.0.1", port, 1, &v, err, sizeof err) == 0);
    int rc1 = avatar_vmc_send(v, names3, vals3, 3, pos3, quat3, err, sizeof err);
    int rc2 = avatar_vmc_send(v, names3, vals3, 3, pos3, quat3, err, sizeof err);
    avatar_vmc_free(v);
    CHECK(rc1 == 0 && rc2 == 0);
}

int main(void)
{
    const char *root = getenv("AVFACE_ROOT");
    char mpath[512], err[256];
    snprintf(mpath, sizeof mpath, "%s/data/face.model", root ? root : ".");
    if (ml_load(mpath, &model, err, sizeof err))
        model = NULL;
    if (!mkdtemp(tmpdir)) {
        printf("FAIL mkdtemp\n");
        return 1;
    }
    RUN(test_arkit_name_rule);
    RUN(test_arkit_table);
    RUN(test_model_against_arkit);
    RUN(test_apply_averages_shared_targets);
    RUN(test_map_file);
    RUN(test_map_file_errors);
    RUN(test_pose_translation);
    RUN(test_pose_turn_left);
    RUN(test_pose_nod_and_tilt);
    RUN(test_pose_general_is_mirror_conjugate);
    RUN(test_vmc_bundle);
    RUN(test_vmc_messages);
    RUN(test_vmc_open_errors);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd)) {
    }
    ml_free(model);
    CHECK_EXIT();
}
