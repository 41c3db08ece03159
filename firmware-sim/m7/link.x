/* QEMU's mps2-an500 (AN500, Cortex-M7): 4 MiB ZBT SSRAM1 at 0 holds the image (the vector table
   first: the core fetches SP and PC from address 0 at reset), 4 MiB ZBT SSRAM2/3 at 0x20000000
   the statics and the stack, 16 MiB PSRAM at 0x60000000 the statics too large for the SRAM
   (QEMU hw/arm/mps2.c). QEMU's ELF loader writes .data to its run address, so the image has no
   load-address copy; .bss and .psram are zeroed by `reset`. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
  PSRAM (rw)  : ORIGIN = 0x60000000, LENGTH = 16M
}

ENTRY(reset);
_stack_top = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
  .vector_table ORIGIN(FLASH) : { KEEP(*(.vector_table)); } > FLASH
  .text : { *(.text .text.*); } > FLASH
  .rodata : ALIGN(4) { *(.rodata .rodata.*); } > FLASH
  .ARM.exidx : { *(.ARM.exidx .ARM.exidx.*); } > FLASH
  .data : ALIGN(4) { *(.data .data.*); } > RAM
  .bss (NOLOAD) : ALIGN(4)
  {
    _sbss = .;
    *(.bss .bss.*);
    *(COMMON);
    . = ALIGN(4);
    _ebss = .;
  } > RAM
  .psram (NOLOAD) : ALIGN(4)
  {
    _spsram = .;
    *(.psram .psram.*);
    . = ALIGN(4);
    _epsram = .;
  } > PSRAM
}
