/*
 * board.c - scanray on QEMU's lm3s6965evb (TI Stellaris LM3S6965, Cortex-M3)
 * with its emulated SSD0323 128x64 4-bit grey OLED.
 *
 * Seams: the link is UART0 (PL011, polled; waiting for a request the core
 * sleeps in WFI until the receive interrupt or a SysTick wrap wakes it, so
 * an idle board does not keep QEMU busy); the panel is the generic driver
 * over SSI0 (PL022, 8-bit frames, one byte in flight: each byte written is
 * drained from the receive FIFO before the next, which also makes the
 * transfer complete before DC changes) with the OLED's D/C on GPIO C7. The
 * OLED's chip select is the board's GPIO D0, which QEMU holds selected as
 * long as the pin is left an input, so this board never touches port D.
 * There is no STATS counter here (the counter is NULL). Delays are busy
 * loops long enough for a 50 MHz part; the emulated OLED needs none.
 */
#include <stddef.h>
#include <stdint.h>

#include "cortexm.h"
#include "sr_board.h"
#include "semihost.h"
#include "sr_app.h"
#include "sr_panel.h"

/* System control: clock gating */
#define SYSCTL_RCGC1 SR_REG(0x400FE104u)
#define SYSCTL_RCGC2 SR_REG(0x400FE108u)

/* UART0 (PL011) */
#define UART0_DR   SR_REG(0x4000C000u)
#define UART0_FR   SR_REG(0x4000C018u)
#define UART0_IBRD SR_REG(0x4000C024u)
#define UART0_FBRD SR_REG(0x4000C028u)
#define UART0_LCRH SR_REG(0x4000C02Cu)
#define UART0_CTL  SR_REG(0x4000C030u)
#define UART0_IMSC SR_REG(0x4000C038u)
#define UART_FR_RXFE (1u << 4)
#define UART_FR_TXFF (1u << 5)
#define UART_INT_RX  (1u << 4)
#define IRQ_UART0 5u
/* SysTick runs from the core clock, 12 MHz or more: a lower bound. */
#define TICKS_PER_MS 12000u

/* SSI0 (PL022) */
#define SSI0_CR0  SR_REG(0x40008000u)
#define SSI0_CR1  SR_REG(0x40008004u)
#define SSI0_DR   SR_REG(0x40008008u)
#define SSI0_SR   SR_REG(0x4000800Cu)
#define SSI0_CPSR SR_REG(0x40008010u)
#define SSI_SR_RNE (1u << 2)
#define SSI_SR_BSY (1u << 4)

/* GPIO port C: data through the address mask, direction, digital enable */
#define GPIOC_DATA(mask) SR_REG(0x40006000u + ((uint32_t)(mask) << 2))
#define GPIOC_DIR  SR_REG(0x40006400u)
#define GPIOC_DEN  SR_REG(0x4000651Cu)
#define PIN_DC 0x80u /* C7 */

void sr_board_fault(uint32_t exception)
{
    sr_sh_put_dec("scanray: fault, exception ", exception);
    sr_sh_exit(0);
}

void sr_board_irq(uint32_t irq)
{
    if (irq == IRQ_UART0) {
        /* it only wakes the core: mask it again (reading DR, which would
         * clear it, is uart_read's job) */
        UART0_IMSC &= ~UART_INT_RX;
        return;
    }
    sr_sh_put_dec("scanray: unexpected interrupt ", irq);
    sr_sh_exit(0);
}

#if SR_ASSERTS
void sr_assert_fail(const char *file, int line)
{
    sr_sh_puts(file);
    sr_sh_put_dec(": assertion failed at line ", (uint32_t)line);
    sr_sh_exit(0);
}
#endif

static void spin(uint32_t n)
{
    volatile uint32_t i;
    for (i = 0; i < n; i++) {
    }
}

/* ---- link: UART0 ---- */

/* Sleep until an interrupt is pending unless a byte is already waiting
 * (interrupts masked around the check, so a byte arriving just before WFI
 * still ends it). */
static void idle_until_rx(void)
{
    sr_irq_disable();
    UART0_IMSC |= UART_INT_RX;
    if (UART0_FR & UART_FR_RXFE) {
        __asm__ volatile("wfi" ::: "memory");
    }
    sr_irq_enable();
}

static int32_t uart_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
{
    /* the app only needs "some time": SysTick at a lower bound of the clock */
    uint32_t t0 = sr_systick_now(), limit = timeout_ms * TICKS_PER_MS, polls = 0, got = 0;
    (void)ctx;
    while (got < n) {
        if (!(UART0_FR & UART_FR_RXFE)) {
            buf[got++] = (uint8_t)UART0_DR;
            polls = 2000u;
        } else if (got != 0u) {
            if (polls-- == 0u) {
                break; /* after the first byte, take what follows */
            }
        } else if (sr_systick_now() - t0 >= limit) {
            break;
        } else {
            idle_until_rx();
        }
    }
    return (int32_t)got;
}

