/* The avface phone set (schemas/phones.md): 39 ARPAbet phones + sil, lower case, in a fixed
 * order that acoustic models and viseme tables index. Engine symbols (flite's CMU phones,
 * espeak-ng's) map onto it here and nowhere else. */
#ifndef AVFACE_PHONE_H
#define AVFACE_PHONE_H

#include <stddef.h>
#include <stdint.h>

#define PHONE_COUNT 40
#define PHONE_SIL 0
/* A frame is silence when its PSPP silence element (the summed sil posteriors) is above this:
 * the paper's Sec. 5.3 rule (c^a = 0), used by lipregress (its --silence-threshold default),
 * dnn-pspp's and pspp-eval's speech/silence decisions. */
#define PHONE_SILENCE_THRESHOLD 0.4f

/* A LABEL frame resolved to the phone set: its start, duration, state (0 = the whole phone,
 * 1..3 an HMM state) and phone id. What dnn-align writes and dnn-train learns from. */
typedef struct {
    int64_t t_us;
    uint32_t dur, state;
    int phone;
} phone_label_t;

/* Name of phone id (0 .. PHONE_COUNT-1), or NULL. */
const char *phoneset_name(int id);
/* Id of an avface phone name, or -1. */
int phoneset_id(const char *name);
/* Map a flite (CMU lexicon) phone symbol to an avface phone id; -1 if unknown.
 * pau -> sil, ax -> ah; everything else is already ARPAbet. */
int phoneset_from_flite(const char *sym);
/* Map an espeak-ng phoneme mnemonic (its ASCII names, as espeakEVENT_PHONEME reports them for
 * the English voices) to one or two avface phone ids in ids[0..1]. Returns how many (1 or 2;
 * an r-coloured vowel like "A@" is aa + r, a syllabic consonant like "@L" is ah + l), or -1 if
 * the symbol is unknown. Pauses (_ _: _! _|) map to sil. A symbol not in the table is retried
 * without trailing modifier marks (# 2 3 5 - / [ ;), e.g. "t#" -> t, so nearby variants map to
 * their base phone; only a base that is unknown too gives -1. Table: schemas/phones.md. */
int phoneset_from_espeak(const char *sym, int ids[2]);
/* 1 for vowels and diphthongs. */
int phoneset_is_vowel(int id);

/* Acoustic model classes (schemas/acoustic-model.md, dnn-pspp --classes) are named PHONE_STATE
 * ("aa_1" .. "zh_3", PHONE_STATES HMM states per phone) or, for whole-phone models, PHONE. */
#define PHONE_STATES 3
/* The class name of phone id and state (1 .. PHONE_STATES; 0 = the whole phone, "aa") into
 * buf[0..n). Returns 0, or -1 for an id or state out of range (buf then ""). */
int phoneset_class_name(int id, int state, char *buf, size_t n);
/* Parse a class name: *id (phone id) and *state (1 .. PHONE_STATES, or 0 for a bare PHONE).
 * Returns 0, or -1 when name is neither PHONE nor PHONE_STATE of the phone set. The one parser
 * of class names: dnn-pspp (its sil states), dnn-align and pspp-eval (--classes / model). */
int phoneset_parse_class(const char *name, int *id, int *state);

#endif
