#include <stdint.h>
#include <string.h>

#include "semihost.h"

enum {
    sh_open = 0x01,
    sh_close = 0x02,
    sh_write = 0x05,
    sh_read = 0x06,
    sh_get_cmdline = 0x15,
    sh_exit_extended = 0x20
};

static long call(uint32_t op, void *block)
{
    register uint32_t r0 __asm__("r0") = op;
    register void *r1 __asm__("r1") = block;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return (long)(int32_t)r0;
}

int bsp_sh_open(const char *path, const char *mode)
{
    /* Semihosting modes index fopen's table: 0 is "r", 4 is "w". */
    uint32_t block[3] = {(uint32_t)(uintptr_t)path, mode[0] == 'w' ? 4u : 0u,
                         (uint32_t)strlen(path)};
    return (int)call(sh_open, block);
}

long bsp_sh_read(int handle, void *buf, size_t len)
{
    uint32_t block[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)buf, (uint32_t)len};
    const long left = call(sh_read, block);
    /* The call returns how many bytes it did not read. */
    return left < 0 || (size_t)left > len ? -1 : (long)len - left;
}

int bsp_sh_write(int handle, const void *buf, size_t len)
{
    uint32_t block[3] = {(uint32_t)handle, (uint32_t)(uintptr_t)buf, (uint32_t)len};
    return call(sh_write, block) == 0 ? 0 : -1;
}

void bsp_sh_close(int handle)
{
    uint32_t block[1] = {(uint32_t)handle};
    (void)call(sh_close, block);
}

int bsp_sh_cmdline(char *buf, size_t len)
{
    uint32_t block[2] = {(uint32_t)(uintptr_t)buf, (uint32_t)len};
    return call(sh_get_cmdline, block) == 0 ? 0 : -1;
}

void bsp_sh_exit(int status)
{
    uint32_t block[2] = {0x20026u, (uint32_t)status};
    (void)call(sh_exit_extended, block);
    for (;;) {
    }
}
