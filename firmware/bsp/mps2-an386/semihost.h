/// Arm semihosting calls of the QEMU board, used by its CAN port and its exit (never by
/// the firmware loop): files on the host and the exit status. Each traps to the debugger
/// or emulator with bkpt 0xab; on a board without a debugger attached they fault, so a
/// real port never calls them.
#ifndef SIXPOLE_BSP_SEMIHOST_H
#define SIXPOLE_BSP_SEMIHOST_H

#include <stddef.h>

/// Opens a host file: mode "r" (read) or "w" (write, truncate). Returns a handle >= 0
/// or -1.
int bsp_sh_open(const char *path, const char *mode);
/// Reads up to len bytes. Returns the number read (0 at the end of the file) or -1.
long bsp_sh_read(int handle, void *buf, size_t len);
/// Writes len bytes. Returns 0 or -1.
int bsp_sh_write(int handle, const void *buf, size_t len);
void bsp_sh_close(int handle);
/// The command line QEMU was given with -append, NUL-terminated in buf[len]. Returns 0
/// or -1.
int bsp_sh_cmdline(char *buf, size_t len);
/// Ends the emulation with this exit status. Does not return.
void bsp_sh_exit(int status);

#endif
