/* Forced alignment of a known transcript on acoustic-model posteriors (paper Sec. 4.1: the
 * DNN's frame labels come from forced alignment, there by a GMM-HMM; here by the DNN itself,
 * iterated train -> align -> retrain).
 *
 * The transcript becomes a sequence of units (phones), each a left-to-right HMM of
 * ALIGN_STATES emitting states with a self-loop and a next transition and a minimum duration of
 * one frame per state. Silence units may be optional: the best path either passes through them
 * or skips them (between words, and at the utterance's ends). Viterbi runs in the log domain
 * over frame scores log posterior - log prior (a hybrid model's scaled likelihoods), with
 * optional beam pruning, and returns the best path as per-state segments.
 *
 * Memory: align_viterbi keeps one byte of back-pointer per (frame, state), i.e. T x 3 x units
 * bytes (10 s of speech at 100 frames/s with 120 phones: 360 kB), plus two score rows; it
 * refuses more than ALIGN_MAX_CELLS cells. Nothing is kept between calls.
 *
 * Everything here but align_text_words (lib/align/align_text.c, flite) is pure: no globals,
 * no I/O. Functions return 0 or a negative ALIGN_E* code and write a message into err. */
#ifndef AVFACE_ALIGN_H
#define AVFACE_ALIGN_H

#include <stddef.h>

#include "util/err.h"

#define ALIGN_STATES 3
#define ALIGN_MAX_CELLS (1u << 28) /* back-pointer bytes per utterance: 256 MiB */

/* lib/util/err.h's codes under this module's names. A too-short utterance and an unusable
 * transcript are both input that does not fit (AVF_EFORMAT); they come from different calls
 * (align_viterbi, align_text_*), so a caller still tells them apart. */
#define ALIGN_OK AVF_OK
#define ALIGN_EARG AVF_EARG           /* bad argument (sizes, probabilities, class map) */
#define ALIGN_ENOMEM AVF_ENOMEM
#define ALIGN_ETOOSHORT AVF_EFORMAT   /* fewer frames than the transcript's minimum duration */
#define ALIGN_EBEAM AVF_ESOLVE        /* the beam pruned every path to the end */
#define ALIGN_ETEXT AVF_EFORMAT       /* transcript has no words, or a phone outside the phone set */
#define ALIGN_ETOOBIG AVF_ETOOBIG     /* T x states over ALIGN_MAX_CELLS */

/* How silence enters the unit sequence. */
typedef enum {
    ALIGN_SIL_NONE = 0,     /* no silence unit */
    ALIGN_SIL_OPTIONAL = 1, /* a silence unit the path may skip */
    ALIGN_SIL_REQUIRED = 2, /* a silence unit of at least ALIGN_STATES frames */
} align_sil_t;

typedef struct {
    int phone;    /* avface phone id (lib/phone) */
    int optional; /* 1: the path may skip this unit (only silence units are built so) */
    int word;     /* index of the word it belongs to, -1 for silence */
} align_unit_t;

typedef struct {
    double self_loop; /* P(stay in a state), (0, 1); next = 1 - self_loop (default 0.6) */
    double sil_prob;  /* P(enter an optional silence) where one may be skipped (default 0.3) */
    double acoustic_scale; /* frame scores are multiplied by this (default 1) */
    double beam;      /* prune states scoring below the frame's best - beam; 0 = no pruning */
} align_config_t;

/* One state segment of the best path: frames [start, start + n_frames). */
typedef struct {
    int unit;  /* index into the unit sequence */
    int phone; /* avface phone id */
    int state; /* 1 .. ALIGN_STATES */
    int start;
    int n_frames;
} align_seg_t;

/* Prior source for align_scores. */
typedef enum {
    ALIGN_PRIOR_UNIFORM = 0, /* score = log posterior (+ constant) */
    ALIGN_PRIOR_GIVEN = 1,   /* prior[c] supplied by the caller */
    ALIGN_PRIOR_MEAN = 2,    /* the utterance's mean posterior per class */
} align_prior_t;

/* The defaults above. */
void align_config_default(align_config_t *cfg);

/* Words of a transcript as phones (paper Sec. 4.1: transcript -> phones by flite's lexicon
 * and letter-to-sound rules, after its text normalisation and post-lexical rules, so the
 * phones are the ones flite's own voices say). Writes every word's phones in order to
 * phones[0 .. *n_phones) and the number of phones of each word to word_len[0 .. *n_words);
 * flite's pauses are dropped (silence is the aligner's to place). Returns 0, ALIGN_ETEXT
 * (no words; a phone outside the phone set; a word over TTS_MAX_WORD bytes, lib/tts), or
 * ALIGN_ETOOBIG when more than cap_phones phones or cap_words words — or, checked before flite
 * runs, more than ALIGN_TEXT_BYTES_PER_PHONE bytes of text per allowed phone. Not thread-safe
 * (flite keeps global state). */
