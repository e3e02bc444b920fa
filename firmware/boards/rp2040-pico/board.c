/*
 * board.c - scanray on the Raspberry Pi Pico (RP2040, Cortex-M0+), bare
 * metal, written from the RP2040 datasheet (no vendor SDK).
 *
 * Clock (datasheet 2.10, 2.15-2.18): the 12 MHz crystal (XOSC) drives
 * clk_ref; PLL_SYS drives clk_sys at SR_BOARD_CLOCK_MHZ (125 by default:
 * 12 MHz / 1 x 125 = 1500 MHz VCO, / 6 / 2; rp2040_clock.h has a row per
 * setting), after the core regulator is raised where the setting needs it;
 * clk_peri (UART, SPI) runs from clk_sys. Peripherals leave reset (RESETS)
 * only after their clocks run.
 * Link (SR_BOARD_LINK_USB, make's LINK=usb|uart): by default a USB
 * CDC-ACM serial port on the Pico's own micro-USB socket (usb_cdc.c); with
 * LINK=uart, UART0 (PL011) on GP0 (TX) / GP1 (RX), 8N1 at SR_BOARD_BAUD,
 * received by interrupt into the shared ring buffer (sr_ring.h). Over USB a
 * write waits while the host is slow to read, and drops what it has once
 * the host has taken nothing for USB_STALL_MS or no host holds the port
 * open (DTR low), as bytes sent down an unconnected UART are lost: a
 * render never hangs on a closed terminal.
 * Panel: SPI0 or SPI1 (PL022; which one follows from the SCK pin) in mode 3
 * with CS, DC, RESET and backlight as plain SIO outputs. Commands go out in
 * 8-bit frames; a line of pixels goes out by DMA channel 0 in 16-bit frames
 * (DSS 15), so the RGB565 words leave MSB first with no byte swap, while
 * the app renders the next line into its other buffer.
 * STATS: SysTick counts core clock cycles (CLKSOURCE = processor clock),
 * reported in units of 16.
 * Cores (SR_BOARD_CORES=2): core 1, launched through the SIO mailbox
 * FIFOs (datasheet 2.8.2), renders every other row of the frame's order
 * (top down, or a progressive frame's passes) while core 0 renders the
 * rows between and drives the bus and the link; an adaptive frame runs on
 * core 0 alone. Each job is a copy
 * of the frame's render context; its rays and tests are added back, so the
 * image and the STATS counts are those of one core. SR_BOARD_CORE1_INLINE=1
 * runs core 1's jobs on core 0 at collection time instead, for an emulator
 * without a second core (the project's runner has one: runner.mjs --core1).
 * Faults: the LED on GP25 blinks, and WATCHDOG_SCRATCH0 gets a marker the
 * emulator runner reports.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "cortexm.h"
#include "sr_board.h"
#include "sr_ring.h"
#include "sr_app.h"
#include "sr_panel.h"
#include "usb_cdc.h"
#include "rp2040_clock.h"

#ifndef SR_BOARD_PANEL
#define SR_BOARD_PANEL "st7789-240x240"
#endif
#ifndef SR_BOARD_ROTATION
#define SR_BOARD_ROTATION 0
#endif
#ifndef SR_BOARD_BAUD
#define SR_BOARD_BAUD 115200u
#endif
/* Panel pins (GPIO numbers; -1: not connected). The default is the
 * Waveshare Pico-LCD-1.3 (240x240); image.mk sets them per PACK. */
#ifndef SR_PIN_SCK
#define SR_PIN_SCK 10
#endif
#ifndef SR_PIN_MOSI
#define SR_PIN_MOSI 11
#endif
#ifndef SR_PIN_CS
#define SR_PIN_CS 9
#endif
#ifndef SR_PIN_DC
#define SR_PIN_DC 8
#endif
#ifndef SR_PIN_RST
#define SR_PIN_RST 12
#endif
#ifndef SR_PIN_BL
#define SR_PIN_BL 13
#endif
#ifndef SR_BOARD_LINK_USB
#define SR_BOARD_LINK_USB 1
#endif
#ifndef SR_BOARD_CORES
#define SR_BOARD_CORES 1
#endif
#ifndef SR_BOARD_CORE1_INLINE
#define SR_BOARD_CORE1_INLINE 0
#endif
#if SR_BOARD_CORES != 1 && SR_BOARD_CORES != 2
#error "SR_BOARD_CORES must be 1 or 2"
#endif
#define PIN_LED 25
#define PIN_UART_TX 0
#define PIN_UART_RX 1

