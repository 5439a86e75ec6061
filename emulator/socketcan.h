/* SocketCAN raw sockets for the emulator: non-blocking receive and send of the core's
 * frames, and the candump -L log format. */
#ifndef SIXPOLE_EMU_SOCKETCAN_H
#define SIXPOLE_EMU_SOCKETCAN_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "sixpole/emu.h"

typedef struct {
    int fd;
    int can_fd;        /* CAN FD frames enabled */
    char ifname[16];
} can_socket_t;

/* Opens a raw socket bound to ifname, non-blocking, with CAN FD frames when fd is set.
 * Returns 0, or -1 with one line in err saying what is missing (no CAN in the kernel,
 * no such interface, interface not FD capable). */
int can_socket_open(can_socket_t *s, const char *ifname, int fd, char *err, size_t err_len);
void can_socket_close(can_socket_t *s);

/* Reads one frame without blocking. Returns 1 with *frame set and *stamp_ns the kernel's
 * receive time (CLOCK_REALTIME, ns; 0 when the kernel gave none), 0 when the queue is
 * empty, -1 on an error other than an empty queue (errno set). */
int can_socket_read(can_socket_t *s, sp_can_frame_t *frame, int64_t *stamp_ns);

/* CLOCK_REALTIME in ns, the clock of the receive stamps and of the log. */
int64_t can_realtime_ns(void);

/* Sends frames[0..n) without blocking, in one system call (sendmmsg). Returns the number
 * of frames sent from the front; when that is less than n, *why says why the next one was
 * not: 1 the transmit queue is full (ENOBUFS or EAGAIN: retry or drop), -1 another error
 * (errno set). n is at most CAN_SOCKET_BATCH. */
#define CAN_SOCKET_BATCH 128
size_t can_socket_send(can_socket_t *s, const sp_can_frame_t *frames, size_t n, int *why);

/* One line of a candump -L log: "(seconds.micro) IFNAME ID#DATA", stamped at stamp_ns
 * (CLOCK_REALTIME) or, when 0, now. */
void can_log_frame(FILE *log, const char *ifname, const sp_can_frame_t *frame,
                   int64_t stamp_ns);

#endif
