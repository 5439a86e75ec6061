#include <stdlib.h>
#include <string.h>

#include "stats.h"

int emu_hist_init(emu_hist_t *h)
{
    h->bins = calloc(EMU_HIST_BINS, sizeof *h->bins);
    h->count = 0;
    h->max_ns = 0;
    if (h->bins == NULL) {
        return -1;
    }
    /* calloc may hand out untouched pages; writing them now keeps the page faults out of
     * the timed loop. */
    memset(h->bins, 0, EMU_HIST_BINS * sizeof *h->bins);
    return 0;
}

void emu_hist_free(emu_hist_t *h)
{
    free(h->bins);
    h->bins = NULL;
}

static long bin_of(int64_t ns)
{
    if (ns < 0) {
        ns = 0;
    }
    if (ns < 1000000) {
        return (long)(ns / 100);
    }
    if (ns < 1000000000) {
        return EMU_HIST_FINE + (long)((ns - 1000000) / 10000);
    }
    return EMU_HIST_BINS - 1;
}

/* The upper edge of a bin, in ns, so a percentile never reads lower than the truth. */
static double bin_top_ns(long b)
{
    if (b < EMU_HIST_FINE) {
        return (double)(b + 1) * 100.0;
    }
    return 1.0e6 + (double)(b - EMU_HIST_FINE + 1) * 1.0e4;
}

void emu_hist_add(emu_hist_t *h, int64_t ns)
{
    const long b = bin_of(ns);
    if (h->bins[b] < UINT32_MAX) {
        h->bins[b]++;
    }
    h->count++;
    if (ns > h->max_ns) {
        h->max_ns = ns;
    }
}

double emu_hist_quantile_us(const emu_hist_t *h, double q)
{
    if (h->count == 0) {
        return 0.0;
    }
    const double target = q * (double)h->count;
    uint64_t seen = 0;
    for (long b = 0; b < EMU_HIST_BINS; ++b) {
        seen += h->bins[b];
        if ((double)seen >= target && seen > 0) {
            double top = b == EMU_HIST_BINS - 1 ? (double)h->max_ns : bin_top_ns(b);
            if (top > (double)h->max_ns) {
                top = (double)h->max_ns;
            }
            return top / 1000.0;
        }
    }
    return (double)h->max_ns / 1000.0;
}
