/* Memory map of QEMU's mps2-an386 (Arm MPS2 with the AN386 Cortex-M4 image) for every
 * program of the tree, with or without newlib: code and constants (the generated plant
 * coefficients) in the 4 MiB SSRAM1 at 0, which stands in for flash; data, heap and stack
 * in the 4 MiB SSRAM2/3 at 0x20000000. Newlib's crt0 (rdimon) needs the constructor
 * arrays, __bss_start__/__bss_end__ and end (the start of its heap); a program without a
 * C runtime leaves them unused. A port to a board changes the two MEMORY lines. */
ENTRY(bsp_reset)

MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

__stack = ORIGIN(RAM) + LENGTH(RAM);
__heap_limit = __stack - 64K;

SECTIONS
{
    .text :
    {
        KEEP(*(.isr_vector))
        *(.text .text.*)
        KEEP(*(.init))
        KEEP(*(.fini))
        *(.rodata .rodata.*)
        . = ALIGN(4);
        __preinit_array_start = .;
        KEEP(*(.preinit_array))
        __preinit_array_end = .;
        __init_array_start = .;
        KEEP(*(SORT(.init_array.*)))
        KEEP(*(.init_array))
        __init_array_end = .;
        __fini_array_start = .;
        KEEP(*(SORT(.fini_array.*)))
        KEEP(*(.fini_array))
        __fini_array_end = .;
        *(.eh_frame)
    } > FLASH

    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH

    . = ALIGN(4);
    __data_load__ = .;
    .data : AT(__data_load__)
    {
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM

    .bss (NOLOAD) :
    {
        __bss_start__ = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(8);
        __bss_end__ = .;
    } > RAM

    __end__ = .;
    end = __end__;
}
