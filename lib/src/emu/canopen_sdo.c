/* The SDO server (CiA 301, 7.2.4): expedited and segmented upload and download, and the
 * abort protocol. Block transfers are answered with "command specifier not valid". Every
 * request but the client's abort gets exactly one answer, so a client never waits for a
 * timeout. */
#include "canopen.h"

/* An SDO frame (CiA 301, 7.2.4.3): the command byte, the multiplexer (index
 * little-endian, sub) and four data bytes; a segment's seven data bytes follow its
 * command byte. */
#define SDO_INDEX_AT 1
#define SDO_SUB_AT 3
#define SDO_DATA_AT 4
#define SDO_EXPEDITED_MAX 4u  /* data bytes of an initiate frame */
#define SDO_SEGMENT_MAX 7u    /* data bytes of a segment */
/* The command byte: the command specifier in bits 7..5, the toggle in bit 4; n, the
 * bytes that hold no data, in bits 3..2 of an initiate and 3..1 of a segment. */
#define SDO_CS_SHIFT 5
#define SDO_TOGGLE_SHIFT 4
#define SDO_INIT_N_SHIFT 2
#define SDO_INIT_N_MASK 3u
#define SDO_SEG_N_MASK 7u
/* The client's command specifiers. */
#define SDO_CCS_DOWNLOAD_SEGMENT 0u
#define SDO_CCS_INITIATE_DOWNLOAD 1u
#define SDO_CCS_INITIATE_UPLOAD 2u
#define SDO_CCS_UPLOAD_SEGMENT 3u
#define SDO_CCS_ABORT 4u
/* The server's command bytes. */
#define SDO_UPLOAD_EXPEDITED 0x43u  /* scs 2, e and s set; n is or-ed in */
#define SDO_UPLOAD_SEGMENTED 0x41u  /* scs 2, s set: the size follows */
#define SDO_DOWNLOAD_INITIATED 0x60u /* scs 3 */
#define SDO_SEGMENT_DOWNLOADED 0x20u /* scs 1; the toggle is or-ed in */
#define SDO_ABORT 0x80u             /* cs 4: the abort code follows */

static void put_header(uint8_t *a, uint8_t cmd, uint16_t index, uint8_t sub)
{
    int i;

    a[0] = cmd;
    a[SDO_INDEX_AT] = (uint8_t)(index & EMU_BYTE_MASK);
    a[SDO_INDEX_AT + 1] = (uint8_t)(index >> EMU_BYTE_BITS);
    a[SDO_SUB_AT] = sub;
    for (i = SDO_DATA_AT; i < SP_CO_FRAME_LEN; ++i) {
        a[i] = 0u;
    }
}

static void put_abort(sp_cia402_t *d, uint8_t *a, uint16_t index, uint8_t sub, uint32_t code)
{
    put_header(a, SDO_ABORT, index, sub);
    sp_can_put_u32(a + SDO_DATA_AT, code);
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
    if (len <= SDO_EXPEDITED_MAX && len > 0u) {
        put_header(a,
                   (uint8_t)(SDO_UPLOAD_EXPEDITED |
                             ((SDO_EXPEDITED_MAX - (unsigned)len) << SDO_INIT_N_SHIFT)),
                   index, sub);
        for (i = 0; i < len; ++i) {
            a[SDO_DATA_AT + i] = s->buf[i];
        }
        s->active = 0u;
        return;
    }
    /* Segmented (also for an empty string, which an expedited answer cannot carry). */
    put_header(a, SDO_UPLOAD_SEGMENTED, index, sub);
    sp_can_put_u32(a + SDO_DATA_AT, (uint32_t)len);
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
    uint8_t t = (uint8_t)((req[0] >> SDO_TOGGLE_SHIFT) & 1u);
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
    n = left < SDO_SEGMENT_MAX ? left : SDO_SEGMENT_MAX;
    a[0] = (uint8_t)(((unsigned)t << SDO_TOGGLE_SHIFT) | ((SDO_SEGMENT_MAX - n) << 1) |
                     (left <= SDO_SEGMENT_MAX ? 1u : 0u));
    /* The bytes after the last one the segment carries are sent as zeros. */
    for (i = 0; i < SDO_SEGMENT_MAX; ++i) {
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
        size_t len = sized ? SDO_EXPEDITED_MAX - ((req[0] >> SDO_INIT_N_SHIFT) & SDO_INIT_N_MASK)
                           : SDO_EXPEDITED_MAX;
        /* Without a size the client sends four bytes; a shorter object takes its own
         * length of them (CiA 301 leaves the unused bytes unspecified). */
        if (!sized && r->type != SP_CO_VISIBLE_STRING) {
            size_t obj = EMU_U32_BYTES;
            if (r->type == SP_CO_UNSIGNED8 || r->type == SP_CO_INTEGER8) {
                obj = 1u;
            } else if (r->type == SP_CO_UNSIGNED16 || r->type == SP_CO_INTEGER16) {
                obj = 2u;
            }
            len = obj;
        }
        abort = co_write(d, index, sub, req + SDO_DATA_AT, len, 0);
        if (abort != 0u) {
            put_abort(d, a, index, sub, abort);
            return;
        }
        put_header(a, SDO_DOWNLOAD_INITIATED, index, sub);
        s->active = 0u;
        return;
    }
    s->size_known = (uint8_t)sized;
    s->size = sized ? sp_can_get_u32(req + SDO_DATA_AT) : 0u;
    if (sized && s->size > SP_CO_VALUE_MAX) {
        put_abort(d, a, index, sub, CO_ABORT_LENGTH);
        return;
    }
    s->active = 1u;
    s->toggle = 0u;
    s->index = index;
    s->sub = sub;
    s->done = 0u;
    put_header(a, SDO_DOWNLOAD_INITIATED, index, sub);
}

static void download_segment(sp_cia402_t *d, const uint8_t *req, uint8_t *a)
{
    sp_co_sdo_t *s = &d->sdo;
    uint8_t t = (uint8_t)((req[0] >> SDO_TOGGLE_SHIFT) & 1u);
    uint32_t n = SDO_SEGMENT_MAX - ((req[0] >> 1) & SDO_SEG_N_MASK);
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
    for (i8 = 0; i8 < SP_CO_FRAME_LEN; ++i8) {
        a[i8] = 0u;
    }
    a[0] = (uint8_t)(SDO_SEGMENT_DOWNLOADED | ((unsigned)t << SDO_TOGGLE_SHIFT));
}

int co_sdo_receive(sp_cia402_t *d, const co_io_t *io, const uint8_t *req, uint8_t *answer)
{
    uint8_t ccs = (uint8_t)(req[0] >> SDO_CS_SHIFT);
    uint16_t index = (uint16_t)(req[SDO_INDEX_AT] | (req[SDO_INDEX_AT + 1] << EMU_BYTE_BITS));
    uint8_t sub = req[SDO_SUB_AT];

    switch (ccs) {
    case SDO_CCS_DOWNLOAD_SEGMENT: download_segment(d, req, answer); break;
    case SDO_CCS_INITIATE_DOWNLOAD: initiate_download(d, req, index, sub, answer); break;
    case SDO_CCS_INITIATE_UPLOAD: initiate_upload(d, io, index, sub, answer); break;
    case SDO_CCS_UPLOAD_SEGMENT: upload_segment(d, req, answer); break;
    case SDO_CCS_ABORT:
        /* The client aborts: drop the transfer; an abort is never answered. */
        d->sdo.active = 0u;
        return 0;
    default: put_abort(d, answer, index, sub, CO_ABORT_COMMAND); break;
    }
    return 1;
}
