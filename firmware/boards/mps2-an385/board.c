/*
 * board.c - scanray on QEMU's mps2-an385 (Cortex-M3, 25 MHz).
 *
 * Seams: the link is CMSDK APB UART0 (polled; QEMU delivers host bytes one
 * at a time through its one-byte receive register). Waiting for a request,
 * the core sleeps (WFI) until the UART's receive interrupt or a SysTick
 * wrap wakes it, so an idle board does not keep QEMU busy; it sleeps only
 * there, never while rendering or sending, so STATS stay exact. STATS counts SysTick
 * ticks of the core clock, and under `qemu-system-arm -icount shift=0` one
 * instruction is one nanosecond of virtual time, so one tick at 25 MHz is
 * exactly 40 instructions (counter_scale). The panel is the real MIPI-DCS
 * driver over a bus that feeds the virtual panel decoder, compiled for the
 * target: QEMU has no LCD here, so the decoder checks the driver's byte
 * stream on the Cortex-M3 itself and CAPTURE streams back what the glass
 * shows. Messages (boot, faults) go to the host through semihosting, and a
 * fault or a panel error ends QEMU with a failing exit status.
 */
#include <stddef.h>
#include <stdint.h>

#include "cortexm.h"
#include "sr_board.h"
#include "semihost.h"
#include "sr_app.h"
#include "sr_panel.h"
#include "sr_vpanel.h"

#ifndef SR_BOARD_PANEL
#define SR_BOARD_PANEL "st7789-240x240"
#endif
#ifndef SR_BOARD_ROTATION
#define SR_BOARD_ROTATION 0
#endif

#define CORE_HZ 25000000u
#define TICKS_PER_MS (CORE_HZ / 1000u)
#define INSTR_PER_TICK 40u /* 1e9 ns/s / 25e6 ticks/s at one instruction a ns */

/* CMSDK APB UART0 */
#define UART0_DATA    SR_REG(0x40004000u)
#define UART0_STATE   SR_REG(0x40004004u)
#define UART0_CTRL    SR_REG(0x40004008u)
#define UART0_INTCLEAR SR_REG(0x4000400Cu)
#define UART0_BAUDDIV SR_REG(0x40004010u)
#define UART_STATE_TXFULL 0x1u
#define UART_STATE_RXFULL 0x2u
#define UART_CTRL_TXEN 0x1u
#define UART_CTRL_RXEN 0x2u
#define UART_CTRL_RXINTEN 0x8u
#define UART_INT_RX 0x2u
#define IRQ_UART0_RX 0u

void sr_board_fault(uint32_t exception)
{
    sr_sh_put_dec("scanray: fault, exception ", exception);
    sr_sh_exit(0);
}

void sr_board_irq(uint32_t irq)
{
    if (irq == IRQ_UART0_RX) {
        UART0_INTCLEAR = UART_INT_RX; /* it only wakes the core; uart_read reads */
        return;
    }
    sr_sh_put_dec("scanray: unexpected interrupt ", irq);
    sr_sh_exit(0);
}

#if SR_ASSERTS
void sr_assert_fail(const char *file, int line)
{
    sr_sh_puts("scanray: assertion failed in ");
    sr_sh_puts(file);
    sr_sh_put_dec(" line ", (uint32_t)line);
    sr_sh_exit(0);
}
#endif

/* ---- link: UART0 ---- */

/* Sleep until an interrupt is pending unless a byte is already waiting.
 * With interrupts masked, a byte arriving between the check and WFI still
 * ends the WFI (its interrupt is pending), so no wake-up is lost. */
static void idle_until_rx(void)
{
    sr_irq_disable();
    if (!(UART0_STATE & UART_STATE_RXFULL)) {
        __asm__ volatile("wfi" ::: "memory");
    }
    sr_irq_enable();
}

static int32_t uart_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
{
    uint32_t t0 = sr_systick_now(), got = 0;
    uint32_t limit = timeout_ms * TICKS_PER_MS;
    (void)ctx;
    while (got < n) {
        if (UART0_STATE & UART_STATE_RXFULL) {
            buf[got++] = (uint8_t)UART0_DATA;
            t0 = sr_systick_now();
            limit = TICKS_PER_MS / 4u; /* after the first byte, take what follows */
        } else if (sr_systick_now() - t0 >= limit) {
            break;
        } else if (got == 0u) {
            idle_until_rx(); /* nothing yet: the board is idle */
        }
    }
    return (int32_t)got;
}

