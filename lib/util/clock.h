/* Clocks for timing figures and pacing: one place for clock_gettime.
 *
 * Wall time is CLOCK_MONOTONIC (never steps back with the system clock), CPU time is the
 * process's or the calling thread's. None of these can fail on Linux for these clocks, so they
 * return the value directly. */
#ifndef AVF_UTIL_CLOCK_H
#define AVF_UTIL_CLOCK_H

#include <stdint.h>

double avf_wall_s(void);       /* monotonic wall time, seconds */
double avf_wall_ms(void);      /* the same, milliseconds */
int64_t avf_wall_us(void);     /* the same, microseconds */
int64_t avf_wall_ns(void);     /* the same, nanoseconds */
double avf_cpu_s(void);        /* CPU time of the whole process, seconds */
double avf_thread_cpu_s(void); /* CPU time of the calling thread, seconds */

#endif
