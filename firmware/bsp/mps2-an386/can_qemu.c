/* The CAN port for QEMU's mps2-an386, which has no CAN controller. Through semihosting it
 * reads a script of received frames from a host file and records every sent frame in
 * another, both in the candump -L format that can-utils and python-can use:
 *
 *   qemu-system-arm -M mps2-an386 ... -kernel sixpole-firmware.elf \
 *       -append "commands.log outputs.log"
 *
 * A scripted frame stamped t seconds is received before the first step k with k T >= t,
 * so a frame stamped k T drives step k; the recording stamps each step's frames k T. The
 * replay therefore depends on step indices only, never on how fast QEMU runs, and the
 * program ends (exit status 0) after the step of the last scripted frame. A script that
 * cannot be read or parsed ends it with status 3. */
#include <stddef.h>
#include <stdint.h>

#include "can_port.h"
#include "semihost.h"

#define QP_SCRIPT_MAX (512u * 1024u)
#define QP_OUT_BUF 4096u
#define QP_BAD_SCRIPT 3

static char qp_script[QP_SCRIPT_MAX];
static size_t qp_script_len;
static size_t qp_pos;
static int qp_out = -1;
static char qp_outbuf[QP_OUT_BUF];
static size_t qp_outlen;
static uint64_t qp_step_ns;
static uint64_t qp_last_ns;
static uint32_t qp_sent_step;

static int qp_have_next;
static uint64_t qp_next_ns;
static sp_can_frame_t qp_next;

static int hex_digit(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    return -1;
}

static uint64_t parse_decimal(const char **p, int *digits)
{
    uint64_t v = 0;
    *digits = 0;
    while (**p >= '0' && **p <= '9') {
        v = 10u * v + (uint64_t)(**p - '0');
        ++*p;
        ++*digits;
    }
    return v;
}

/* One line "(SEC.USEC) IFACE ID#DATA" or "(SEC.USEC) IFACE ID##F DATA" (CAN FD). */
static int parse_line(const char *p, const char *end, uint64_t *ns, sp_can_frame_t *f)
{
    int digits = 0;
    if (p >= end || *p++ != '(') {
        return -1;
    }
    const uint64_t sec = parse_decimal(&p, &digits);
    if (digits == 0 || *p++ != '.') {
        return -1;
    }
    const uint64_t usec = parse_decimal(&p, &digits);
    if (digits != 6 || *p++ != ')' || *p++ != ' ') {
        return -1;
    }
    *ns = sec * 1000000000u + usec * 1000u;
    while (p < end && *p != ' ') {
        ++p;
    }
    if (p >= end) {
        return -1;
    }
    ++p;
    uint32_t id = 0;
    int id_digits = 0;
    for (int h; p < end && (h = hex_digit(*p)) >= 0; ++p, ++id_digits) {
        id = (id << 4) | (uint32_t)h;
    }
    if (id_digits == 0 || id_digits > 8 || p >= end || *p++ != '#') {
        return -1;
    }
    f->id = id;
    f->flags = id_digits > 3 ? SP_CAN_EXTENDED : 0u;
    if (p < end && *p == '#') {
        ++p;
        const int fd_flags = p < end ? hex_digit(*p++) : -1;
        if (fd_flags < 0) {
            return -1;
        }
        f->flags = (uint8_t)(f->flags | SP_CAN_FD | ((fd_flags & 1) ? SP_CAN_BRS : 0u));
    } else if (p < end && (*p == 'R' || *p == 'r')) {
        f->flags = (uint8_t)(f->flags | SP_CAN_REMOTE);
        f->len = 0;
        return 0;
    }
    uint8_t len = 0;
    while (p < end) {
        const int hi = hex_digit(p[0]);
        const int lo = p + 1 < end ? hex_digit(p[1]) : -1;
        if (hi < 0 || lo < 0 || len == SP_CAN_MAX_LEN) {
            return -1;
        }
        f->data[len++] = (uint8_t)(hi << 4 | lo);
        p += 2;
    }
    f->len = len;
    return 0;
}

/* Parses the next non-empty line into the look-ahead frame. */
static void advance(void)
{
    qp_have_next = 0;
    while (qp_pos < qp_script_len) {
        const char *line = qp_script + qp_pos;
        size_t n = 0;
        while (qp_pos + n < qp_script_len && line[n] != '\n') {
            ++n;
        }
        qp_pos += n + 1;
        size_t m = n;
        while (m > 0 && (line[m - 1] == '\r' || line[m - 1] == ' ')) {
            --m;
        }
        if (m == 0) {
            continue;
        }
        if (parse_line(line, line + m, &qp_next_ns, &qp_next) != 0) {
            bsp_sh_exit(QP_BAD_SCRIPT);
        }
        qp_have_next = 1;
        qp_last_ns = qp_next_ns;
        return;
    }
}