#if (SR_PIN_SCK >> 3 & 1) != (SR_PIN_MOSI >> 3 & 1) || SR_PIN_SCK % 4 != 2 || SR_PIN_MOSI % 4 != 3
#error "SR_PIN_SCK must be an SPI SCK pin and SR_PIN_MOSI the TX pin of the same SPI"
#endif
#define SPI_INDEX ((SR_PIN_SCK >> 3) & 1)

#define XOSC_HZ ((uint32_t)SR_XOSC_MHZ * 1000000u)
#define CORE_HZ ((uint32_t)SR_BOARD_CLOCK_MHZ * 1000000u) /* clk_sys = clk_peri */
#define TICKS_PER_MS (CORE_HZ / 1000u)

/* Atomic register aliases (datasheet 2.1.2): +0x2000 set, +0x3000 clear. */
#define SET(addr) SR_REG((addr) + 0x2000u)
#define CLR(addr) SR_REG((addr) + 0x3000u)

/* RESETS */
#define RESETS_BASE 0x4000C000u
#define RESETS_RESET SR_REG(RESETS_BASE + 0x0u)
#define RESETS_DONE  SR_REG(RESETS_BASE + 0x8u)
#define RST_DMA       (1u << 2)
#define RST_IO_BANK0  (1u << 5)
#define RST_PADS_BANK0 (1u << 8)
#define RST_PLL_SYS   (1u << 12)
#define RST_SPI0      (1u << 16)
#define RST_UART0     (1u << 22)

/* XOSC */
#define XOSC_CTRL    SR_REG(0x40024000u)
#define XOSC_STATUS  SR_REG(0x40024004u)
#define XOSC_STARTUP SR_REG(0x4002400Cu)
#define XOSC_STABLE  (1u << 31)

/* PLL_SYS */
#define PLL_CS    SR_REG(0x40028000u)
#define PLL_PWR   SR_REG(0x40028004u)
#define PLL_FBDIV SR_REG(0x40028008u)
#define PLL_PRIM  SR_REG(0x4002800Cu)
#define PLL_LOCK  (1u << 31)
#define PLL_PWR_PD (1u << 0)
#define PLL_PWR_POSTDIVPD (1u << 3)
#define PLL_PWR_VCOPD (1u << 5)

/* VREG_AND_CHIP_RESET: the core regulator (VSEL in bits 7:4, EN bit 0) */
#define VREG SR_REG(0x40064000u)
#define VREG_VSEL_MASK (15u << 4)
#define VREG_SETTLE_US 1000u /* the Pico SDK's wait after raising it */

/* CLOCKS */
#define CLOCKS_BASE 0x40008000u
#define CLK_REF_CTRL     SR_REG(CLOCKS_BASE + 0x30u)
#define CLK_REF_DIV      SR_REG(CLOCKS_BASE + 0x34u)
#define CLK_REF_SELECTED SR_REG(CLOCKS_BASE + 0x38u)
#define CLK_SYS_CTRL     SR_REG(CLOCKS_BASE + 0x3Cu)
#define CLK_SYS_DIV      SR_REG(CLOCKS_BASE + 0x40u)
#define CLK_SYS_SELECTED SR_REG(CLOCKS_BASE + 0x44u)
#define CLK_PERI_CTRL    SR_REG(CLOCKS_BASE + 0x48u)
#define CLK_SYS_RESUS_CTRL SR_REG(CLOCKS_BASE + 0x78u)

