/* On QEMU the end of a program is the end of the emulation, with the program's status. */
#include "board.h"
#include "semihost.h"

void bsp_exit(int status)
{
    bsp_sh_exit(status);
}
