/* VMC protocol sender over OSC/UDP with liblo (avatar.h has the contract). The Marionette
 * side (VSeeFace, Warudo, VNyan, EVMC4U, VMC4UE) listens on UDP 39539 and takes
 * /VMC/Ext/Blend/Val (s name, f value) for each blendshape, /VMC/Ext/Blend/Apply to show
 * them, and /VMC/Ext/Bone/Pos (s bone, f px py pz qx qy qz qw) per humanoid bone. */
#include "avatar/avatar.h"

#include <ctype.h>
#include <errno.h>
#include <netdb.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

#include <lo/lo.h>

#include "util/err.h"

struct avatar_vmc {
    lo_address addr;
    int bundle;
    char numeric[NI_MAXHOST];
};

int avatar_vmc_open(const char *host, int port, int bundle, avatar_vmc_t **out, char *err,
                    size_t errsz)
{
    *out = NULL;
    if (!host || !*host)
        return err_fail(err, errsz, AVATAR_EARG, "empty host name");
    for (const char *p = host; *p; p++)
        if (!isalnum((unsigned char)*p) && !strchr(".-_:", *p))
            return err_fail(err, errsz, AVATAR_EARG, "bad host name '%s' (a name like localhost, "
                            "or an address like 127.0.0.1 or ::1)", host);
    if (strchr(host, ':'))
        return err_fail(err, errsz, AVATAR_EARG, "IPv6 address '%s': this liblo sends over IPv4 "
                        "only (give an IPv4 address or a name with one)", host);
    if (port < 1 || port > 65535)
        return err_fail(err, errsz, AVATAR_EARG, "port %d out of range 1..65535", port);
    /* Resolve once here, so a bad name fails at start and no send waits for DNS. */
    char h[256];
    snprintf(h, sizeof h, "%s", host);
    struct addrinfo hints = {0}, *ai = NULL;
    hints.ai_family = AF_INET; /* liblo as Debian builds it: IPv4 */
    hints.ai_socktype = SOCK_DGRAM;
    int g = getaddrinfo(h, NULL, &hints, &ai);
    if (g || !ai) {
        if (ai)
            freeaddrinfo(ai);
        return err_fail(err, errsz, AVATAR_ERESOLVE, "cannot resolve host '%s': %s", host,
                        gai_strerror(g));
    }
    avatar_vmc_t *v = calloc(1, sizeof *v);
    if (!v) {
        freeaddrinfo(ai);
        return err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
    }
    g = getnameinfo(ai->ai_addr, ai->ai_addrlen, v->numeric, sizeof v->numeric, NULL, 0,
                    NI_NUMERICHOST);
    freeaddrinfo(ai);
    if (g) {
        free(v);
        return err_fail(err, errsz, AVATAR_ERESOLVE, "cannot resolve host '%s': %s", host,
                        gai_strerror(g));
    }
    char ps[16];
    snprintf(ps, sizeof ps, "%d", port);
    v->addr = lo_address_new_with_proto(LO_UDP, v->numeric, ps);
    if (!v->addr) {
        free(v);
        return err_fail(err, errsz, AVATAR_ENOMEM, "cannot make an OSC address for %s:%d", host,
                        port);
    }
    v->bundle = bundle;
    *out = v;
    return AVATAR_OK;
}

void avatar_vmc_free(avatar_vmc_t *v)
{
    if (!v)
        return;
    lo_address_free(v->addr);
    free(v);
}

const char *avatar_vmc_address(const avatar_vmc_t *v) { return v->numeric; }

static int send_fail(avatar_vmc_t *v, char *err, size_t errsz)
{
    const char *s = lo_address_errstr(v->addr);
    return err_fail(err, errsz, AVATAR_EIO, "sending to %s:%s failed: %s", v->numeric,
                    lo_address_get_port(v->addr), s && *s ? s : strerror(errno));
}

int avatar_vmc_send(avatar_vmc_t *v, const char *const *names, const float *values, uint32_t n,
                    const float pos[3], const float quat_xyzw[4], char *err, size_t errsz)
{
    uint32_t n_msg = n + 1 + (pos ? 1 : 0);
    lo_message *msg = calloc(n_msg, sizeof *msg);
    const char **path = calloc(n_msg, sizeof *path);
    int rc = AVATAR_OK;
    if (!msg || !path) {
        rc = err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
        goto done;
    }
    for (uint32_t k = 0; k < n_msg; k++)
        if (!(msg[k] = lo_message_new())) {
            rc = err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
            goto done;
        }
    for (uint32_t k = 0; k < n; k++) {
        path[k] = "/VMC/Ext/Blend/Val";
        if (lo_message_add_string(msg[k], names[k]) || lo_message_add_float(msg[k], values[k])) {
            rc = err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
            goto done;
        }
    }
    path[n] = "/VMC/Ext/Blend/Apply";
    if (pos) {
        lo_message b = msg[n + 1];
        path[n + 1] = "/VMC/Ext/Bone/Pos";
        int e = lo_message_add_string(b, "Head");
        for (int k = 0; k < 3; k++)
            e |= lo_message_add_float(b, pos[k]);
        for (int k = 0; k < 4; k++)
            e |= lo_message_add_float(b, quat_xyzw[k]);
        if (e) {
            rc = err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
            goto done;
        }
    }
    if (v->bundle) {
        lo_bundle bu = lo_bundle_new(LO_TT_IMMEDIATE);
        if (!bu) {
            rc = err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
            goto done;
        }
        for (uint32_t k = 0; k < n_msg && rc == AVATAR_OK; k++) {
            if (lo_bundle_add_message(bu, path[k], msg[k]))
                rc = err_fail(err, errsz, AVATAR_ENOMEM, "out of memory");
            else
                msg[k] = NULL; /* the bundle holds it now */
        }
        if (rc == AVATAR_OK && lo_send_bundle(v->addr, bu) < 0)
            rc = send_fail(v, err, errsz);
        lo_bundle_free_recursive(bu);
    } else {
        for (uint32_t k = 0; k < n_msg && rc == AVATAR_OK; k++)
            if (lo_send_message(v->addr, path[k], msg[k]) < 0)
                rc = send_fail(v, err, errsz);
    }
done:
    if (msg)
        for (uint32_t k = 0; k < n_msg; k++)
            if (msg[k])
                lo_message_free(msg[k]);
    free(msg);
    free(path);
    return rc;
}