static int32_t uart_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    for (i = 0; i < n; i++) {
        while (UART0_STATE & UART_STATE_TXFULL) {
        }
        UART0_DATA = buf[i];
    }
    return (int32_t)n;
}

static const sr_transport_t link = { NULL, uart_read, uart_write };

/* ---- panel: the driver over the virtual panel ---- */

__attribute__((section(".vpanel"))) static uint16_t gram[240u * 320u];
static sr_vpanel_t vp;
static sr_bus_t bus;
static sr_mipi_t dev;

static int glass_line(void *ctx, uint16_t y, uint16_t *px, uint16_t w)
{
    (void)ctx;
    return sr_vpanel_view_line(&vp, dev.rotation, y, px, w) ? SR_EPANEL_ARG : 0;
}

/* Decoder errors are driver bugs: say so on the host and stop. */
static int checked(int err)
{
    if (err == SR_EBUS_PROTOCOL) {
        sr_sh_puts("scanray: virtual panel: ");
        sr_sh_puts(sr_vpanel_strerror(sr_vpanel_error(&vp)));
        sr_sh_exit(0);
    }
    return err;
}

static int checked_line(void *ctx, uint16_t y, const uint16_t *px, uint16_t w)
{
    return checked(sr_mipi_seam_line(ctx, y, px, w));
}

static int checked_rows(void *ctx, uint16_t y, uint16_t n, const uint16_t *px, uint16_t w)
{
    return checked(sr_mipi_seam_rows(ctx, y, n, px, w));
}

static sr_panel_t panel = { &dev, 0, 0, sr_mipi_seam_begin, checked_line,
                            sr_mipi_seam_end, glass_line, checked_rows };

/* ---- board ---- */

static uint32_t counter(void)
{
    return sr_systick_now();
}

static const sr_board_info_t info = { "mps2-an385", counter, 1u, INSTR_PER_TICK, 0u };

static sr_app_t app;

SR_BOARD_SIZE_FACTS(sizeof app.arena, sizeof app.staging, sizeof gram);

int main(void)
{
    const sr_panel_desc_t *desc = sr_panel_find(SR_BOARD_PANEL);
    int err;
    sr_systick_init();
    UART0_BAUDDIV = 16u;
    UART0_CTRL = UART_CTRL_TXEN | UART_CTRL_RXEN | UART_CTRL_RXINTEN;
    NVIC_ISER(IRQ_UART0_RX / 32u) = 1u << (IRQ_UART0_RX % 32u);

    if (desc == NULL || sr_vpanel_init(&vp, sr_vpanel_model_find(SR_BOARD_PANEL), gram,
                                       (uint32_t)(sizeof gram / sizeof gram[0])) != 0) {
        sr_sh_puts("scanray: unknown panel " SR_BOARD_PANEL "\n");
        sr_sh_exit(0);
    }
    sr_vpanel_bus(&vp, &bus);
    err = sr_mipi_init(&dev, desc, &bus, (uint8_t)SR_BOARD_ROTATION);
    if (err) {
        sr_sh_puts("scanray: panel init failed: ");
        sr_sh_puts(err == SR_EBUS_PROTOCOL ? sr_vpanel_strerror(sr_vpanel_error(&vp))
                                        : sr_mipi_strerror(err));
        sr_sh_puts("\n");
        sr_sh_exit(0);
    }
    panel.width = dev.width;
    panel.height = dev.height;
    err = sr_app_init(&app, &link, &panel, &info);
    if (err) {
        sr_sh_put_dec("scanray: app init failed, error -", (uint32_t)-err);
        sr_sh_exit(0);
    }
    sr_sh_puts("scanray: mps2-an385 up, panel " SR_BOARD_PANEL ", link on UART0\n");
    (void)sr_app_run(&app);
    sr_sh_put_dec("scanray: link closed; stack high water ", sr_stack_high_water());
    sr_sh_exit(1);
    return 0;
}