/* IO_BANK0, SIO */
#define GPIO_CTRL(n) SR_REG(0x40014004u + 8u * (uint32_t)(n))
#define FUNC_SPI  1u
#define FUNC_UART 2u
#define FUNC_SIO  5u
#define SIO_OUT_SET SR_REG(0xD0000014u)
#define SIO_OUT_CLR SR_REG(0xD0000018u)
#define SIO_OE_SET  SR_REG(0xD0000024u)

/* UART0 (PL011) */
#define UART0_BASE 0x40034000u
#define UART_DR   SR_REG(UART0_BASE + 0x00u)
#define UART_FR   SR_REG(UART0_BASE + 0x18u)
#define UART_IBRD SR_REG(UART0_BASE + 0x24u)
#define UART_FBRD SR_REG(UART0_BASE + 0x28u)
#define UART_LCRH SR_REG(UART0_BASE + 0x2Cu)
#define UART_CR   SR_REG(UART0_BASE + 0x30u)
#define UART_IMSC SR_REG(UART0_BASE + 0x38u)
#define UART_FR_RXFE (1u << 4)
#define UART_FR_TXFF (1u << 5)
#define UART0_IRQ 20u

/* SPI (PL022) */
#define SPI_BASE (0x4003C000u + 0x4000u * SPI_INDEX)
#define SPI_CR0   SR_REG(SPI_BASE + 0x00u)
#define SPI_CR1   SR_REG(SPI_BASE + 0x04u)
#define SPI_DR    SR_REG(SPI_BASE + 0x08u)
#define SPI_SR    SR_REG(SPI_BASE + 0x0Cu)
#define SPI_CPSR  SR_REG(SPI_BASE + 0x10u)
#define SPI_ICR   SR_REG(SPI_BASE + 0x20u)
#define SPI_DMACR SR_REG(SPI_BASE + 0x24u)
#define SPI_CR0_SPO (1u << 6)
#define SPI_CR0_SPH (1u << 7)
#define SPI_CR1_SSE (1u << 1)
#define SPI_SR_TNF (1u << 1)
#define SPI_SR_RNE (1u << 2)
#define SPI_SR_BSY (1u << 4)
#define SPI_DMACR_TXDMAE (1u << 1)

/* DMA channel 0 */
#define DMA_READ_ADDR  SR_REG(0x50000000u)
#define DMA_WRITE_ADDR SR_REG(0x50000004u)
#define DMA_TRANS_COUNT SR_REG(0x50000008u)
#define DMA_CTRL_TRIG  SR_REG(0x5000000Cu)
#define DMA_CTRL_EN (1u << 0)
#define DMA_CTRL_HALFWORD (1u << 2)
#define DMA_CTRL_INCR_READ (1u << 4)
#define DMA_CTRL_CHAIN_SELF (0u << 11) /* chain to itself: no chaining */
#define DMA_CTRL_TREQ(n) ((uint32_t)(n) << 15)
#define DMA_CTRL_BUSY (1u << 24)
#define DMA_CTRL_ERRORS (7u << 29) /* AHB_ERROR, READ_ERROR, WRITE_ERROR */
#define DREQ_SPI_TX (16u + 2u * SPI_INDEX)

/* WATCHDOG_SCRATCH0: survives a reset; the fault marker goes here. */
#define WATCHDOG_SCRATCH0 SR_REG(0x4005800Cu)
#define FAULT_MARK 0x5CA1F000u
/* WATCHDOG_SCRATCH1: set once the board is up and the command loop about
 * to start (clocks, panel, link); the emulator runner waits for it before
 * it opens its TCP port, so a host's first command meets a booted chip. */
#define WATCHDOG_SCRATCH1 SR_REG(0x40058010u)
#define READY_MARK 0x5CA1B007u

static void gpio_out(int pin, uint32_t level)
{
    if (pin < 0) {
        return;
    }
    if (level) {
        SIO_OUT_SET = 1u << pin;
    } else {
        SIO_OUT_CLR = 1u << pin;
    }
}

static void gpio_func(int pin, uint32_t func)
{
    if (pin < 0) {
        return;
    }
    if (func == FUNC_SIO) {
        SIO_OE_SET = 1u << pin;
    }
    GPIO_CTRL(pin) = func;
}

/* ---- clocks and resets ---- */