static int32_t uart_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    for (i = 0; i < n; i++) {
        while (UART0_FR & UART_FR_TXFF) {
        }
        UART0_DR = buf[i];
    }
    return (int32_t)n;
}

static const sr_transport_t link = { NULL, uart_read, uart_write };

/* ---- panel bus: SSI0 + D/C on C7 ---- */

static void ssi_byte(uint8_t b)
{
    SSI0_DR = b;
    while (!(SSI0_SR & SSI_SR_RNE)) {
    }
    (void)SSI0_DR;
    while (SSI0_SR & SSI_SR_BSY) {
    }
}

static int bus_cmd(void *ctx, uint8_t cmd)
{
    (void)ctx;
    GPIOC_DATA(PIN_DC) = 0;
    ssi_byte(cmd);
    return 0;
}

static int bus_data(void *ctx, const uint8_t *data, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    GPIOC_DATA(PIN_DC) = PIN_DC;
    for (i = 0; i < n; i++) {
        ssi_byte(data[i]);
    }
    return 0;
}

static int bus_pixels(void *ctx, const uint16_t *px, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    GPIOC_DATA(PIN_DC) = PIN_DC;
    for (i = 0; i < n; i++) {
        ssi_byte((uint8_t)(px[i] >> 8));
        ssi_byte((uint8_t)(px[i] & 0xFFu));
    }
    return 0;
}

static int bus_wait(void *ctx)
{
    (void)ctx;
    return 0;
}

static int bus_pin(void *ctx, uint8_t pin, uint8_t level)
{
    (void)ctx;
    (void)pin;
    (void)level;
    return 0; /* the EVB's OLED reset and power are not on GPIOs we drive */
}

static void bus_delay(void *ctx, uint16_t ms)
{
    (void)ctx;
    spin((uint32_t)ms * 10000u);
}

static const sr_bus_t bus = { NULL, bus_cmd, bus_data, bus_pixels, bus_wait, bus_pin, bus_delay };

/* ---- board ---- */

static sr_mipi_t dev;
static sr_panel_t panel = { &dev, 0, 0, sr_mipi_seam_begin, sr_mipi_seam_line,
                            sr_mipi_seam_end, NULL, sr_mipi_seam_rows };
static const sr_board_info_t info = { "lm3s6965evb", NULL, 0u, 0u, 0u };
static sr_app_t app;

SR_BOARD_SIZE_FACTS(sizeof app.arena, sizeof app.staging, 0u);

int main(void)
{
    int err;
    SYSCTL_RCGC1 |= (1u << 0) | (1u << 4); /* UART0, SSI0 */
    SYSCTL_RCGC2 |= 1u << 2;               /* GPIO C */
    spin(100);
    UART0_IBRD = 27u; /* 115200 at 50 MHz (QEMU ignores the rate) */
    UART0_FBRD = 8u;
    UART0_LCRH = 3u << 5; /* 8N1, FIFOs off */
    UART0_CTL = (1u << 0) | (1u << 8) | (1u << 9);
    NVIC_ISER(IRQ_UART0 / 32u) = 1u << (IRQ_UART0 % 32u);
    sr_systick_init();
    GPIOC_DIR |= PIN_DC;
    GPIOC_DEN |= PIN_DC;
    GPIOC_DATA(PIN_DC) = 0;
    SSI0_CR1 = 0;
    SSI0_CPSR = 2u;
    SSI0_CR0 = 7u | (1u << 6) | (1u << 7); /* 8-bit frames, SPI mode 3 */
    SSI0_CR1 = 1u << 1;                    /* SSE: enable, master */

    err = sr_mipi_init(&dev, sr_panel_find("ssd0323-128x64"), &bus, 0);
    if (err) {
        sr_sh_puts("scanray: OLED init failed: ");
        sr_sh_puts(sr_mipi_strerror(err));
        sr_sh_exit(0);
    }
    panel.width = dev.width;
    panel.height = dev.height;
    err = sr_app_init(&app, &link, &panel, &info);
    if (err) {
        sr_sh_put_dec("scanray: app init failed, error -", (uint32_t)-err);
        sr_sh_exit(0);
    }
    sr_sh_puts("scanray: lm3s6965evb up, panel ssd0323-128x64, link on UART0\n");
    (void)sr_app_run(&app);
    sr_sh_exit(1);
    return 0;
}
