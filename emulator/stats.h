/* Run statistics of the emulator: latency histograms and the stop summary. */
#ifndef SIXPOLE_EMU_STATS_H
#define SIXPOLE_EMU_STATS_H

#include <stdint.h>
#include <stdio.h>

/* Durations in ns, kept as a histogram so a run of any length costs fixed memory:
 * 100 ns bins below 1 ms, 10 us bins below 1 s, one bin above. Percentiles are exact to
 * the bin width. */
#define EMU_HIST_FINE 10000
#define EMU_HIST_COARSE 99900
#define EMU_HIST_BINS (EMU_HIST_FINE + EMU_HIST_COARSE + 1)

typedef struct {
    uint32_t *bins;     /* EMU_HIST_BINS counters */
    uint64_t count;
    int64_t max_ns;
} emu_hist_t;

int emu_hist_init(emu_hist_t *h);
void emu_hist_free(emu_hist_t *h);
void emu_hist_add(emu_hist_t *h, int64_t ns);
/* The q-quantile (0..1) in microseconds, 0 when empty. */
double emu_hist_quantile_us(const emu_hist_t *h, double q);

#endif
