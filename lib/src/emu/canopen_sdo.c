/* The SDO server (CiA 301, 7.2.4): expedited and segmented upload and download, and the
 * abort protocol. Block transfers are answered with "command specifier not valid". Every
 * request but the client's abort gets exactly one answer, so a client never waits for a
 * timeout. */
#include "canopen.h"

static void put_header(uint8_t *a, uint8_t cmd, uint16_t index, uint8_t sub)
{
    int i;

    a[0] = cmd;
    a[1] = (uint8_t)(index & 0xFFu);
    a[2] = (uint8_t)(index >> 8);
    a[3] = sub;
    for (i = 4; i < 8; ++i) {
        a[i] = 0u;
    }
}

static void put_abort(sp_cia402_t *d, uint8_t *a, uint16_t index, uint8_t sub, uint32_t code)
{
    put_header(a, 0x80u, index, sub);
    sp_can_put_u32(a + 4, code);
    d->sdo.active = 0u;
    d->last_abort = code;
    co_add(&d->counts.sdo_aborts, 1u);
}

static void initiate_upload(sp_cia402_t *d, const co_io_t *io, uint16_t index, uint8_t sub,
                            uint8_t *a)
{
    sp_co_sdo_t *s = &d->sdo;
    size_t len = 0u;
    size_t i;
    uint32_t abort = co_read(d, io, index, sub, s->buf, &len);

    if (abort != 0u) {
        put_abort(d, a, index, sub, abort);
        return;
    }
    if (len <= 4u && len > 0u) {
        put_header(a, (uint8_t)(0x43u | ((4u - (unsigned)len) << 2)), index, sub);
        for (i = 0; i < len; ++i) {
            a[4 + i] = s->buf[i];
        }
        s->active = 0u;
        return;
    }
    /* Segmented (also for an empty string, which an expedited answer cannot carry). */
    put_header(a, 0x41u, index, sub);
    sp_can_put_u32(a + 4, (uint32_t)len);
    s->active = 2u;
    s->toggle = 0u;
    s->index = index;
    s->sub = sub;
    s->size = (uint32_t)len;
    s->done = 0u;
}

static void upload_segment(sp_cia402_t *d, const uint8_t *req, uint8_t *a)
{
    sp_co_sdo_t *s = &d->sdo;
    uint8_t t = (uint8_t)((req[0] >> 4) & 1u);
    uint32_t left;
    uint32_t n;
    uint32_t i;

    if (s->active != 2u) {
        put_abort(d, a, s->index, s->sub, CO_ABORT_COMMAND);
        return;
    }
    if (t != s->toggle) {
        put_abort(d, a, s->index, s->sub, CO_ABORT_TOGGLE);
        return;
    }
    left = s->size - s->done;
    n = left < 7u ? left : 7u;
    a[0] = (uint8_t)(((unsigned)t << 4) | ((7u - n) << 1) | (left <= 7u ? 1u : 0u));
    /* The bytes after the last one the segment carries are sent as zeros. */
    for (i = 0; i < 7u; ++i) {
        /* n >= 1 here: the segment that reaches the size ends the transfer (active = 0
         * below), so a request that finds it active has bytes left; cppcheck does not
         * follow that across calls. */
        // cppcheck-suppress knownConditionTrueFalse
        a[1 + i] = i < n ? s->buf[s->done + i] : 0u;
    }
    s->done += n;
    s->toggle ^= 1u;
    if (s->done >= s->size) {
        s->active = 0u;
    }
}

