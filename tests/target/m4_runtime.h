/// What test programs on the emulated Cortex-M4 may call besides newlib.
#ifndef SIXPOLE_M4_RUNTIME_H
#define SIXPOLE_M4_RUNTIME_H

/// Ends the program at once with `status` as QEMU's exit status (semihosting
/// SYS_EXIT_EXTENDED). Does not return.
void sp_m4_exit(int status);

/// SysTick's interrupt handler: weak, doing nothing unless a program defines it.
void sp_m4_systick(void);

#endif
