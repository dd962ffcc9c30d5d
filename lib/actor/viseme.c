#include "viseme.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "phone/phone.h"

static const char *const channel_names[VIS_CHANNELS] = {
    "jawOpen",       "mouthClose",     "mouthFunnel",    "mouthPucker",
    "mouthPress",    "mouthRollLower", "mouthRollUpper", "mouthStretch",
    "mouthSmile",    "mouthUpperUp",   "mouthLowerDown", "mouthShrugUpper"};
static const int channel_sided[VIS_CHANNELS] = {0, 0, 0, 0, 1, 0, 0, 1, 1, 1, 1, 0};

const char *viseme_channel_name(int c) { return c >= 0 && c < VIS_CHANNELS ? channel_names[c] : NULL; }
int viseme_channel_sided(int c) { return c >= 0 && c < VIS_CHANNELS && channel_sided[c]; }

/* One viseme class: the phones it covers, its target, its dominance. Targets are hand-set
 * from the articulatory description of each class (jaw height, lip rounding, spreading,
 * closure) and tuned by eye on the ICT model's renders. */
typedef struct {
    const char *phones;
    float jaw, close, funnel, pucker, press, roll_lo, roll_up, stretch, smile, up, down, shrug;
    double alpha, theta;
} vclass;

static const vclass classes[] = {
    /* phones                 jaw  close funnel pucker press rollL rollU stretch smile up  down shrug  alpha theta */
    {" sil ",                 0.02f, 0, 0,    0,    0.05f, 0,    0,    0,    0,     0,    0,   0,    0.3, 8},
    {" p b m ",               0.06f, 0.06f, 0, 0.05f, 0.55f, 0.1f, 0.05f, 0,  0,     0,    0,   0.1f, 3.0, 22},
    {" f v ",                 0.1f, 0,   0,    0,    0,    0.55f, 0,   0.05f, 0,     0.25f, 0,  0,    2.5, 20},
    {" th dh ",               0.18f, 0,  0,    0,    0,    0,    0,    0.1f, 0,     0.1f, 0.15f, 0,  1.2, 18},
    {" t d n l s z ",         0.14f, 0,  0,    0,    0,    0,    0,    0.15f, 0.05f, 0.05f, 0.1f, 0,  1.0, 18},
    {" ch jh sh zh ",         0.16f, 0,  0.45f, 0.25f, 0,  0,    0,    0,    0,     0.2f, 0.15f, 0.1f, 1.6, 16},
    {" k g ng y ",            0.22f, 0,  0,    0,    0,    0,    0,    0.1f, 0,     0,    0.05f, 0,  0.8, 18},
    {" hh ",                  0.25f, 0,  0,    0,    0,    0,    0,    0,    0,     0,    0,   0,    0.4, 15},
    {" r ",                   0.15f, 0,  0.3f, 0.35f, 0,   0,    0,    0,    0,     0.1f, 0,   0,    1.3, 15},
    {" w ",                   0.1f, 0,   0.2f, 0.75f, 0,   0,    0,    0,    0,     0,    0,   0,    1.8, 14},
    {" aa ",                  0.62f, 0,  0,    0,    0,    0,    0,    0.05f, 0,     0.1f, 0.3f, 0,  1.0, 10},
    {" ae ",                  0.48f, 0,  0,    0,    0,    0,    0,    0.3f, 0.1f,  0.15f, 0.3f, 0,  1.0, 10},
    {" ah ",                  0.4f, 0,   0,    0,    0,    0,    0,    0.05f, 0,     0.05f, 0.2f, 0,  0.8, 11},
    {" ao aw ",               0.5f, 0,   0.35f, 0.15f, 0,  0,    0,    0,    0,     0,    0.2f, 0,   1.0, 10},
    {" ay ",                  0.5f, 0,   0,    0,    0,    0,    0,    0.2f, 0.1f,  0.1f, 0.25f, 0,  1.0, 10},
    {" eh ",                  0.36f, 0,  0,    0,    0,    0,    0,    0.25f, 0.05f, 0.1f, 0.2f, 0,  0.9, 11},
    {" er ",                  0.22f, 0,  0.35f, 0.25f, 0,  0,    0,    0,    0,     0.1f, 0,   0,    1.1, 12},
    {" ey ",                  0.3f, 0,   0,    0,    0,    0,    0,    0.3f, 0.15f, 0.1f, 0.15f, 0,  0.9, 11},
    {" ih ",                  0.26f, 0,  0,    0,    0,    0,    0,    0.3f, 0.1f,  0.05f, 0.1f, 0,  0.8, 12},
    {" iy ",                  0.16f, 0,  0,    0,    0,    0,    0,    0.45f, 0.25f, 0.05f, 0.05f, 0, 1.0, 12},
    {" ow oy ",               0.36f, 0,  0.5f, 0.35f, 0,   0,    0,    0,    0,     0,    0.1f, 0,   1.1, 10},
    {" uh ",                  0.26f, 0,  0.3f, 0.3f, 0,    0,    0,    0,    0,     0,    0,   0,    0.9, 12},
    {" uw ",                  0.16f, 0,  0.35f, 0.7f, 0,   0,    0,    0,    0,     0,    0,   0,    1.3, 11},
};