static void unreset(uint32_t bits)
{
    CLR(RESETS_BASE) = bits;
    while ((RESETS_DONE & bits) != bits) {
    }
}

static void clock_init(void)
{
    /* XOSC: 1-15 MHz range, startup delay ~1 ms (in units of 256 cycles). */
    XOSC_CTRL = 0xAA0u;
    XOSC_STARTUP = (XOSC_HZ / 1000u + 128u) / 256u;
    XOSC_CTRL = 0xAA0u | (0xFABu << 12);
    while (!(XOSC_STATUS & XOSC_STABLE)) {
    }
    CLK_SYS_RESUS_CTRL = 0u;
    /* clk_sys to clk_ref (glitchless), then clk_ref to the crystal. */
    CLK_SYS_CTRL = 0u;
    while (CLK_SYS_SELECTED != 1u) {
    }
    CLK_REF_CTRL = 2u;
    while (CLK_REF_SELECTED != (1u << 2)) {
    }
    CLK_REF_DIV = 1u << 8;
    /* A clock above 133 MHz needs the core at 1.15 V: raise the regulator
     * while clk_sys is still the crystal, and let it settle (each loop
     * pass takes at least one 12 MHz cycle). */
    if (((VREG & VREG_VSEL_MASK) >> 4) < (uint32_t)SR_VREG_VSEL) {
        volatile uint32_t i;
        VREG = (VREG & ~VREG_VSEL_MASK) | ((uint32_t)SR_VREG_VSEL << 4);
        for (i = 0; i < XOSC_HZ / 1000000u * VREG_SETTLE_US; i++) {
        }
    }
    /* PLL_SYS: reset it, REFDIV and FBDIV from rp2040_clock.h, power up the
     * VCO, wait for lock, post dividers, power them up. */
    SET(RESETS_BASE) = RST_PLL_SYS;
    unreset(RST_PLL_SYS);
    PLL_CS = (uint32_t)SR_PLL_REFDIV;
    PLL_FBDIV = (uint32_t)SR_PLL_FBDIV;
    CLR(0x40028004u) = PLL_PWR_PD | PLL_PWR_VCOPD;
    while (!(PLL_CS & PLL_LOCK)) {
    }
    PLL_PRIM = ((uint32_t)SR_PLL_POSTDIV1 << 16) | ((uint32_t)SR_PLL_POSTDIV2 << 12);
    CLR(0x40028004u) = PLL_PWR_POSTDIVPD;
    /* clk_sys: aux source PLL_SYS (AUXSRC 0), divider 1, switch to aux. */
    CLK_SYS_DIV = 1u << 8;
    CLK_SYS_CTRL = 0u;
    CLK_SYS_CTRL = 1u;
    while (CLK_SYS_SELECTED != (1u << 1)) {
    }
    /* clk_peri from clk_sys (AUXSRC 0), enabled. */
    CLK_PERI_CTRL = 0u;
    CLK_PERI_CTRL = 1u << 11;
    /* Only now the peripherals this board uses leave reset. */
    unreset(RST_IO_BANK0 | RST_PADS_BANK0 | RST_UART0 | (RST_SPI0 << SPI_INDEX) | RST_DMA);
}

/* ---- SysTick: delays and STATS ---- */

static void delay_ms(uint32_t ms)
{
    uint32_t t0 = sr_systick_now();
    while (sr_systick_now() - t0 < ms * TICKS_PER_MS) {
    }
}

/* STATS counts in units of 16 cycles (counter_scale 16): a 32-bit count
 * of single cycles would wrap after 34 s at 125 MHz, less than a 240x240
 * frame of a heavy scene; 16 wraps after 9 minutes (5.7 at 200 MHz). Each
 * line's reading is off by less than one unit. STATS also gives the clock
 * (SR_BOARD_CLOCK_MHZ), so the host turns cycles into milliseconds. */
#define CYCLES_PER_TICK 16u
static uint32_t counter_cycles(void)
{
    return (uint32_t)(sr_systick_now64() / CYCLES_PER_TICK);
}

/* ---- faults ---- */

