/* The entry of programs linked without a C runtime (-nostartfiles: the firmware), which
 * startup.c's reset handler calls with .data and .bss in place: main's status goes to
 * the board's end. */
#include "board.h"

int main(void);
void _start(void);

void _start(void)
{
    bsp_exit(main());
}
