/* The Linux side of the frames: struct can_frame / canfd_frame <-> sp_can_frame_t. */
#include <errno.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/raw.h>
#include <stdint.h>
#include <net/if.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "socketcan.h"

int can_socket_open(can_socket_t *s, const char *ifname, int fd, char *err, size_t err_len)
{
    memset(s, 0, sizeof *s);
    s->fd = -1;
    snprintf(s->ifname, sizeof s->ifname, "%s", ifname);

    int sock = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (sock < 0) {
        if (errno == EAFNOSUPPORT) {
            snprintf(err, err_len, "this kernel has no CAN support (run under scripts/vcan-run)");
        } else {
            snprintf(err, err_len, "socket(PF_CAN, SOCK_RAW, CAN_RAW): %s", strerror(errno));
        }
        return -1;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", ifname);
    if (ioctl(sock, SIOCGIFINDEX, &ifr) < 0) {
        snprintf(err, err_len,
                 "no CAN interface '%s' (create one: ip link add dev %s type vcan && "
                 "ip link set up %s)",
                 ifname, ifname, ifname);
        close(sock);
        return -1;
    }
    const int ifindex = ifr.ifr_ifindex;
    if (fd) {
        if (ioctl(sock, SIOCGIFMTU, &ifr) < 0 || ifr.ifr_mtu != (int)CANFD_MTU) {
            snprintf(err, err_len,
                     "interface '%s' is not CAN FD capable (MTU %d, need %d: ip link set %s "
                     "mtu 72, or set can.fd: false)",
                     ifname, ifr.ifr_mtu, (int)CANFD_MTU, ifname);
            close(sock);
            return -1;
        }
        const int on = 1;
        if (setsockopt(sock, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) < 0) {
            snprintf(err, err_len, "CAN FD frames on '%s': %s", ifname, strerror(errno));
            close(sock);
            return -1;
        }
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (bind(sock, (struct sockaddr *)&addr, sizeof addr) < 0) {
        snprintf(err, err_len, "bind to '%s': %s", ifname, strerror(errno));
        close(sock);
        return -1;
    }
    /* Kernel receive stamps come with each frame, so timing a reply costs no extra system
     * call before the reply is sent. */
    const int on_stamp = 1;
    (void)setsockopt(sock, SOL_SOCKET, SO_TIMESTAMPNS, &on_stamp, sizeof on_stamp);
    /* A larger receive queue rides out a flood while a step runs; the kernel caps it at
     * net.core.rmem_max, which is fine: this is headroom, not a requirement. */
    const int rcvbuf = 1 << 20;
    (void)setsockopt(sock, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    const int flags = fcntl(sock, F_GETFL, 0);
    if (flags < 0 || fcntl(sock, F_SETFL, flags | O_NONBLOCK) < 0) {
        snprintf(err, err_len, "non-blocking socket on '%s': %s", ifname, strerror(errno));
        close(sock);
        return -1;
    }
    s->fd = sock;
    s->can_fd = fd;
    return 0;
}

void can_socket_close(can_socket_t *s)
{
    if (s->fd >= 0) {
        close(s->fd);
        s->fd = -1;
    }
}

int64_t can_realtime_ns(void)
{
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    return (int64_t)now.tv_sec * 1000000000LL + now.tv_nsec;
}

int can_socket_read(can_socket_t *s, sp_can_frame_t *frame, int64_t *stamp_ns)
{
    struct canfd_frame cf;
    struct iovec iov = {&cf, sizeof cf};
    union {
        char buf[CMSG_SPACE(sizeof(struct timespec))];
        struct cmsghdr align;
    } control;
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control.buf;
    msg.msg_controllen = sizeof control.buf;
    const ssize_t got = recvmsg(s->fd, &msg, MSG_DONTWAIT);
    if (got < 0) {
        return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -1;
    }
    *stamp_ns = 0;
    for (struct cmsghdr *c = CMSG_FIRSTHDR(&msg); c != NULL; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMPNS) {
            struct timespec ts;
            memcpy(&ts, CMSG_DATA(c), sizeof ts);
            *stamp_ns = (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
        }
    }
    memset(frame, 0, sizeof *frame);
    if (got == (ssize_t)CANFD_MTU) {
        frame->flags |= SP_CAN_FD;
        if (cf.flags & CANFD_BRS) {
            frame->flags |= SP_CAN_BRS;
        }
    } else if (got != (ssize_t)CAN_MTU) {
        /* Not a frame of either size: report it as a zero-length frame, which the core
         * rejects and counts. */
        frame->len = 0;
        return 1;
    }
    if (cf.can_id & CAN_EFF_FLAG) {
        frame->flags |= SP_CAN_EXTENDED;
        frame->id = cf.can_id & CAN_EFF_MASK;
    } else {
        frame->id = cf.can_id & CAN_SFF_MASK;
    }
    if (cf.can_id & CAN_RTR_FLAG) {
        frame->flags |= SP_CAN_REMOTE;
    }
    const size_t max = (frame->flags & SP_CAN_FD) ? CANFD_MAX_DLEN : CAN_MAX_DLEN;
    frame->len = (uint8_t)(cf.len > max ? max : cf.len);
    memcpy(frame->data, cf.data, frame->len);
    return 1;
}

size_t can_socket_send(can_socket_t *s, const sp_can_frame_t *frames, size_t n, int *why)
{
    struct canfd_frame cf[CAN_SOCKET_BATCH];
    struct iovec iov[CAN_SOCKET_BATCH];
    struct mmsghdr msgs[CAN_SOCKET_BATCH];
    if (n > CAN_SOCKET_BATCH) {
        n = CAN_SOCKET_BATCH;
    }
    memset(msgs, 0, n * sizeof msgs[0]);
    for (size_t i = 0; i < n; ++i) {
        const sp_can_frame_t *f = &frames[i];
        memset(&cf[i], 0, sizeof cf[i]);
        cf[i].can_id = (f->flags & SP_CAN_EXTENDED) ? ((f->id & CAN_EFF_MASK) | CAN_EFF_FLAG)
                                                    : (f->id & CAN_SFF_MASK);
        cf[i].len = f->len;
        memcpy(cf[i].data, f->data, f->len);
        iov[i].iov_base = &cf[i];
        iov[i].iov_len = CAN_MTU;
        if (f->flags & SP_CAN_FD) {
            iov[i].iov_len = CANFD_MTU;
            cf[i].flags = (f->flags & SP_CAN_BRS) ? CANFD_BRS : 0;
        }
        msgs[i].msg_hdr.msg_iov = &iov[i];
        msgs[i].msg_hdr.msg_iovlen = 1;
    }
    *why = 0;
    if (n == 0) {
        return 0;
    }
    /* One call for the whole step: on an emulated kernel every system call is expensive,
     * and on a real one this keeps the frames of a step back to back. */
    const int sent = sendmmsg(s->fd, msgs, (unsigned)n, MSG_DONTWAIT);
    if (sent < 0) {
        *why = (errno == ENOBUFS || errno == EAGAIN || errno == EWOULDBLOCK) ? 1 : -1;
        return 0;
    }
    if ((size_t)sent < n) {
        /* sendmmsg stops at the first frame that fails and keeps its error for the next
         * call; a full queue is by far the likely cause, and is what a retry handles. */
        *why = 1;
    }
    return (size_t)sent;
}

void can_log_frame(FILE *log, const char *ifname, const sp_can_frame_t *frame,
                   int64_t stamp_ns)
{
    const int64_t t = stamp_ns != 0 ? stamp_ns : can_realtime_ns();
    fprintf(log, "(%lld.%06lld) %s ", (long long)(t / 1000000000LL),
            (long long)(t % 1000000000LL / 1000LL), ifname);
    if (frame->flags & SP_CAN_EXTENDED) {
        fprintf(log, "%08lX", (unsigned long)frame->id);
    } else {
        fprintf(log, "%03lX", (unsigned long)frame->id);
    }
    if (frame->flags & SP_CAN_FD) {
        fprintf(log, "##%X", (frame->flags & SP_CAN_BRS) ? 1u : 0u);
    } else if (frame->flags & SP_CAN_REMOTE) {
        fputs("#R\n", log);
        return;
    } else {
        fputc('#', log);
    }
    for (int i = 0; i < frame->len; ++i) {
        fprintf(log, "%02X", frame->data[i]);
    }
    fputc('\n', log);
}
