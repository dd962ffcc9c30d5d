/* schemagen: turn schemas/NAME.frame into build/gen/frame_schema.h and .c
 * (the per-type C structs, codec tables and typed wrappers). Build-time tool, not installed.
 * Usage: schemagen OUT.h OUT.c SCHEMA.frame...
 * Syntax of the schema files: schemas/README.md. */
#include <ctype.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXF 32
#define MAXT 64

typedef struct {
    char kind[64], name[128], unit[64], doc[1024];
    int shape;               /* 0 scalar, 1 fixed, 2 variable */
    unsigned fixed;
    int nfac, fac[3];
    unsigned cfac;
    int summary;
    int nonfinite; /* float field that may legitimately hold NaN/Inf (schema flag) */
} field;

typedef struct {
    char name[32], lower[32], doc[256], file[256];
    int number, nf;
    field f[MAXF];
} ftype;

static ftype types[MAXT];
static int ntypes;

static void die(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "schemagen: %s:%d: ", file, line);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    exit(1);
}

static const char *ctype_of(const char *k)
{
    static const char *map[][2] = {{"u8", "uint8_t"},   {"u16", "uint16_t"}, {"u32", "uint32_t"},
                                   {"u64", "uint64_t"}, {"i16", "int16_t"},  {"i32", "int32_t"},
                                   {"i64", "int64_t"},  {"f32", "float"},    {"f64", "double"},
                                   {"char", "char"}};
    for (size_t i = 0; i < sizeof map / sizeof map[0]; i++)
        if (!strcmp(map[i][0], k))
            return map[i][1];
    return NULL;
}

static const char *sk_of(const char *k)
{
    static char buf[16];
    snprintf(buf, sizeof buf, "SK_");
    for (size_t i = 0; k[i] && i < 8; i++)
        buf[3 + i] = (char)toupper((unsigned char)k[i]), buf[4 + i] = 0;
    return buf;
}

static int is_count_kind(const char *k)
{
    return !strcmp(k, "u8") || !strcmp(k, "u16") || !strcmp(k, "u32") || !strcmp(k, "u64");
}

static void parse_count(ftype *t, field *f, char *expr, const char *file, int line)
{
    if (strspn(expr, "0123456789") == strlen(expr)) {
        f->shape = 1;
        f->fixed = (unsigned)strtoul(expr, NULL, 10);
        if (f->fixed == 0)
            die(file, line, "fixed array %s has size 0", f->name);
        return;
    }
    f->shape = 2;
    f->cfac = 1;
    for (char *tok = strtok(expr, "*"); tok; tok = strtok(NULL, "*")) {
        if (isdigit((unsigned char)tok[0])) {
            f->cfac *= (unsigned)strtoul(tok, NULL, 10);
            continue;
        }
        int found = -1;
        for (int i = 0; i < t->nf; i++)
            if (!strcmp(t->f[i].name, tok))
                found = i;
        if (found < 0)
            die(file, line, "count %s of %s names no earlier field", tok, f->name);
        if (t->f[found].shape != 0 || !is_count_kind(t->f[found].kind))
            die(file, line, "count field %s must be an unsigned scalar", tok);
        if (f->nfac == 3)
            die(file, line, "count of %s has more than 3 fields", f->name);
        f->fac[f->nfac++] = found;
    }
}

