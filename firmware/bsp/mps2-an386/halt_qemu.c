/* On QEMU the end of the firmware is the end of the emulation, with main's status. */
#include "semihost.h"

void fw_halt(int status);

void fw_halt(int status)
{
    fw_sh_exit(status);
}