void sr_board_fault(uint32_t exception)
{
    sr_irq_disable();
    WATCHDOG_SCRATCH0 = FAULT_MARK | (exception & 0xFFFu);
    gpio_func(PIN_LED, FUNC_SIO);
    for (;;) {
        volatile uint32_t i;
        gpio_out(PIN_LED, 1u);
        for (i = 0; i < 2000000u; i++) {
        }
        gpio_out(PIN_LED, 0u);
        for (i = 0; i < 2000000u; i++) {
        }
    }
}

#if SR_ASSERTS
void sr_assert_fail(const char *file, int line)
{
    (void)file;
    (void)line;
    sr_board_fault(0);
}
#endif

/* ---- link: UART0, interrupt-driven receive ---- */

#if !SR_BOARD_LINK_USB
static sr_ring_t rx; /* filled by sr_board_irq, emptied by the link's read */

#endif

void sr_board_irq(uint32_t irq)
{
#if SR_BOARD_LINK_USB
    if (irq == USB_CDC_IRQ) {
        usb_cdc_irq();
        return;
    }
#else
    if (irq == UART0_IRQ) {
        while (!(UART_FR & UART_FR_RXFE)) {
            sr_ring_put(&rx, (uint8_t)UART_DR);
        }
        return;
    }
#endif
    sr_board_fault(16u + irq);
}

#if !SR_BOARD_LINK_USB
static void uart_init(void)
{
    /* Baud divisor = clk_peri / (16 x baud) in 16.6 fixed point, rounded. */
    uint32_t div = (8u * CORE_HZ / SR_BOARD_BAUD + 1u) / 2u; /* x 64 */
    gpio_func(PIN_UART_TX, FUNC_UART);
    gpio_func(PIN_UART_RX, FUNC_UART);
    UART_IBRD = div >> 6;
    UART_FBRD = div & 63u;
    UART_LCRH = (3u << 5) | (1u << 4); /* 8 bits, FIFOs on (latches the divisor) */
    UART_IMSC = (1u << 4) | (1u << 6); /* RX and RX timeout interrupts */
    UART_CR = (1u << 0) | (1u << 8) | (1u << 9); /* UARTEN, TXE, RXE */
    NVIC_ISER(0) = 1u << UART0_IRQ;
}

static int32_t uart_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
{
    uint32_t t0 = sr_systick_now();
    (void)ctx;
    while (sr_ring_empty(&rx)) {
        if (sr_systick_now() - t0 >= timeout_ms * TICKS_PER_MS) {
            return 0;
        }
    }
    return (int32_t)sr_ring_get(&rx, buf, n);
}

static int32_t uart_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    for (i = 0; i < n; i++) {
        while (UART_FR & UART_FR_TXFF) {
        }
        UART_DR = buf[i];
    }
    return (int32_t)n;
}

#endif

#if SR_BOARD_LINK_USB
/* ---- link: USB CDC-ACM ---- */

#define USB_STALL_MS 1000u

static int32_t usb_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
{
    uint32_t t0 = sr_systick_now(), got;
    (void)ctx;
    while ((got = usb_cdc_read(buf, n)) == 0u) {
        if (sr_systick_now() - t0 >= timeout_ms * TICKS_PER_MS) {
            return 0;
        }
    }
    return (int32_t)got;
}

static int32_t usb_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    uint32_t done = 0, t0 = sr_systick_now();
    (void)ctx;
    while (done < n && usb_cdc_connected()) {
        uint32_t k = usb_cdc_write(buf + done, n - done);
        if (k != 0u) {
            done += k;
            t0 = sr_systick_now();
        } else if (sr_systick_now() - t0 >= USB_STALL_MS * TICKS_PER_MS) {
            usb_cdc_drop(); /* the host stopped reading: this output is lost */
            break;
        }
    }
    return (int32_t)n;
}

static const sr_transport_t link = { NULL, usb_read, usb_write };
#else
static const sr_transport_t link = { NULL, uart_read, uart_write };
#endif

/* ---- panel bus: SPI + DMA channel 0 ---- */

static uint32_t spi_cr0_base; /* mode 3 and the clock rate, DSS not set */

