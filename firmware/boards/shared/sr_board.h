/*
 * sr_board.h - what every bare-metal board and its CPU family's startup
 * code (firmware/boards/cortex-m/startup.c) agree on, whatever the CPU. A
 * board's board.c defines the two handlers and main(); the family's
 * startup defines the vector table, the reset handler and
 * sr_stack_high_water(). A board's facts for the build (its kind, family,
 * CPU and how CI runs it) live in its board.mk; its memory in its linker
 * script.
 */
#ifndef SR_BOARD_H
#define SR_BOARD_H

#include <stdint.h>

/* A fault (exception number; 0 for "main returned" or an assertion): report
 * it the board's way and stop. Does not return. */
void sr_board_fault(uint32_t exception);

/* Interrupt `irq` (external interrupt number, 0-based). */
void sr_board_irq(uint32_t irq);

/* Bytes of stack ever used (from the paint startup.c laid at reset). */
uint32_t sr_stack_high_water(void);

int main(void);

/* Facts for `make size` in section .sr_info (not loaded): the magic "SRIF",
 * bytes of the app's scene arenas, of its upload staging buffer, and of a
 * virtual panel's GRAM (0 without one). One per image:
 *   SR_BOARD_SIZE_FACTS(sizeof app.arena, sizeof app.staging, 0u); */
#define SR_BOARD_SIZE_FACTS(arena, staging, gram)                                           \
    __attribute__((section(".sr_info"), used)) static const uint32_t sr_board_size_facts[4] = { \
        0x53524946u, (uint32_t)(arena), (uint32_t)(staging), (uint32_t)(gram)               \
    }

#endif
