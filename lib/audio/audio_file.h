/* Audio file source: any file libsndfile reads (WAV, FLAC, ...), any sample rate and channel
 * count, delivered as 16 kHz mono float chunks — the AUDIO frame format of the pipe.
 * Downmix averages the channels (or picks one); resampling is libsoxr's streaming
 * high-quality resampler, so memory stays flat however long the file is. */
#ifndef AVFACE_AUDIO_FILE_H
#define AVFACE_AUDIO_FILE_H

#include <stddef.h>
#include <stdint.h>

#define AUDIO_PIPE_RATE 16000
#define AUDIO_MAX_ABS_SAMPLE 1000.0f /* larger |sample| = corrupt file */

typedef struct audio_file audio_file_t;

typedef struct {
    int channel; /* -1 = average all channels, else 0-based channel to take */
} audio_file_opts_t;

/* Open path ("-" = stdin). Returns NULL on failure with the reason in err. */
audio_file_t *audio_file_open(const char *path, const audio_file_opts_t *opts, char *err,
                              size_t errsz);
/* Open an in-memory file (the bytes must outlive the handle). For fuzzing and tests. */
audio_file_t *audio_file_open_memory(const void *data, size_t len, const audio_file_opts_t *opts,
                                     char *err, size_t errsz);
void audio_file_close(audio_file_t *a);

/* Read up to max 16 kHz mono samples into out. Returns the number read (0 at the end, after
 * the resampler has been drained), or -1 with the reason in err: a read error, or a NaN, infinite
 * or absurdly large (> AUDIO_MAX_ABS_SAMPLE) sample in the source (reported with its source sample index). */
long audio_file_read(audio_file_t *a, float *out, size_t max, char *err, size_t errsz);

#endif