/* Wait until every frame has left the shift register, then drop what the
 * receive side collected (the panel sends nothing back). */
static void spi_idle(void)
{
    while (SPI_SR & SPI_SR_BSY) {
    }
    while (SPI_SR & SPI_SR_RNE) {
        (void)SPI_DR;
    }
    SPI_ICR = 3u; /* receive overrun and timeout */
}

static void spi_bits(uint32_t bits)
{
    spi_idle();
    SPI_CR1 = 0u; /* the frame format may only change while disabled */
    SPI_CR0 = spi_cr0_base | (bits - 1u);
    SPI_CR1 = SPI_CR1_SSE;
}

static uint8_t dma_busy;

static int bus_wait(void *ctx)
{
    uint32_t t0 = sr_systick_now();
    int err = 0;
    (void)ctx;
    if (!dma_busy) {
        return 0;
    }
    while (DMA_CTRL_TRIG & DMA_CTRL_BUSY) {
        if (sr_systick_now() - t0 > 100u * TICKS_PER_MS) {
            err = SR_EBUS_TIMEOUT;
            break;
        }
    }
    if (DMA_CTRL_TRIG & DMA_CTRL_ERRORS) {
        err = SR_EBUS_IO;
    }
    DMA_CTRL_TRIG = 0u; /* disable; also clears the error flags */
    SPI_DMACR = 0u;
    spi_idle();
    gpio_out(SR_PIN_CS, 1u);
    spi_bits(8u);
    dma_busy = 0;
    return err;
}

static int bus_cmd(void *ctx, uint8_t cmd)
{
    int err = bus_wait(ctx);
    spi_idle();
    gpio_out(SR_PIN_DC, 0u);
    gpio_out(SR_PIN_CS, 0u);
    SPI_DR = cmd;
    spi_idle();
    gpio_out(SR_PIN_CS, 1u);
    return err;
}

static int bus_data(void *ctx, const uint8_t *data, uint32_t n)
{
    uint32_t i;
    int err = bus_wait(ctx);
    gpio_out(SR_PIN_DC, 1u);
    gpio_out(SR_PIN_CS, 0u);
    for (i = 0; i < n; i++) {
        while (!(SPI_SR & SPI_SR_TNF)) {
        }
        SPI_DR = data[i];
    }
    spi_idle();
    gpio_out(SR_PIN_CS, 1u);
    return err;
}

static int bus_pixels(void *ctx, const uint16_t *px, uint32_t n)
{
    int err = bus_wait(ctx);
    if (err) {
        return err;
    }
    if (n == 0u) {
        return 0;
    }
    spi_bits(16u);
    gpio_out(SR_PIN_DC, 1u);
    gpio_out(SR_PIN_CS, 0u);
    DMA_READ_ADDR = (uint32_t)(uintptr_t)px;
    DMA_WRITE_ADDR = (uint32_t)(uintptr_t)&SPI_DR;
    DMA_TRANS_COUNT = n;
    SPI_DMACR = SPI_DMACR_TXDMAE;
    /* halfwords, read address increments, paced by the SPI's TX request */
    DMA_CTRL_TRIG = DMA_CTRL_EN | DMA_CTRL_HALFWORD | DMA_CTRL_INCR_READ | DMA_CTRL_CHAIN_SELF |
                    DMA_CTRL_TREQ(DREQ_SPI_TX);
    dma_busy = 1;
    return 0;
}

static int bus_pin(void *ctx, uint8_t pin, uint8_t level)
{
    (void)ctx;
    if (pin == SR_PIN_RESET) {
        gpio_out(SR_PIN_RST, level);
    } else if (pin == SR_PIN_BACKLIGHT) {
        gpio_out(SR_PIN_BL, level);
    }
    return 0;
}

static void bus_delay(void *ctx, uint16_t ms)
{
    (void)ctx;
    delay_ms(ms);
}

static const sr_bus_t bus = { NULL, bus_cmd, bus_data, bus_pixels, bus_wait, bus_pin, bus_delay };

