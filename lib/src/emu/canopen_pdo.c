/* PDOs and the SYNC consumer (CiA 301, 7.2.2 and 7.2.5). Synchronous RPDO data (types
 * 0..240) is latched and applied when the next SYNC arrives, so it acts from the first
 * step after that SYNC; synchronous TPDOs are sampled after that step, so the TPDOs
 * answering SYNC j carry the outputs of the step SYNC j started. Event-driven TPDOs
 * (254, 255) go out on steps that are multiples of their event timer, counted from step
 * 0, and, with an event timer of 0, whenever their data changed (no more often than the
 * inhibit time allows). */
#include "canopen.h"

void co_pdo_recompute(sp_co_pdo_t *p)
{
    unsigned bits = 0u;
    uint8_t i;

    for (i = 0; i < p->n_map; ++i) {
        bits += (unsigned)(p->map[i] & CO_MAP_BITS_MASK);
    }
    p->len = (uint8_t)(bits / EMU_BYTE_BITS);
}

static int valid(const sp_co_pdo_t *p)
{
    return (p->cob_id & CO_COB_INVALID) == 0u;
}

/* Writes the mapped objects of RPDO n from its data; a value outside its object's
 * range is counted and left out, the others still apply. */
static void unpack(sp_cia402_t *d, sp_co_pdo_t *p, const uint8_t *data)
{
    size_t at = 0u;
    uint8_t i;

    for (i = 0; i < p->n_map; ++i) {
        size_t len = (size_t)((p->map[i] & CO_MAP_BITS_MASK) / EMU_BYTE_BITS);
        if (co_write(d, (uint16_t)(p->map[i] >> CO_MAP_INDEX_SHIFT),
                     (uint8_t)(p->map[i] >> CO_MAP_SUB_SHIFT), data + at, len, 1) != 0u) {
            co_add(&d->counts.rpdo_rejected, 1u);
        }
        at += len;
    }
}

void co_rpdo_apply(sp_cia402_t *d, int n)
{
    sp_co_pdo_t *p = &d->rpdo[n];

    if (p->latched) {
        p->latched = 0u;
        unpack(d, p, p->data);
    }
}

sp_co_rx_t co_pdo_receive(sp_cia402_t *d, int n, const sp_can_frame_t *f)
{
    sp_co_pdo_t *p = &d->rpdo[n];
    uint8_t i;

    if (d->nmt != (uint8_t)sp_co_nmt_operational) {
        return sp_co_rx_bad_state;
    }
    if (f->len != p->len) {
        co_emcy(d, f->len < p->len ? CO_EMCY_PDO_SHORT : CO_EMCY_PDO_LONG);
        return sp_co_rx_wrong_length;
    }
    p->seen = 1u;
    p->age = 0u;
    if (p->type <= CO_TYPE_SYNC_MAX) {
        for (i = 0; i < p->len; ++i) {
            p->data[i] = f->data[i];
        }
        p->latched = 1u;
    } else {
        unpack(d, p, f->data);
    }
    return sp_co_rx_rpdo;
}

sp_co_rx_t co_sync_receive(sp_cia402_t *d, const sp_can_frame_t *f)
{
    int k;

    if (f->len > 1u) {
        return sp_co_rx_wrong_length;
    }
    if (d->nmt == (uint8_t)sp_co_nmt_stopped) {
        return sp_co_rx_bad_state;
    }
    d->sync_seen = 1u;
    d->sync_age = 0u;
    d->sync_due = 1u;
    for (k = 0; k < SP_CO_PDO_COUNT; ++k) {
        co_rpdo_apply(d, k);
    }
    return sp_co_rx_sync;
}

static int pack(const sp_cia402_t *d, const co_io_t *io, const sp_co_pdo_t *p, uint8_t *data)
{
    size_t at = 0u;
    uint8_t i;
    uint8_t buf[SP_CO_VALUE_MAX];

    for (i = 0; i < SP_CO_FRAME_LEN; ++i) {
        data[i] = 0u;
    }
    for (i = 0; i < p->n_map; ++i) {
        size_t len = 0u;
        size_t j;
        (void)co_read(d, io, (uint16_t)(p->map[i] >> CO_MAP_INDEX_SHIFT),
                      (uint8_t)(p->map[i] >> CO_MAP_SUB_SHIFT), buf, &len);
        for (j = 0; j < len && at < SP_CO_FRAME_LEN; ++j) {
            data[at++] = buf[j];
        }
    }
    return (int)at;
}

static size_t emit(sp_cia402_t *d, sp_co_pdo_t *p, const uint8_t *data, sp_can_frame_t *out,
                   size_t at, size_t out_len)
{
    size_t i;

    p->age = 0u;
    p->sent = 1u;
    for (i = 0; i < SP_CO_FRAME_LEN; ++i) {
        p->data[i] = data[i];
    }
    if (at >= out_len) {
        co_add(&d->counts.tx_dropped, 1u);
        return at;
    }
    out[at].id = p->cob_id & EMU_ID_STD_MAX;
    out[at].flags = 0u;
    out[at].len = p->len;
    for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
        out[at].data[i] = i < SP_CO_FRAME_LEN ? data[i] : 0u;
    }
    return at + 1u;
}

static int changed(const sp_co_pdo_t *p, const uint8_t *data)
{
    uint8_t i;

    if (!p->sent) {
        return 1;
    }
    for (i = 0; i < p->len; ++i) {
        if (p->data[i] != data[i]) {
            return 1;
        }
    }
    return 0;
}

size_t co_pdo_step(sp_cia402_t *d, const co_io_t *io, uint32_t k, sp_can_frame_t *out,
                   size_t at, size_t out_len)
{
    int sync = d->sync_due != 0u;
    int n;

    d->sync_due = 0u;
    if (d->nmt != (uint8_t)sp_co_nmt_operational) {
        return at;
    }
    for (n = 0; n < SP_CO_PDO_COUNT; ++n) {
        sp_co_pdo_t *p = &d->tpdo[n];
        uint8_t data[SP_CO_FRAME_LEN];
        if (!valid(p)) {
            continue;
        }
        if (p->age < UINT32_MAX) {
            p->age += 1u;
        }
        if (p->type <= CO_TYPE_SYNC_MAX) {
            if (!sync) {
                continue;
            }
            p->syncs = (uint8_t)(p->syncs + 1u);
            /* Type 0 (acyclic) has no event of its own here: it answers every SYNC. */
            if (p->type != 0u && p->syncs < p->type) {
                continue;
            }
            p->syncs = 0u;
            (void)pack(d, io, p, data);
            at = emit(d, p, data, out, at, out_len);
            continue;
        }
        if (p->type < CO_TYPE_EVENT) {
            continue;
        }
        (void)pack(d, io, p, data);
        if (p->event_ms > 0u) {
            uint32_t period = co_steps(d, CO_S_PER_MS * (double)p->event_ms);
            if (k % period == 0u) {
                at = emit(d, p, data, out, at, out_len);
            }
        } else if (changed(p, data) &&
                   p->age >= co_steps(d, CO_S_PER_100US * (double)p->inhibit_100us)) {
            at = emit(d, p, data, out, at, out_len);
        }
    }
    return at;
}