#define ALIGN_TEXT_BYTES_PER_PHONE 8
int align_text_words(const char *text, int *phones, size_t cap_phones, size_t *n_phones,
                     int *word_len, size_t cap_words, size_t *n_words, char *err,
                     size_t errsz);

/* Build the unit sequence: an edge silence (mode `ends`), the words' phones with a silence
 * of mode `between` between consecutive words, an edge silence. Writes up to cap units to
 * units[0 .. *n_units). Returns 0, ALIGN_EARG (no words, a zero-length word, cap too small). */
int align_units_build(const int *phones, const int *word_len, size_t n_words, align_sil_t ends,
                      align_sil_t between, align_unit_t *units, size_t cap, size_t *n_units,
                      char *err, size_t errsz);

/* Minimum frames a path through units needs: ALIGN_STATES per unit that is not optional. */
size_t align_min_frames(const align_unit_t *units, size_t n_units);

/* Frame scores from posteriors post[t * n_classes + c] (t < n_frames): scores[t * n_classes +
 * c] = log(max(post, floor)) - log(max(prior[c], floor)). prior is read only for
 * ALIGN_PRIOR_GIVEN; ALIGN_PRIOR_MEAN estimates it from post itself. floor > 0 keeps logs
 * finite (1e-10 is a good choice). scores is caller-owned, n_frames x n_classes. Returns 0 or
 * ALIGN_EARG (sizes zero, floor not positive, missing prior, a non-finite posterior). */
int align_scores(const float *post, size_t n_frames, size_t n_classes, align_prior_t mode,
                 const float *prior, double floor, float *scores, char *err, size_t errsz);

/* Viterbi forced alignment. scores: n_frames x n_classes (align_scores). class_of[phone *
 * ALIGN_STATES + state - 1] is the class whose score the state emits (several states may share
 * one class, e.g. whole-phone models), for every phone id the units use. Writes the best
 * path's state segments in time order to segs[0 .. *n_segs) (cap >= n_frames always
 * suffices); they tile [0, n_frames) exactly, every state of every unit on the path has at
 * least one frame, skipped optional units have none. *logprob (may be NULL) receives the
 * path's log score. Returns 0, ALIGN_EARG, ALIGN_ETOOSHORT (n_frames <
 * align_min_frames: the message says both), ALIGN_EBEAM, ALIGN_ETOOBIG, ALIGN_ENOMEM.
 * Time O(n_frames x states), memory as in the header comment; all of it freed on return. */
int align_viterbi(const float *scores, size_t n_frames, size_t n_classes, const int *class_of,
                  const align_unit_t *units, size_t n_units, const align_config_t *cfg,
                  align_seg_t *segs, size_t cap, size_t *n_segs, double *logprob, char *err,
                  size_t errsz);

/* dnn-align's transcripts (lib/align/transcripts.c; issue 12: its fuzz target reaches it):
 * lines of at most ALIGN_TRANSCRIPT_MAX bytes (what align_text_words can take for 4096
 * phones), read whole (util/textline). A line is refused, naming the file, the line and the
 * bytes (escaped: a message never holds raw bytes), when it is longer, has a NUL byte or a
 * control byte (tab and CR excepted: a CR ends the transcript, as before). */
#define ALIGN_TRANSCRIPT_MAX (ALIGN_TEXT_BYTES_PER_PHONE * 4096)
#include <stdio.h>
/* Read fp (to its end, not closed; path names it in messages) into *items[0 .. *n) (each
 * malloc'd, cut at its first CR; the array and strings the caller's): every line with a
 * non-blank byte (--text-file: the k-th such line for the k-th utterance), or with
 * first_only the first line alone, blank or not (--transcripts DIR: a file's transcript is
 * its first line). 0 (with *n 0 for a file without such a line: the caller words it), or
 * ALIGN_ETEXT "'PATH' line N: longer than 32768 bytes" / "...: a NUL byte" / "...: control
 * byte \xNN at byte K of 'TEXT'", AVF_EIO (read error), ALIGN_ENOMEM; *items NULL and *n
 * 0 on failure. */
int align_transcripts_read_fp(FILE *fp, const char *path, int first_only, char ***items,
                              size_t *n, char *err, size_t errsz);
/* Free what align_transcripts_read_fp returned. */
void align_transcripts_free(char **items, size_t n);

#endif
