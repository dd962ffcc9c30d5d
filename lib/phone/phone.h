/* The avface phone set (schemas/phones.md): 39 ARPAbet phones + sil, lower case, in a fixed
 * order that acoustic models and viseme tables index. Engine symbols (flite's CMU phones,
 * espeak-ng's) map onto it here and nowhere else. */
#ifndef AVFACE_PHONE_H
#define AVFACE_PHONE_H

#define PHONE_COUNT 40
#define PHONE_SIL 0

/* Name of phone id (0 .. PHONE_COUNT-1), or NULL. */
const char *phoneset_name(int id);
/* Id of an avface phone name, or -1. */
int phoneset_id(const char *name);
/* Map a flite (CMU lexicon) phone symbol to an avface phone id; -1 if unknown.
 * pau -> sil, ax -> ah; everything else is already ARPAbet. */
int phoneset_from_flite(const char *sym);
/* 1 for vowels and diphthongs. */
int phoneset_is_vowel(int id);

#endif
