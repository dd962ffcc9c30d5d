/* See json.h. A cursor over the text; skip_value checks syntax while skipping so a damaged
 * file is reported, not half-read. */
#include "json.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *s;
    size_t len, pos;
    int depth;
    char *err;
    size_t errsz;
} cur_t;

static int jfail(cur_t *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int jfail(cur_t *c, const char *fmt, ...)
{
    if (c->err && c->errsz) {
        char msg[200];
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        snprintf(c->err, c->errsz, "JSON at byte %zu: %s", c->pos, msg);
    }
    return -1;
}

static void ws(cur_t *c)
{
    while (c->pos < c->len && (c->s[c->pos] == ' ' || c->s[c->pos] == '\t' ||
                               c->s[c->pos] == '\n' || c->s[c->pos] == '\r'))
        c->pos++;
}

static int peek(cur_t *c) { return c->pos < c->len ? (unsigned char)c->s[c->pos] : -1; }

/* String at the cursor; when out is not NULL a malloc'd copy (escapes decoded: only the simple
 * ones; \uXXXX is accepted when skipping but not when copying). */
static int parse_string(cur_t *c, char **out)
{
    if (peek(c) != '"')
        return jfail(c, "expected a string");
    c->pos++;
    size_t start = c->pos;
    char *buf = NULL;
    size_t n = 0;
    if (out) {
        buf = malloc(c->len - start + 1);
        if (!buf)
            return jfail(c, "out of memory");
    }
    while (c->pos < c->len) {
        unsigned char ch = (unsigned char)c->s[c->pos++];
        if (ch == '"') {
            if (out) {
                buf[n] = 0;
                *out = buf;
            }
            return 0;
        }
        if (ch < 0x20) {
            free(buf);
            return jfail(c, "control character in string");
        }
        if (ch == '\\') {
            if (c->pos >= c->len)
                break;
            char e = c->s[c->pos++];
            char d;
            switch (e) {
            case '"': d = '"'; break;
            case '\\': d = '\\'; break;
            case '/': d = '/'; break;
            case 'b': d = '\b'; break;
            case 'f': d = '\f'; break;
            case 'n': d = '\n'; break;
            case 'r': d = '\r'; break;
            case 't': d = '\t'; break;
            case 'u':
                if (out) {
                    free(buf);
                    return jfail(c, "\\u escapes are not supported in names");
                }
                for (int i = 0; i < 4; i++) {
                    if (c->pos >= c->len || !strchr("0123456789abcdefABCDEF", c->s[c->pos]) ||
                        !c->s[c->pos])
                        return jfail(c, "bad \\u escape");
                    c->pos++;
                }
                continue;
            default:
                free(buf);
                return jfail(c, "bad escape '\\%c'", e);
            }
            if (out)
                buf[n++] = d;
            continue;
        }
        if (out)
            buf[n++] = (char)ch;
    }
    free(buf);
    return jfail(c, "unterminated string");
}

static int parse_number(cur_t *c, double *val, int *is_int)
{
    size_t st = c->pos;
    if (peek(c) == '-')
        c->pos++;
    if (peek(c) < '0' || peek(c) > '9')
        return jfail(c, "expected a number");
    while (peek(c) >= '0' && peek(c) <= '9')
        c->pos++;
    int integral = 1;
    if (peek(c) == '.') {
        integral = 0;
        c->pos++;
        if (peek(c) < '0' || peek(c) > '9')
            return jfail(c, "bad number");
        while (peek(c) >= '0' && peek(c) <= '9')
            c->pos++;
    }
    if (peek(c) == 'e' || peek(c) == 'E') {
        integral = 0;
        c->pos++;
        if (peek(c) == '+' || peek(c) == '-')
            c->pos++;
        if (peek(c) < '0' || peek(c) > '9')
            return jfail(c, "bad number");
        while (peek(c) >= '0' && peek(c) <= '9')
            c->pos++;
    }
    char tmp[64];
    size_t n = c->pos - st;
    if (n >= sizeof tmp)
        return jfail(c, "number too long");
    memcpy(tmp, c->s + st, n);
    tmp[n] = 0;
    *val = strtod(tmp, NULL);
    *is_int = integral;
    return 0;
}

static int skip_value(cur_t *c);

/* After a value in an object or array: 1 when a ',' follows (consumed), 0 at close (left for
 * the caller), -1 on anything else (message set). */
static int member_end(cur_t *c, char close)
{
    ws(c);
    if (peek(c) == ',') {
        c->pos++;
        return 1;
    }
    if (peek(c) == close)
        return 0;
    return jfail(c, "expected ',' or '%c'", close);
}

static int skip_container(cur_t *c, char open, char close)
{
    if (++c->depth > 64)
        return jfail(c, "nesting deeper than 64");
    c->pos++; /* open */
    ws(c);
    if (peek(c) == close) {
        c->pos++;
        c->depth--;
        return 0;
    }
    for (;;) {
        ws(c);
        if (open == '{') {
            if (parse_string(c, NULL))
                return -1;
            ws(c);
            if (peek(c) != ':')
                return jfail(c, "expected ':'");
            c->pos++;
            ws(c);
        }
        if (skip_value(c))
            return -1;
        int r = member_end(c, close);
        if (r < 0)
            return -1;
        if (r == 0) {
            c->pos++;
            c->depth--;
            return 0;
        }
    }
}

static int skip_literal(cur_t *c, const char *lit)
{
    size_t n = strlen(lit);
    if (c->len - c->pos < n || memcmp(c->s + c->pos, lit, n))
        return jfail(c, "unexpected character");
    c->pos += n;
    return 0;
}

static int skip_value(cur_t *c)
{
    ws(c);
    int ch = peek(c);
    double d;
    int ii;
    switch (ch) {
    case '{': return skip_container(c, '{', '}');
    case '[': return skip_container(c, '[', ']');
    case '"': return parse_string(c, NULL);
    case 't': return skip_literal(c, "true");
    case 'f': return skip_literal(c, "false");
    case 'n': return skip_literal(c, "null");
    default: return parse_number(c, &d, &ii);
    }
}

/* Position the cursor on the value of top-level key; returns 1 found, 0 absent, -1 error. */
static int find_key(cur_t *c, const char *key)
{
    ws(c);
    if (peek(c) != '{')
        return jfail(c, "expected a JSON object at the top");
    c->pos++;
    ws(c);
    if (peek(c) == '}')
        return 0;
    for (;;) {
        ws(c);
        char *k = NULL;
        if (parse_string(c, &k))
            return -1;
        ws(c);
        if (peek(c) != ':') {
            free(k);
            return jfail(c, "expected ':'");
        }
        c->pos++;
        ws(c);
        int match = !strcmp(k, key);
        free(k);
        if (match)
            return 1;
        if (skip_value(c))
            return -1;
        int r = member_end(c, '}');
        if (r <= 0)
            return r;
    }
}

/* Find key and step into its array: 1 at the first element, 2 for an empty array ("[]"
 * consumed), 0 when the key is absent, -1 on error (message set). */
static int array_open(cur_t *c, const char *key, int *found)
{
    int r = find_key(c, key);
    *found = r == 1;
    if (r <= 0)
        return r;
    if (peek(c) != '[')
        return jfail(c, "\"%s\" is not an array", key);
    c->pos++;
    ws(c);
    if (peek(c) == ']')
        return 2;
    ws(c);
    return 1;
}

/* array_open for a reader of key's values into *out: *out NULL while the array is absent;
 * for an empty one, *out an allocation of one element (the reader's non-NULL "found, none")
 * and 0 returned as for an absent key (found tells them apart); 1 at the first element; -1
 * on error (message set). */
static int array_start(cur_t *c, const char *key, int *found, void **out, size_t elem)
{
    *out = NULL;
    int r = array_open(c, key, found);
    if (r != 2)
        return r;
    *out = malloc(elem);
    return *out ? 0 : jfail(c, "out of memory");
}

/* After an element: 1 when another follows (the ',' consumed), 0 at the ']', -1 on error. */
static int array_next(cur_t *c, const char *key)
{
    ws(c);
    if (peek(c) == ',') {
        c->pos++;
        ws(c);
        return 1;
    }
    if (peek(c) == ']')
        return 0;
    return jfail(c, "expected ',' or ']' in \"%s\"", key);
}

/* Array a of *cap elements (elem bytes each) with room for element cnt: a itself while
 * cnt < *cap, else a realloc'd copy, the capacity doubled (first when 0); NULL with "out of
 * memory" in c's err, a then left as it was (the caller frees it). */
static void *room_for(cur_t *c, void *a, size_t *cap, size_t cnt, size_t elem, size_t first)
{
    if (cnt < *cap)
        return a;
    size_t n = *cap ? 2 * *cap : first;
    void *p = realloc(a, n * elem);
    if (!p) {
        jfail(c, "out of memory");
        return NULL;
    }
    *cap = n;
    return p;
}

int mljson_int_array(const char *text, size_t len, const char *key, int *found, int64_t **vals,
                     size_t *n, char *err, size_t errsz)
{
    cur_t c = {text, len, 0, 0, err, errsz};
    *n = 0;
    void *empty;
    int r = array_start(&c, key, found, &empty, 1);
    *vals = empty;
    if (r <= 0)
        return r;
    size_t cap = 0, cnt = 0;
    int64_t *a = NULL;
    do {
        double d;
        int integral;
        if (parse_number(&c, &d, &integral))
            goto bad;
        if (!integral || d < -9e15 || d > 9e15) {
            jfail(&c, "\"%s\" holds a non-integer", key);
            goto bad;
        }
        int64_t *p = room_for(&c, a, &cap, cnt, sizeof *a, 256);
        if (!p)
            goto bad;
        a = p;
        a[cnt++] = (int64_t)d;
    } while ((r = array_next(&c, key)) == 1);
    if (r < 0)
        goto bad;
    *vals = a;
    *n = cnt;
    return 0;
bad:
    free(a);
    return -1;
}

void mljson_free_strings(char **strs, size_t n)
{
    if (!strs)
        return;
    for (size_t i = 0; i < n; i++)
        free(strs[i]);
    free(strs);
}

int mljson_string_array(const char *text, size_t len, const char *key, int *found, char ***strs,
                        size_t *n, char *err, size_t errsz)
{
    cur_t c = {text, len, 0, 0, err, errsz};
    *n = 0;
    void *empty;
    int r = array_start(&c, key, found, &empty, sizeof **strs);
    *strs = empty;
    if (r <= 0)
        return r;
    size_t cap = 0, cnt = 0;
    char **a = NULL;
    do {
        char **p = room_for(&c, a, &cap, cnt, sizeof *a, 64);
        if (!p)
            goto bad;
        a = p;
        if (parse_string(&c, &a[cnt]))
            goto bad;
        cnt++;
    } while ((r = array_next(&c, key)) == 1);
    if (r < 0)
        goto bad;
    *strs = a;
    *n = cnt;
    return 0;
bad:
    mljson_free_strings(a, cnt);
    return -1;
}
