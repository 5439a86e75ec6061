/// The CAN driver interface of the firmware example: what a board port fills in. The
/// firmware loop (main.c) only calls these; the frames are the library's sp_can_frame_t,
/// so a port converts between them and its controller's mailboxes or message RAM.
///
/// can_qemu.c is the port for QEMU's mps2-an386, which has no CAN controller: it plays a
/// script of command frames and records every frame sent (see that file).
#ifndef SIXPOLE_FIRMWARE_CAN_PORT_H
#define SIXPOLE_FIRMWARE_CAN_PORT_H

#include <stdint.h>

#include "sixpole/emu.h"

/// Starts the controller for the profile (bit rate set by the board, classic or FD as
/// cfg->fd, acceptance filters for base_id .. base_id + SP_EMU_ID_SPAN - 1 with the
/// identifier width of cfg->extended). step_ns is the plant step. Called once, before the
/// step timer starts. Returns 0, or -1 when the controller cannot be started.
int fw_can_init(const sp_emu_config_t *cfg, long step_ns);

/// Takes the oldest received frame out of the receive queue. Returns 1 with *frame
/// filled, or 0 when the queue is empty; never blocks. `step` is the index of the step
/// about to run (a port that replays a recording uses it as the clock). Cost: O(1).
int fw_can_receive(uint32_t step, sp_can_frame_t *frame);

/// Queues one frame for transmission. Returns 0, or -1 when the transmit queue is full:
/// the frame is dropped (the loop counts it in STATUS). Never blocks. Cost: O(1).
int fw_can_send(const sp_can_frame_t *frame);

/// Called after each step's frames are queued, with the index of the next step. Returns 1
/// to go on; 0 ends the loop (a real board never does; the QEMU port does when its
/// script is over).
int fw_can_continue(uint32_t next_step);

#endif
