#include "util/err.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void err_set(char *err, size_t errsz, const char *fmt, ...)
{
    if (!err || !errsz)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, errsz, fmt, ap);
    va_end(ap);
}

int err_fail(char *err, size_t errsz, int code, const char *fmt, ...)
{
    if (err && errsz) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errsz, fmt, ap);
        va_end(ap);
    }
    return code;
}

void err_one_line(char *s)
{
    for (; s && *s; s++)
        if ((unsigned char)*s < 0x20 || *s == 0x7f)
            *s = '?';
}

const char *err_quote(const char *s, size_t len, char *out, size_t outsz)
{
    size_t k = 0, i = 0;
    if (!out || !outsz)
        return out;
    out[0] = 0;
    for (; s && i < len && i < 40 && k + 5 <= outsz; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c >= 0x20 && c < 0x7f)
            out[k++] = (char)c;
        else if (k + 5 <= outsz)
            k += (size_t)snprintf(out + k, outsz - k, "\\x%02x", c);
    }
    out[k] = 0;
    if (s && i < len && k + 4 <= outsz)
        memcpy(out + k, "...", 4);
    return out;
}

const char *avf_strerror(int code)
{
    switch ((avf_err_t)code) {
    case AVF_OK: return "ok";
    case AVF_EIO: return "I/O error";
    case AVF_EFORMAT: return "bad format";
    case AVF_ENOMEM: return "out of memory";
    case AVF_EARG: return "bad argument";
    case AVF_EMODEL: return "wrong or incomplete model";
    case AVF_ESOLVE: return "numerical solve failed";
    case AVF_EUNSUPPORTED: return "unsupported";
    case AVF_ETOOBIG: return "too big";
    case AVF_ENONFINITE: return "non-finite value";
    case AVF_EORDER: return "timestamps out of order";
    case AVF_EPATH: return "path outside its directory";
    case AVF_ENOTFOUND: return "not found";
    case AVF_EPERM: return "permission denied";
    case AVF_EBUSY: return "busy";
    case AVF_EDISCONNECT: return "disconnected";
    case AVF_EEXTERNAL: return "library failure";
    }
    return "unknown error";
}