static const vclass *class_of(int phone)
{
    const char *n = phoneset_name(phone);
    if (n) {
        char key[8];
        snprintf(key, sizeof key, " %s ", n);
        for (size_t i = 0; i < sizeof classes / sizeof classes[0]; i++)
            if (strstr(classes[i].phones, key))
                return &classes[i];
    }
    return &classes[0];
}

void viseme_target(int phone, float t[VIS_CHANNELS], double *alpha, double *theta)
{
    const vclass *c = class_of(phone);
    const float v[VIS_CHANNELS] = {c->jaw,     c->close, c->funnel,  c->pucker,
                                   c->press,   c->roll_lo, c->roll_up, c->stretch,
                                   c->smile,   c->up,    c->down,    c->shrug};
    memcpy(t, v, sizeof v);
    *alpha = c->alpha;
    *theta = c->theta;
}

void viseme_blend(const tts_phone_t *phones, size_t n, double t, double articulation,
                  float out[VIS_CHANNELS])
{
    double num[VIS_CHANNELS] = {0}, den = 0;
    for (size_t i = 0; i < n; i++) {
        const tts_phone_t *p = &phones[i];
        double c = 0.5 * (p->start_s + p->end_s);
        double half = 0.5 * (p->end_s - p->start_s);
        /* Distance from the segment, not its centre, inside the segment the phone is at full
         * dominance; long silences therefore hold the rest pose. */
        double tau = fabs(t - c) - half;
        if (tau < 0)
            tau = 0;
        if (tau > 0.4)
            continue; /* exp(-8 * 0.4) is negligible against in-segment dominance */
        float tg[VIS_CHANNELS];
        double alpha, theta;
        viseme_target(p->phone, tg, &alpha, &theta);
        double d = alpha * exp(-theta * tau);
        for (int k = 0; k < VIS_CHANNELS; k++)
            num[k] += d * tg[k];
        den += d;
    }
    for (int k = 0; k < VIS_CHANNELS; k++) {
        double v = den > 0 ? num[k] / den : 0;
        v *= articulation;
        out[k] = (float)(v < 0 ? 0 : v > 1 ? 1 : v);
    }
}

/* 1 inside the segment, a raised cosine down to 0 over VISEME_SEAL_RAMP_S outside it. */
static double contact_weight(const tts_phone_t *p, double t)
{
    double tau = t < p->start_s ? p->start_s - t : t > p->end_s ? t - p->end_s : 0;
    if (tau >= VISEME_SEAL_RAMP_S)
        return 0;
    return 0.5 * (1 + cos(M_PI * tau / VISEME_SEAL_RAMP_S));
}

void viseme_seal(const tts_phone_t *phones, size_t n, double t, double articulation,
                 float vis[VIS_CHANNELS])
{
    const int bilabial[3] = {phoneset_id("p"), phoneset_id("b"), phoneset_id("m")};
    const int labiodental[2] = {phoneset_id("f"), phoneset_id("v")};
    double seal = 0, teeth = 0;
    for (size_t i = 0; i < n; i++) {
        const tts_phone_t *p = &phones[i];
        if (t < p->start_s - VISEME_SEAL_RAMP_S || t > p->end_s + VISEME_SEAL_RAMP_S)
            continue;
        double w = contact_weight(p, t);
        if (p->phone == bilabial[0] || p->phone == bilabial[1] || p->phone == bilabial[2])
            seal = w > seal ? w : seal;
        else if (p->phone == labiodental[0] || p->phone == labiodental[1])
            teeth = w > teeth ? w : teeth;
    }
    double close = vis[VIS_MOUTH_CLOSE] + seal * (vis[VIS_JAW_OPEN] - vis[VIS_MOUTH_CLOSE]);
    double press = 0.2 * articulation * seal, roll = 0.35 * articulation * teeth;
    if (close > vis[VIS_JAW_OPEN])
        close = vis[VIS_JAW_OPEN];
    vis[VIS_MOUTH_CLOSE] = (float)(close < 0 ? 0 : close);
    if (vis[VIS_PRESS] < press)
        vis[VIS_PRESS] = (float)(press > 1 ? 1 : press);
    if (vis[VIS_ROLL_LOWER] < roll)
        vis[VIS_ROLL_LOWER] = (float)(roll > 1 ? 1 : roll);
}
