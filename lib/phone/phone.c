#include "phone.h"

#include <stdio.h>
#include <string.h>

static const char *const names[PHONE_COUNT] = {
    "sil", "aa", "ae", "ah", "ao", "aw", "ay", "b",  "ch", "d",  "dh", "eh", "er", "ey",
    "f",   "g",  "hh", "ih", "iy", "jh", "k",  "l",  "m",  "n",  "ng", "ow", "oy", "p",
    "r",   "s",  "sh", "t",  "th", "uh", "uw", "v",  "w",  "y",  "z",  "zh"};

const char *phoneset_name(int id) { return id >= 0 && id < PHONE_COUNT ? names[id] : NULL; }

int phoneset_id(const char *name)
{
    for (int i = 0; i < PHONE_COUNT; i++)
        if (!strcmp(names[i], name))
            return i;
    return -1;
}

int phoneset_from_flite(const char *sym)
{
    if (!strcmp(sym, "pau") || !strcmp(sym, "h#") || !strcmp(sym, "brth"))
        return PHONE_SIL;
    if (!strcmp(sym, "ax"))
        return phoneset_id("ah");
    return phoneset_id(sym);
}

int phoneset_is_vowel(int id)
{
    static const char *const v[] = {"aa", "ae", "ah", "ao", "aw", "ay", "eh", "er",
                                    "ey", "ih", "iy", "ow", "oy", "uh", "uw"};
    const char *n = phoneset_name(id);
    if (!n)
        return 0;
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        if (!strcmp(v[i], n))
            return 1;
    return 0;
}

/* espeak-ng English mnemonics -> one or two ARPAbet phones (space-separated), chosen to match
 * what the CMU lexicon (flite) says for the same words, so both engines label alike. */
static const struct {
    const char *sym, *phones;
} espeak_map[] = {
    /* pauses and liaison */
    {"_", "sil"}, {"_:", "sil"}, {"_!", "sil"}, {"_|", "sil"}, {";", "y"},
    /* consonants */
    {"p", "p"}, {"b", "b"}, {"t", "t"}, {"d", "d"}, {"k", "k"}, {"g", "g"}, {"f", "f"},
    {"v", "v"}, {"T", "th"}, {"D", "dh"}, {"s", "s"}, {"z", "z"}, {"S", "sh"}, {"Z", "zh"},
    {"h", "hh"}, {"tS", "ch"}, {"dZ", "jh"}, {"m", "m"}, {"n", "n"}, {"N", "ng"}, {"l", "l"},
    {"r", "r"}, {"w", "w"}, {"j", "y"}, {"x", "k"}, {"?", "t"}, {"t#", "t"}, {"t2", "t"},
    {"t[", "t"}, {"d[", "d"}, {"r-", "r"}, {"w#", "w"}, {"l/", "l"}, {"z#", "z"},
    {"n-", "ah n"}, {"@L", "ah l"}, {"m-", "ah m"},
    /* vowels (American values: lot = aa, bath = ae, nurse/letter = er) */
    {"a", "ae"}, {"aa", "ae"}, {"a#", "ah"}, {"A:", "aa"}, {"0", "aa"}, {"O2", "aa"},
    {"O:", "ao"}, {"O", "ao"}, {"V", "ah"}, {"@", "ah"}, {"@2", "ah"}, {"@5", "ah"},
    {"@-", "ah"}, {"3", "er"}, {"3:", "er"}, {"IR", "er"}, {"VR", "er"}, {"E", "eh"},
    {"e", "eh"}, {"eI", "ey"}, {"I", "ih"}, {"I#", "ih"}, {"I2", "ih"}, {"i", "iy"},
    {"i:", "iy"}, {"U", "uh"}, {"u:", "uw"}, {"aI", "ay"}, {"aI2", "ay"}, {"aU", "aw"},
    {"oU", "ow"}, {"o", "ow"}, {"OI", "oy"},
    /* r-coloured vowels and centring diphthongs */
    {"A@", "aa r"}, {"e@", "eh r"}, {"i@", "ih r"}, {"i@3", "ih r"}, {"U@", "uh r"},
    {"O@", "ao r"}, {"o@", "ao r"}, {"aI@", "ay er"}, {"aI3", "ay er"}, {"aU@", "aw er"},
};

static int espeak_lookup(const char *sym, int ids[2])
{
    for (size_t i = 0; i < sizeof espeak_map / sizeof espeak_map[0]; i++) {
        if (strcmp(espeak_map[i].sym, sym))
            continue;
        char buf[16];
        snprintf(buf, sizeof buf, "%s", espeak_map[i].phones);
        char *sp = strchr(buf, ' ');
        if (sp)
            *sp = 0;
        ids[0] = phoneset_id(buf);
        if (!sp)
            return 1;
        ids[1] = phoneset_id(sp + 1);
        return 2;
    }
    return -1;
}

int phoneset_from_espeak(const char *sym, int ids[2])
{
    int n = espeak_lookup(sym, ids);
    if (n > 0)
        return n;
    char base[16];
    snprintf(base, sizeof base, "%s", sym);
    size_t len = strlen(base);
    while (len > 1 && strchr("#235-/[;", base[len - 1]))
        base[--len] = 0;
    return strcmp(base, sym) ? espeak_lookup(base, ids) : -1;
}

int phoneset_class_name(int id, int state, char *buf, size_t n)
{
    if (n)
        buf[0] = 0;
    if (!phoneset_name(id) || state < 0 || state > PHONE_STATES)
        return -1;
    if (state)
        snprintf(buf, n, "%s_%d", names[id], state);
    else
        snprintf(buf, n, "%s", names[id]);
    return 0;
}

int phoneset_parse_class(const char *name, int *id, int *state)
{
    char base[8];
    size_t len = strlen(name);
    int st = 0;
    if (len >= 3 && name[len - 2] == '_' && name[len - 1] >= '1' &&
        name[len - 1] <= '0' + PHONE_STATES) {
        st = name[len - 1] - '0';
        len -= 2;
    }
    if (len >= sizeof base)
        return -1;
    memcpy(base, name, len);
    base[len] = 0;
    int ph = phoneset_id(base);
    if (ph < 0)
        return -1;
    *id = ph;
    *state = st;
    return 0;
}