static void parse_file(const char *path)
{
    FILE *in = fopen(path, "r");
    if (!in)
        die(path, 0, "cannot open");
    ftype *t = &types[ntypes++];
    memset(t, 0, sizeof *t);
    snprintf(t->file, sizeof t->file, "%s", path);
    char line[1024];
    int ln = 0;
    while (fgets(line, sizeof line, in)) {
        ln++;
        line[strcspn(line, "\r\n")] = 0;
        char *p = line;
        while (isspace((unsigned char)*p))
            p++;
        if (!*p || *p == '#')
            continue;
        char w1[64] = "", w2[128] = "", w3[64] = "";
        int used = 0;
        if (sscanf(p, "%63s %127s %n", w1, w2, &used) < 1)
            continue;
        if (!strcmp(w1, "type")) {
            if (sscanf(p, "type %31s %d", t->name, &t->number) != 2)
                die(path, ln, "want: type NAME NUMBER");
            for (int i = 0; t->name[i]; i++)
                t->lower[i] = (char)tolower((unsigned char)t->name[i]);
            continue;
        }
        if (!strcmp(w1, "doc")) {
            snprintf(t->doc, sizeof t->doc, "%s", p + 4);
            continue;
        }
        if (!ctype_of(w1))
            die(path, ln, "unknown kind %s", w1);
        if (t->nf == MAXF)
            die(path, ln, "too many fields");
        field *f = &t->f[t->nf];
        memset(f, 0, sizeof *f);
        snprintf(f->kind, sizeof f->kind, "%s", w1);
        char *rest = p + used;
        if (sscanf(rest, "%63s %n", w3, &used) < 1)
            die(path, ln, "field %s has no unit (use - for none)", w2);
        snprintf(f->unit, sizeof f->unit, "%s", w3);
        rest += used;
        /* Flags between the unit and the doc, in any order: summary, nonfinite. */
        for (;;) {
            if (!strncmp(rest, "summary ", 8) || !strcmp(rest, "summary")) {
                f->summary = 1;
                rest += strlen(rest) > 8 ? 8 : strlen(rest);
            } else if (!strncmp(rest, "nonfinite ", 10) || !strcmp(rest, "nonfinite")) {
                if (strcmp(w1, "f32") && strcmp(w1, "f64"))
                    die(path, ln, "nonfinite on %s field %s: only f32/f64 fields can hold NaN",
                        w1, w2);
                f->nonfinite = 1;
                rest += strlen(rest) > 10 ? 10 : strlen(rest);
            } else {
                break;
            }
        }
        snprintf(f->doc, sizeof f->doc, "%s", rest);
        char *br = strchr(w2, '[');
        if (br) {
            char *close = strchr(br, ']');
            if (!close)
                die(path, ln, "missing ] in %s", w2);
            *close = 0;
            *br = 0;
            snprintf(f->name, sizeof f->name, "%s", w2);
            parse_count(t, f, br + 1, path, ln);
        } else {
            snprintf(f->name, sizeof f->name, "%s", w2);
            if (!strcmp(w1, "char"))
                die(path, ln, "char field %s must be an array", w2);
        }
        t->nf++;
    }
    fclose(in);
    if (!t->name[0] || t->number <= 0 || t->number > 65535)
        die(path, 0, "no valid type line");
    if (t->nf == 0)
        die(path, 0, "no fields");
    for (int i = 0; i < ntypes - 1; i++)
        if (types[i].number == t->number || !strcmp(types[i].name, t->name))
            die(path, 0, "type %s %d clashes with %s", t->name, t->number, types[i].file);
}

static void cstr(FILE *o, const char *s)
{
    fputc('"', o);
    for (; *s; s++) {
        if (*s == '"' || *s == '\\')
            fputc('\\', o);
        fputc(*s, o);
    }
    fputc('"', o);
}

static int by_number(const void *a, const void *b)
{
    return ((const ftype *)a)->number - ((const ftype *)b)->number;
}

