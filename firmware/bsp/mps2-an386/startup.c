/* Reset and fault vectors on the Cortex-M4F. Reset enables the FPU before any
 * floating-point instruction, copies .data, zeroes .bss and calls _start: newlib's crt0
 * for programs linked with its semihosting runtime (the tests and bench/m4; it runs the
 * constructors, passes QEMU's -append as argv and exits with main's status), or
 * start_bare.c's for programs without a C runtime (the firmware). Zeroing .bss here as
 * well costs a loop and lets both entries assume it. */
#include <stdint.h>

#include "board.h"

extern uint32_t __data_load__;
extern uint32_t __data_start__;
extern uint32_t __data_end__;
extern uint32_t __bss_start__;
extern uint32_t __bss_end__;
extern uint32_t __stack;

extern void _start(void);
void bsp_reset(void);
void bsp_fault(void);
void bsp_ignore(void);

#define BSP_CPACR (*(volatile uint32_t *)0xE000ED88u)

void bsp_reset(void)
{
    /* Full access to CP10/CP11. */
    BSP_CPACR |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" : : : "memory");
    const volatile uint32_t *src = &__data_load__;
    /* The linker script's section bounds: the start and end of one region each. */
    // cppcheck-suppress comparePointers
    for (volatile uint32_t *dst = &__data_start__; dst < &__data_end__; ++dst, ++src) {
        *dst = *src;
    }
    // cppcheck-suppress comparePointers
    for (volatile uint32_t *dst = &__bss_start__; dst < &__bss_end__; ++dst) {
        *dst = 0u;
    }
    _start();
    bsp_exit(BSP_FAULT_STATUS);
}

void bsp_fault(void)
{
    bsp_exit(BSP_FAULT_STATUS);
}

void bsp_ignore(void)
{
}

void bsp_systick(void) __attribute__((weak, alias("bsp_ignore")));

typedef void (*bsp_vector_t)(void);

/* Stack, reset, NMI, HardFault, MemManage, BusFault, UsageFault, 4 reserved, SVCall,
 * DebugMonitor, reserved, PendSV, SysTick. */
__attribute__((section(".isr_vector"), used)) static const bsp_vector_t bsp_vectors[16] = {
    (bsp_vector_t)(uintptr_t)&__stack, bsp_reset, bsp_fault, bsp_fault, bsp_fault,
    bsp_fault, bsp_fault, 0, 0, 0, 0, bsp_fault, bsp_fault, 0, bsp_fault, bsp_systick,
};
