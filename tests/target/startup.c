/// Reset and fault handling for test programs on QEMU's mps2-an386 (Cortex-M4F). The
/// reset handler copies .data, enables the FPU and enters newlib's semihosting crt0
/// (_start), which zeroes .bss, runs constructors, calls main and exits with its status.
/// A fault ends the program through semihosting with status 70, so a crashing test fails
/// instead of hanging.
#include <stdint.h>

#include "m4_runtime.h"

extern uint32_t __data_load__;
extern uint32_t __data_start__;
extern uint32_t __data_end__;
extern uint32_t __stack;
extern void _start(void);

void sp_m4_reset(void);
void sp_m4_fault(void);
void sp_m4_ignore(void);

#define SP_M4_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define SP_M4_SEMIHOST_EXIT_EXTENDED 0x20u
#define SP_M4_ADP_STOPPED_APPLICATION_EXIT 0x20026u
#define SP_M4_FAULT_STATUS 70

void sp_m4_exit(int status)
{
    /* SYS_EXIT_EXTENDED carries the status; plain SYS_EXIT on 32-bit Arm cannot. */
    volatile uint32_t block[2];
    block[0] = SP_M4_ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)status;
    register uint32_t r0 __asm__("r0") = SP_M4_SEMIHOST_EXIT_EXTENDED;
    register volatile uint32_t *r1 __asm__("r1") = block;
    __asm__ volatile("bkpt 0xab" : : "r"(r0), "r"(r1) : "memory");
    for (;;) {
    }
}

void sp_m4_reset(void)
{
    /* Full access to CP10/CP11 before any floating-point instruction. */
    SP_M4_CPACR |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" : : : "memory");
    const volatile uint32_t *src = &__data_load__;
    for (volatile uint32_t *dst = &__data_start__; dst < &__data_end__; ++dst, ++src) {
        *dst = *src;
    }
    _start();
    sp_m4_exit(SP_M4_FAULT_STATUS);
}

void sp_m4_fault(void)
{
    sp_m4_exit(SP_M4_FAULT_STATUS);
}

void sp_m4_ignore(void)
{
}

/* A program that enables SysTick defines its own handler. */
void sp_m4_systick(void) __attribute__((weak, alias("sp_m4_ignore")));

typedef void (*sp_m4_vector_t)(void);

/* Stack, reset, NMI, HardFault, MemManage, BusFault, UsageFault, 4 reserved, SVCall,
 * DebugMonitor, reserved, PendSV, SysTick. */
__attribute__((section(".isr_vector"), used)) static const sp_m4_vector_t sp_m4_vectors[16] = {
    (sp_m4_vector_t)(uintptr_t)&__stack, sp_m4_reset, sp_m4_fault, sp_m4_fault,
    sp_m4_fault, sp_m4_fault, sp_m4_fault, 0, 0, 0, 0, sp_m4_fault, sp_m4_fault, 0,
    sp_m4_fault, sp_m4_systick,
};
