/// The board the firmware example runs on: Arm's MPS2 with the AN386 Cortex-M4 image, as
/// QEMU models it (qemu-system-arm -M mps2-an386). A port to another board changes this
/// file, the linker script and the CAN port.
#ifndef SIXPOLE_FIRMWARE_BOARD_H
#define SIXPOLE_FIRMWARE_BOARD_H

#include <stdint.h>

/// Core clock, which also drives SysTick (CLKSOURCE = processor clock), in Hz.
#define FW_CORE_HZ 25000000u

/// SysTick registers (Armv7-M architecture, the same on every Cortex-M4).
#define FW_SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define FW_SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define FW_SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define FW_SYST_CSR_ENABLE 0x1u
#define FW_SYST_CSR_TICKINT 0x2u
#define FW_SYST_CSR_CLKSOURCE 0x4u
/// Largest SysTick reload value (24 bits).
#define FW_SYST_RELOAD_MAX 0x00FFFFFFu

#endif
