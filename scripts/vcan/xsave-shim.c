/* XSAVE shim for scripts/vcan-run's user-mode Linux sandbox, preloaded (LD_PRELOAD) into
 * the UML process only; scripts/vcan-run compiles it at run time (cc -O2 -shared -fPIC).
 *
 * UML 6.1 keeps 832 bytes of XSAVE state per task, but a host with AVX-512 or AMX wants
 * its full XSAVE size in PTRACE_SETREGSET and answers EFAULT to anything shorter, which
 * kills the guest's init at once. This shim keeps each task's full state beside UML's
 * short copy and completes every SETREGSET with it: GETREGSET fetches the full state,
 * hands UML its short prefix and remembers the rest under UML's buffer address;
 * SETREGSET merges UML's short copy (x87, SSE, AVX) into the remembered full state. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <elf.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/types.h>
#include <sys/uio.h>

#define XSTATE_MAX 65536
#define TABLE_LEN 4096
#define XSTATE_BV 512     /* offset of the header's XSTATE_BV in the standard format */
#define SHORT_MASK 7u     /* x87, SSE, AVX: what fits in the short copy */

typedef long (*ptrace_fn)(int, pid_t, void *, void *);
struct saved { const void *task_buf; unsigned char *full; size_t len; };
static struct saved table[TABLE_LEN];
static unsigned char scratch[XSTATE_MAX];

static struct saved *slot(const void *task_buf, int create)
{
    size_t h = ((uintptr_t)task_buf >> 4) % TABLE_LEN;
    for (size_t k = 0; k < TABLE_LEN; k++) {
        struct saved *s = &table[(h + k) % TABLE_LEN];
        if (s->task_buf == task_buf) return s;
        if (s->task_buf == NULL) {
            if (!create) return NULL;
            s->task_buf = task_buf;
            return s;
        }
    }
    return NULL;
}

long ptrace(enum __ptrace_request request, ...)
{
    static ptrace_fn real;
    va_list ap;
    va_start(ap, request);
    pid_t pid = va_arg(ap, pid_t);
    void *addr = va_arg(ap, void *);
    void *data = va_arg(ap, void *);
    va_end(ap);
    if (real == NULL) {
        /* POSIX makes dlsym's result a valid function pointer; ISO C cannot say so. */
        void *sym = dlsym(RTLD_NEXT, "ptrace");
        memcpy(&real, &sym, sizeof real);
    }
    if ((request != PTRACE_GETREGSET && request != PTRACE_SETREGSET) ||
        (uintptr_t)addr != NT_X86_XSTATE)
        return real((int)request, pid, addr, data);

    struct iovec *iov = data;
    struct iovec full = {scratch, sizeof scratch};
    if (request == PTRACE_GETREGSET) {
        if (real(PTRACE_GETREGSET, pid, addr, &full) < 0) return -1;
        if (full.iov_len <= iov->iov_len) return real(PTRACE_GETREGSET, pid, addr, iov);
        memcpy(iov->iov_base, scratch, iov->iov_len);
        struct saved *s = slot(iov->iov_base, 1);
        if (s != NULL) {
            if (s->len != full.iov_len) {
                free(s->full);
                s->full = malloc(full.iov_len);
                s->len = s->full != NULL ? full.iov_len : 0;
            }
            if (s->full != NULL) memcpy(s->full, scratch, full.iov_len);
        }
        return 0;
    }
    struct saved *s = slot(iov->iov_base, 0);
    if (s != NULL && s->full != NULL) {
        memcpy(scratch, s->full, s->len);
        full.iov_len = s->len;
    } else if (real(PTRACE_GETREGSET, pid, addr, &full) < 0) {
        return -1;
    }
    if (full.iov_len <= iov->iov_len || iov->iov_len < XSTATE_BV + 8)
        return real(PTRACE_SETREGSET, pid, addr, iov);
    uint64_t kept, given;
    memcpy(&kept, scratch + XSTATE_BV, 8);
    memcpy(&given, (unsigned char *)iov->iov_base + XSTATE_BV, 8);
    memcpy(scratch, iov->iov_base, iov->iov_len);
    given = (given & SHORT_MASK) | (kept & ~(uint64_t)SHORT_MASK);
    memcpy(scratch + XSTATE_BV, &given, 8);
    return real(PTRACE_SETREGSET, pid, addr, &full);
}