static void flush(void)
{
    if (qp_outlen > 0 && bsp_sh_write(qp_out, qp_outbuf, qp_outlen) != 0) {
        bsp_sh_exit(QP_BAD_SCRIPT);
    }
    qp_outlen = 0;
}

static void put(const char *s, size_t n)
{
    if (qp_outlen + n > QP_OUT_BUF) {
        flush();
    }
    for (size_t i = 0; i < n; ++i) {
        qp_outbuf[qp_outlen++] = s[i];
    }
}

static void put_hex(uint32_t v, int digits)
{
    static const char hex[] = "0123456789ABCDEF";
    char buf[8];
    for (int i = digits - 1; i >= 0; --i) {
        buf[i] = hex[v & 0xFu];
        v >>= 4;
    }
    put(buf, (size_t)digits);
}

static void put_decimal(uint64_t v, int width)
{
    char buf[20];
    int n = 0;
    do {
        buf[sizeof buf - 1 - (size_t)n++] = (char)('0' + (int)(v % 10u));
        v /= 10u;
    } while (v > 0 || n < width);
    put(buf + sizeof buf - (size_t)n, (size_t)n);
}

/* Splits "ELF COMMANDS OUTPUTS" in place; returns 0 when both files are named. */
static int split_cmdline(char *cmd, char **in, char **out)
{
    char *words[3] = {NULL, NULL, NULL};
    int count = 0;
    char *p = cmd;
    while (*p != '\0') {
        if (*p == ' ') {
            *p++ = '\0';
            continue;
        }
        if (count == 3) {
            return -1;
        }
        words[count++] = p;
        while (*p != '\0' && *p != ' ') {
            ++p;
        }
    }
    *in = words[1];
    *out = words[2];
    return count == 3 ? 0 : -1;
}

int fw_can_init(const sp_emu_config_t *cfg, long step_ns)
{
    (void)cfg;
    static char cmd[512];
    char *in = NULL;
    char *out = NULL;
    if (step_ns <= 0 || bsp_sh_cmdline(cmd, sizeof cmd) != 0 ||
        split_cmdline(cmd, &in, &out) != 0) {
        return -1;
    }
    qp_step_ns = (uint64_t)step_ns;
    const int h = bsp_sh_open(in, "r");
    if (h < 0) {
        return -1;
    }
    long got;
    while ((got = bsp_sh_read(h, qp_script + qp_script_len,
                             QP_SCRIPT_MAX - qp_script_len)) > 0) {
        qp_script_len += (size_t)got;
        if (qp_script_len == QP_SCRIPT_MAX) {
            bsp_sh_close(h);
            return -1;
        }
    }
    bsp_sh_close(h);
    if (got < 0) {
        return -1;
    }
    qp_out = bsp_sh_open(out, "w");
    if (qp_out < 0) {
        return -1;
    }
    advance();
    return 0;
}

int fw_can_receive(uint32_t step, sp_can_frame_t *frame)
{
    if (!qp_have_next || qp_next_ns > (uint64_t)step * qp_step_ns) {
        return 0;
    }
    *frame = qp_next;
    advance();
    return 1;
}

int fw_can_send(const sp_can_frame_t *frame)
{
    const uint64_t ns = (uint64_t)qp_sent_step * qp_step_ns;
    put("(", 1);
    put_decimal(ns / 1000000000u, 1);
    put(".", 1);
    put_decimal((ns % 1000000000u) / 1000u, 6);
    put(") can0 ", 7);
    put_hex(frame->id, (frame->flags & SP_CAN_EXTENDED) ? 8 : 3);
    put("#", 1);
    if (frame->flags & SP_CAN_FD) {
        put("#", 1);
        put_hex((frame->flags & SP_CAN_BRS) ? 1u : 0u, 1);
    }
    for (uint8_t i = 0; i < frame->len; ++i) {
        put_hex(frame->data[i], 2);
    }
    put("\n", 1);
    return 0;
}

int fw_can_continue(uint32_t next_step)
{
    qp_sent_step = next_step;
    if (qp_have_next || (uint64_t)next_step * qp_step_ns <= qp_last_ns) {
        return 1;
    }
    flush();
    bsp_sh_close(qp_out);
    return 0;
}
