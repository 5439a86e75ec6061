/* Shared by the emulator codec and core: an empty frame of the profile at one offset. */
#ifndef SIXPOLE_EMU_FRAME_H
#define SIXPOLE_EMU_FRAME_H

#include "sixpole/emu.h"

/* The byte-level vocabulary of every profile's frames: fields are little-endian bytes,
 * identifiers 11 or 29 bits. */
#define EMU_BYTE_BITS 8           /* the shift from one byte of a field to the next */
#define EMU_BYTE_MASK 0xFFu       /* one byte of a wider value */
#define EMU_U32_BYTES 4u          /* a 32-bit field (float32, int32, uint32) */
#define EMU_ID_STD_MAX 0x7FFu     /* largest 11-bit identifier */
#define EMU_ID_EXT_MAX 0x1FFFFFFFu /* largest 29-bit identifier */

/* Identifier, flags of the profile (29-bit, FD with bit rate switch), the standard 8-byte
 * length and all data bytes zero, so reserved bytes go out as zero. */
static inline void emu_frame_start(const sp_emu_config_t *cfg, unsigned offset,
                                   sp_can_frame_t *frame)
{
    size_t i;

    frame->id = cfg->base_id + (uint32_t)offset;
    frame->flags = (uint8_t)((cfg->extended ? SP_CAN_EXTENDED : 0u) |
                             (cfg->fd ? (SP_CAN_FD | SP_CAN_BRS) : 0u));
    frame->len = SP_EMU_FRAME_LEN;
    for (i = 0; i < SP_CAN_MAX_LEN; ++i) {
        frame->data[i] = 0u;
    }
}

#endif
