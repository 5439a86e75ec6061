/* Reset and interrupt vectors of the firmware on a Cortex-M4F. Reset copies .data, zeroes
 * .bss, enables the FPU, runs main and hands its status to fw_halt (the QEMU port's exit;
 * a board would reset or light a fault LED there). */
#include <stdint.h>

extern uint32_t __data_load__;
extern uint32_t __data_start__;
extern uint32_t __data_end__;
extern uint32_t __bss_start__;
extern uint32_t __bss_end__;
extern uint32_t __stack;

int main(void);
void fw_systick(void);
void fw_halt(int status);
void fw_reset(void);
void fw_fault(void);

#define FW_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define FW_FAULT_STATUS 70

void fw_reset(void)
{
    FW_CPACR |= (0xFu << 20);
    __asm__ volatile("dsb\n\tisb" : : : "memory");
    const volatile uint32_t *src = &__data_load__;
    for (volatile uint32_t *dst = &__data_start__; dst < &__data_end__; ++dst, ++src) {
        *dst = *src;
    }
    for (volatile uint32_t *dst = &__bss_start__; dst < &__bss_end__; ++dst) {
        *dst = 0u;
    }
    fw_halt(main());
}

void fw_fault(void)
{
    fw_halt(FW_FAULT_STATUS);
}

typedef void (*fw_vector_t)(void);

/* Stack, reset, NMI, HardFault, MemManage, BusFault, UsageFault, 4 reserved, SVCall,
 * DebugMonitor, reserved, PendSV, SysTick. */
__attribute__((section(".isr_vector"), used)) static const fw_vector_t fw_vectors[16] = {
    (fw_vector_t)(uintptr_t)&__stack, fw_reset, fw_fault, fw_fault, fw_fault, fw_fault,
    fw_fault, 0, 0, 0, 0, fw_fault, fw_fault, 0, fw_fault, fw_systick,
};
