/*
 * cortexm.h - the few ARMv7-M core registers the bare-metal boards use
 * (SysTick, SCB), and the vector table type their startup files fill.
 */
#ifndef SR_CORTEXM_H
#define SR_CORTEXM_H

#include <stdint.h>

#define SR_REG(addr) (*(volatile uint32_t *)(addr))

#define SYST_CSR SR_REG(0xE000E010u) /* SysTick control and status */
#define SYST_RVR SR_REG(0xE000E014u) /* reload value */
#define SYST_CVR SR_REG(0xE000E018u) /* current value */
#define SCB_ICSR SR_REG(0xE000ED04u) /* interrupt control and state */
#define SCB_VTOR SR_REG(0xE000ED08u)
#define SCB_CPACR SR_REG(0xE000ED88u)
#define NVIC_ISER(n) SR_REG(0xE000E100u + 4u * (n))

#define SYST_CSR_ENABLE  0x1u
#define SYST_CSR_TICKINT 0x2u
#define SYST_CSR_CPUCLK  0x4u
#define SCB_ICSR_PENDSTSET (1u << 26)

typedef void (*sr_handler_t)(void);

/* Initial stack pointer, then the handlers from Reset (exception 1) on. */
typedef struct {
    uint32_t *initial_sp;
    sr_handler_t handlers[15 + 96];
} sr_vectors_t;

/* A 24-bit SysTick running from the core clock, extended to 32 bits by
 * counting wraps in its interrupt (sr_systick_init starts it;
 * sr_systick_now reads it, safe against a wrap not yet serviced). */
void sr_systick_init(void);
uint32_t sr_systick_now(void);
uint64_t sr_systick_now64(void);
void sr_systick_isr(void);

static inline void sr_irq_disable(void) { __asm__ volatile("cpsid i" ::: "memory"); }
static inline void sr_irq_enable(void) { __asm__ volatile("cpsie i" ::: "memory"); }

#endif