int main(int argc, char **argv)
{
    if (argc < 4) {
        fprintf(stderr, "Usage: schemagen OUT.h OUT.c SCHEMA.frame...\n");
        return 2;
    }
    for (int i = 3; i < argc; i++)
        parse_file(argv[i]);
    qsort(types, (size_t)ntypes, sizeof types[0], by_number);

    FILE *h = fopen(argv[1], "w"), *c = fopen(argv[2], "w");
    if (!h || !c)
        die(argv[1], 0, "cannot write outputs");
    fprintf(h, "/* Generated by tools/schemagen from schemas/NAME.frame. Do not edit. */\n"
               "#ifndef AVFACE_FRAME_SCHEMA_H\n#define AVFACE_FRAME_SCHEMA_H\n\n"
               "#include \"frame/frame.h\"\n#include \"frame/schema.h\"\n\n");
    fprintf(c, "/* Generated by tools/schemagen from schemas/NAME.frame. Do not edit. */\n"
               "#include \"frame_schema.h\"\n\n#include <stddef.h>\n#include <string.h>\n\n");
    for (int i = 0; i < ntypes; i++) {
        ftype *t = &types[i];
        fprintf(h, "/* %s (%s): %s */\n#define FRAME_%s %d\n", t->name, t->file, t->doc,
                t->name, t->number);
        fprintf(h, "typedef struct {\n");
        for (int j = 0; j < t->nf; j++) {
            field *f = &t->f[j];
            const char *ct = ctype_of(f->kind);
            if (f->shape == 0)
                fprintf(h, "    %s %s;", ct, f->name);
            else if (f->shape == 1)
                fprintf(h, "    %s %s[%u];", ct, f->name, f->fixed);
            else
                fprintf(h, "    %s *%s;", ct, f->name);
            fprintf(h, " /* %s: %s */\n", f->unit, f->doc);
        }
        fprintf(h, "} frame_%s_t;\n", t->lower);
        fprintf(h, "extern const schema_type_t schema_%s;\n", t->lower);
        fprintf(h,
                "/* Decode f (which must be of type FRAME_%s) into *o; arrays are malloc'd, free\n"
                " * them with frame_%s_release. 0 or a negative FRAME_E* code with err set. */\n"
                "static inline int frame_%s_decode(const frame_t *f, frame_%s_t *o, char *err, "
                "size_t errsz)\n{ return schema_decode(&schema_%s, f->payload, f->len, o, err, "
                "errsz); }\n",
                t->name, t->lower, t->lower, t->lower, t->lower);
        fprintf(h,
                "static inline void frame_%s_release(frame_%s_t *o) { schema_release(&schema_%s, "
                "o); }\n",
                t->lower, t->lower, t->lower);
        fprintf(h,
                "static inline int frame_%s_write(frame_writer_t *w, int64_t t_us, const "
                "frame_%s_t *o, char *err, size_t errsz)\n{ return schema_write(w, &schema_%s, "
                "t_us, o, err, errsz); }\n\n",
                t->lower, t->lower, t->lower);

        fprintf(c, "static const schema_field_t fields_%s[] = {\n", t->lower);
        for (int j = 0; j < t->nf; j++) {
            field *f = &t->f[j];
            fprintf(c, "    {");
            cstr(c, f->name);
            fprintf(c, ", %s, %d, %u, %d, {%d, %d, %d}, %u, offsetof(frame_%s_t, %s), ",
                    sk_of(f->kind), f->shape, f->fixed, f->nfac, f->fac[0], f->fac[1], f->fac[2],
                    f->shape == 2 ? f->cfac : 0, t->lower, f->name);
            cstr(c, f->unit);
            fprintf(c, ", %d, %d, ", f->summary, f->nonfinite);
            cstr(c, f->doc);
            fprintf(c, "},\n");
        }
        fprintf(c, "};\nconst schema_type_t schema_%s = {", t->lower);
        cstr(c, t->name);
        fprintf(c, ", %d, sizeof(frame_%s_t), %d, fields_%s, ", t->number, t->lower, t->nf,
                t->lower);
        cstr(c, t->doc);
        fprintf(c, "};\n\n");
    }
    fprintf(c, "const schema_type_t *const schema_all[] = {\n");
    for (int i = 0; i < ntypes; i++)
        fprintf(c, "    &schema_%s,\n", types[i].lower);
    fprintf(c, "    NULL,\n};\n\n");
    fprintf(c, "const schema_type_t *schema_by_type(uint16_t type)\n{\n"
               "    for (int i = 0; schema_all[i]; i++)\n"
               "        if (schema_all[i]->type == type)\n            return schema_all[i];\n"
               "    return NULL;\n}\n\n");
    fprintf(c, "const schema_type_t *schema_by_name(const char *name)\n{\n"
               "    for (int i = 0; schema_all[i]; i++)\n"
               "        if (!strcmp(schema_all[i]->name, name))\n            return schema_all[i];\n"
               "    return NULL;\n}\n");
    fprintf(h, "#endif\n");
    if (fclose(h) || fclose(c))
        die(argv[1], 0, "write failed");
    return 0;
}