static void spi_init(uint32_t max_hz)
{
    uint32_t scr = 0;
    gpio_out(SR_PIN_CS, 1u);
    gpio_func(SR_PIN_CS, FUNC_SIO);
    gpio_func(SR_PIN_DC, FUNC_SIO);
    gpio_out(SR_PIN_RST, 1u);
    gpio_func(SR_PIN_RST, FUNC_SIO);
    gpio_out(SR_PIN_BL, 0u);
    gpio_func(SR_PIN_BL, FUNC_SIO);
    gpio_out(PIN_LED, 0u);
    gpio_func(PIN_LED, FUNC_SIO);
    gpio_func(SR_PIN_SCK, FUNC_SPI);
    gpio_func(SR_PIN_MOSI, FUNC_SPI);
    /* SCK = clk_peri / (CPSDVSR x (1 + SCR)): prescale 2, the smallest SCR
     * that keeps the clock at or below what the controller allows. The
     * divisor is even, so a 62.5 MHz controller gets 62.5 MHz at 125 MHz
     * but 33.25 at 133, 37.5 at 150 and 50 at 200. */
    while (scr < 255u && CORE_HZ / (2u * (1u + scr)) > max_hz) {
        scr++;
    }
    SPI_CPSR = 2u;
    spi_cr0_base = SPI_CR0_SPO | SPI_CR0_SPH | (scr << 8); /* mode 3, Motorola frames */
    SPI_CR0 = spi_cr0_base | 7u;
    SPI_CR1 = SPI_CR1_SSE; /* master */
}

/* ---- two cores: core 1 renders every other row ---- */

#if SR_BOARD_CORES == 2
#define SIO_FIFO_ST SR_REG(0xD0000050u)
#define SIO_FIFO_WR SR_REG(0xD0000054u)
#define SIO_FIFO_RD SR_REG(0xD0000058u)
#define FIFO_VLD (1u << 0)
#define FIFO_RDY (1u << 1)
#define CORE1_STACK_TOP 0x20041000u /* SRAM bank 4 (4 KiB), core 1's alone */

static sr_render_t rc1;             /* core 1's job: a copy of the frame's context */
static uint16_t line1[SR_APP_MAX_WIDTH];
static volatile int32_t result1;
static int32_t pending = -1;        /* the line core 1 is rendering; -1: none */

static int core1_render(uint16_t y)
{
    return sr_render_line_rgb565(&rc1, y, line1);
}

#if !SR_BOARD_CORE1_INLINE
static void fifo_push(uint32_t v)
{
    while (!(SIO_FIFO_ST & FIFO_RDY)) {
    }
    SIO_FIFO_WR = v;
    __asm__ volatile("sev");
}

static uint32_t fifo_pop(void)
{
    while (!(SIO_FIFO_ST & FIFO_VLD)) {
        __asm__ volatile("wfe");
    }
    return SIO_FIFO_RD;
}

static void core1_main(void)
{
    for (;;) {
        uint32_t y = fifo_pop();
        result1 = core1_render((uint16_t)y);
        fifo_push(y);
    }
}

/* The bootrom's core 1 waits for 0, 0, 1, vector table, stack pointer,
 * entry point on its FIFO, echoing each; a wrong echo restarts the
 * sequence (datasheet 2.8.2). */
static void core1_launch(void)
{
    const uint32_t cmd[6] = { 0u, 0u, 1u, SCB_VTOR, CORE1_STACK_TOP,
                              (uint32_t)(uintptr_t)core1_main };
    uint32_t seq = 0;
    while (seq < 6u) {
        if (cmd[seq] == 0u) {
            while (SIO_FIFO_ST & FIFO_VLD) {
                (void)SIO_FIFO_RD;
            }
            __asm__ volatile("sev");
        }
        fifo_push(cmd[seq]);
        seq = (fifo_pop() == cmd[seq]) ? seq + 1u : 0u;
    }
}
#endif

/* Wait for core 1's job, if any. */
static int32_t core1_wait(void)
{
    int32_t err = 0;
    if (pending >= 0) {
#if SR_BOARD_CORE1_INLINE
        err = core1_render((uint16_t)pending);
#else
        (void)fifo_pop();
        err = result1;
#endif
        pending = -1;
    }
    return err;
}

