#include "phone.h"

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