static void initiate_download(sp_cia402_t *d, const uint8_t *req, uint16_t index, uint8_t sub,
                              uint8_t *a)
{
    sp_co_sdo_t *s = &d->sdo;
    unsigned expedited = (req[0] >> 1) & 1u;
    unsigned sized = req[0] & 1u;
    uint32_t abort = 0u;
    const co_row_t *r = co_find(d, index, sub, &abort);

    if (r == NULL) {
        put_abort(d, a, index, sub, abort);
        return;
    }
    if (r->access != sp_co_access_rw) {
        put_abort(d, a, index, sub, CO_ABORT_READ_ONLY);
        return;
    }
    if (expedited) {
        size_t len = sized ? 4u - ((req[0] >> 2) & 3u) : 4u;
        /* Without a size the client sends four bytes; a shorter object takes its own
         * length of them (CiA 301 leaves the unused bytes unspecified). */
        if (!sized && r->type != SP_CO_VISIBLE_STRING) {
            size_t obj = (r->type == SP_CO_UNSIGNED8 || r->type == SP_CO_INTEGER8) ? 1u
                         : (r->type == SP_CO_UNSIGNED16 || r->type == SP_CO_INTEGER16) ? 2u
                                                                                         : 4u;
            len = obj;
        }
        abort = co_write(d, index, sub, req + 4, len, 0);
        if (abort != 0u) {
            put_abort(d, a, index, sub, abort);
            return;
        }
        put_header(a, 0x60u, index, sub);
        s->active = 0u;
        return;
    }
    s->size_known = (uint8_t)sized;
    s->size = sized ? sp_can_get_u32(req + 4) : 0u;
    if (sized && s->size > SP_CO_VALUE_MAX) {
        put_abort(d, a, index, sub, CO_ABORT_LENGTH);
        return;
    }
    s->active = 1u;
    s->toggle = 0u;
    s->index = index;
    s->sub = sub;
    s->done = 0u;
    put_header(a, 0x60u, index, sub);
}

static void download_segment(sp_cia402_t *d, const uint8_t *req, uint8_t *a)
{
    sp_co_sdo_t *s = &d->sdo;
    uint8_t t = (uint8_t)((req[0] >> 4) & 1u);
    uint32_t n = 7u - ((req[0] >> 1) & 7u);
    uint32_t i;
    uint32_t abort;
    int i8;

    if (s->active != 1u) {
        put_abort(d, a, s->index, s->sub, CO_ABORT_COMMAND);
        return;
    }
    if (t != s->toggle) {
        put_abort(d, a, s->index, s->sub, CO_ABORT_TOGGLE);
        return;
    }
    if (s->done + n > SP_CO_VALUE_MAX || (s->size_known && s->done + n > s->size)) {
        put_abort(d, a, s->index, s->sub, CO_ABORT_LENGTH);
        return;
    }
    for (i = 0; i < n; ++i) {
        s->buf[s->done + i] = req[1 + i];
    }
    s->done += n;
    s->toggle ^= 1u;
    if ((req[0] & 1u) != 0u) {
        if (s->size_known && s->done != s->size) {
            put_abort(d, a, s->index, s->sub, CO_ABORT_LENGTH);
            return;
        }
        abort = co_write(d, s->index, s->sub, s->buf, s->done, 0);
        if (abort != 0u) {
            put_abort(d, a, s->index, s->sub, abort);
            return;
        }
        s->active = 0u;
    }
    for (i8 = 0; i8 < 8; ++i8) {
        a[i8] = 0u;
    }
    a[0] = (uint8_t)(0x20u | ((unsigned)t << 4));
}

int co_sdo_receive(sp_cia402_t *d, const co_io_t *io, const uint8_t *req, uint8_t *answer)
{
    uint8_t ccs = (uint8_t)(req[0] >> 5);
    uint16_t index = (uint16_t)(req[1] | (req[2] << 8));
    uint8_t sub = req[3];

    switch (ccs) {
    case 0u: download_segment(d, req, answer); break;
    case 1u: initiate_download(d, req, index, sub, answer); break;
    case 2u: initiate_upload(d, io, index, sub, answer); break;
    case 3u: upload_segment(d, req, answer); break;
    case 4u:
        /* The client aborts: drop the transfer; an abort is never answered. */
        d->sdo.active = 0u;
        return 0;
    default: put_abort(d, answer, index, sub, CO_ABORT_COMMAND); break;
    }
    return 1;
}