/* 1 if core 1's job was for the frame rc describes (a frame cut short, or
 * a camera move, leaves a job that must not be used). */
static int same_frame(const sr_render_t *rc)
{
    return rc1.scene == rc->scene && rc1.width == rc->width && rc1.height == rc->height &&
           memcmp(rc1.tr, rc->tr, sizeof rc->tr) == 0 &&
           memcmp(rc1.tu, rc->tu, sizeof rc->tu) == 0 &&
           memcmp(rc1.hf, rc->hf, sizeof rc->hf) == 0;
}

/* Core 0 renders row y; unless core 1 already has it, core 1 starts on the
 * row after y in the frame's order (sr_app_row_after: plain, or the passes
 * of a progressive frame, as app->progressive says), so the two cores take
 * turns down whichever sequence the app draws. An adaptive frame renders
 * on core 0 alone: its corner rows live in the one buffer rc points to,
 * which a second core writing other rows would corrupt. */
static int two_core_line(void *ctx, sr_render_t *rc, uint16_t y, uint16_t *buf)
{
    const sr_app_t *a = (const sr_app_t *)ctx;
    uint16_t next;
    if (pending == (int32_t)y && same_frame(rc)) {
        int err = (int)core1_wait();
        rc->rays += rc1.rays;
        rc->tests += rc1.tests;
        memcpy(buf, line1, (size_t)rc->width * sizeof buf[0]);
        return err;
    }
    (void)core1_wait(); /* a stale job */
    next = sr_app_row_after(y, rc->height, a->progressive);
    if (!rc->adaptive && next < rc->height) {
        rc1 = *rc;
        rc1.rays = 0;
        rc1.tests = 0;
        pending = (int32_t)next;
#if !SR_BOARD_CORE1_INLINE
        fifo_push((uint32_t)pending);
#endif
    }
    return sr_render_line_rgb565(rc, y, buf);
}
#endif

/* ---- board ---- */

static sr_mipi_t dev;
static sr_panel_t panel = { &dev, 0, 0, sr_mipi_seam_begin, sr_mipi_seam_line,
                            sr_mipi_seam_end, NULL, sr_mipi_seam_rows };
#if SR_BOARD_CORES == 2
static const sr_board_info_t info = { "rp2040-pico/2 cores", counter_cycles, 2u, CYCLES_PER_TICK,
                                      (uint16_t)SR_BOARD_CLOCK_MHZ };
#else
static const sr_board_info_t info = { "rp2040-pico", counter_cycles, 2u, CYCLES_PER_TICK,
                                      (uint16_t)SR_BOARD_CLOCK_MHZ };
#endif
static sr_app_t app;

SR_BOARD_SIZE_FACTS(sizeof app.arena, sizeof app.staging, 0u);

int main(void)
{
    const sr_panel_desc_t *desc = sr_panel_find(SR_BOARD_PANEL);
    sr_panel_t *p = &panel;
    clock_init();
    sr_systick_init();
    spi_init(desc != NULL ? desc->max_spi_hz : 10000000u);
#if SR_BOARD_LINK_USB
    usb_cdc_init();
    NVIC_ISER(0) = 1u << USB_CDC_IRQ;
#else
    uart_init();
#endif
    sr_irq_enable();
    if (desc == NULL || sr_mipi_init(&dev, desc, &bus, (uint8_t)SR_BOARD_ROTATION) != 0) {
        p = NULL; /* no panel: CAPTURE still works over the link */
    } else {
        panel.width = dev.width;
        panel.height = dev.height;
        gpio_out(PIN_LED, 1u);
    }
    if (sr_app_init(&app, &link, p, &info) != 0) {
        sr_board_fault(0);
    }
#if SR_BOARD_CORES == 2
#if !SR_BOARD_CORE1_INLINE
    core1_launch();
#endif
    sr_app_set_line_renderer(&app, two_core_line, &app);
#endif
    WATCHDOG_SCRATCH1 = READY_MARK;
    (void)sr_app_run(&app);
    sr_board_fault(0);
    return 0;
}
