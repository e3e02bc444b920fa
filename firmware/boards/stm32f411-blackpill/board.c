/*
 * board.c - scanray on the WeAct "Black Pill" (STM32F411CE).
 *
 * Start: when the STM32 ROM bootloader jumped here without a reset (DFU
 * after `dfu-util ... :leave`: SYSCFG_MEMRMP still maps system memory at
 * 0, and the ROM leaves its USB, clocks and interrupts set up), the board
 * resets itself once, so the image always starts from the reset state.
 *
 * Clock: HSE 25 MHz -> PLL (M 13, N 104, P 2) -> SYSCLK 100 MHz (the PLL
 * input at 1.92 MHz, near the 2 MHz RM0383 recommends for low jitter, not
 * at the 1 MHz bottom of its range; Q 5 keeps the unused 48 MHz domain at
 * 40 MHz, within its limit); AHB and APB2 100 MHz, APB1 50 MHz; flash 3
 * wait states at 3.3 V, voltage scale 1. Whoever ran before (the ROM, a
 * debugger) may have left the PLL running as SYSCLK, and PLLCFGR and VOS
 * only change with the PLL off, so the set-up first moves SYSCLK to HSI
 * and stops the PLL. Every clock wait is bounded and ends in the fault
 * blink (the LED is set up first for that).
 * Panel on SPI1 (PA5 SCK, PA7 MOSI, AF5; transmit-only, mode 3) with
 * software CS on PA4, DC PB0, RESET PB1, backlight PB10, at the panel's
 * clock limit or the build's SPI_HZ if lower (fPCLK2 / 2..256: 50 MHz,
 * 25, 12.5, ... 0.39 MHz). Commands and parameters go out byte by byte; a
 * line of pixels goes out by DMA2 stream 3 channel 3 with SPI in 16-bit
 * frames, so the CPU's RGB565 words leave MSB first with no byte swap and
 * the next line renders meanwhile. The frame size (DFF) only changes with
 * SPI disabled, twice a line, and a disabled SPI stops driving SCK: PA5 is
 * pulled up to its idle level (CPOL 1), so a panel without CS (the common
 * 240x240 ST7789 modules) sees no stray clock edge.
 * Link: USART1 (PA9 TX, PA10 RX, AF7), received by interrupt into a ring
 * buffer (sr_ring.h) so nothing is lost while the app is busy. STATS:
 * SysTick at the core clock, reported in microseconds. The LED on PC13
 * (active low) is on once the panel is initialised and blinks fast on a
 * fault.
 */
#include <stddef.h>
#include <stdint.h>

#include "cortexm.h"
#include "sr_board.h"
#include "sr_ring.h"
#include "sr_app.h"
#include "sr_panel.h"

#ifndef SR_BOARD_PANEL
#define SR_BOARD_PANEL "st7789-240x240"
#endif
#ifndef SR_BOARD_ROTATION
#define SR_BOARD_ROTATION 0
#endif
#ifndef SR_BOARD_BAUD
#define SR_BOARD_BAUD 115200u
#endif
#ifndef SR_BOARD_SPI_HZ
#define SR_BOARD_SPI_HZ 0u /* 0: the panel's limit */
#endif

#define CORE_HZ 100000000u
#define TICKS_PER_MS (CORE_HZ / 1000u)

/* RCC, FLASH, PWR */
#define RCC_CR       SR_REG(0x40023800u)
#define RCC_PLLCFGR  SR_REG(0x40023804u)
#define RCC_CFGR     SR_REG(0x40023808u)
#define RCC_AHB1ENR  SR_REG(0x40023830u)
#define RCC_APB1ENR  SR_REG(0x40023840u)
#define RCC_APB2ENR  SR_REG(0x40023844u)
#define FLASH_ACR    SR_REG(0x40023C00u)
#define PWR_CR       SR_REG(0x40007000u)
#define PWR_CSR      SR_REG(0x40007004u)
#define PWR_CSR_VOSRDY (1u << 14)
#define RCC_CR_HSION   (1u << 0)
#define RCC_CR_HSIRDY  (1u << 1)
#define RCC_CR_HSEON   (1u << 16)
#define RCC_CR_HSERDY  (1u << 17)
#define RCC_CR_PLLON   (1u << 24)
#define RCC_CR_PLLRDY  (1u << 25)
#define RCC_CFGR_SW_MASK 3u      /* SW[1:0]: 0 HSI, 2 PLL */
#define RCC_CFGR_SWS(v) (((v) >> 2) & 3u)
#define RCC_APB2ENR_SYSCFGEN (1u << 14)

/* SYSCFG, SCB */
#define SYSCFG_MEMRMP SR_REG(0x40013800u) /* MEM_MODE[1:0]: 0 main flash at 0 */
#define SCB_AIRCR     SR_REG(0xE000ED0Cu)
#define SCB_AIRCR_SYSRESET ((0x05FAu << 16) | (1u << 2)) /* VECTKEY, SYSRESETREQ */

/* Clock waits: iterations of a register poll, well over HSE start-up
 * (a few ms) and a PLL lock (~0.1 ms) even at 100 MHz. */
#define CLOCK_SPINS 2000000u

/* GPIO */
#define GPIOA 0x40020000u
#define GPIOB 0x40020400u
#define GPIOC 0x40020800u
#define GPIO_MODER(p)   SR_REG((p) + 0x00u)
#define GPIO_OSPEEDR(p) SR_REG((p) + 0x08u)
#define GPIO_PUPDR(p)   SR_REG((p) + 0x0Cu)
#define GPIO_BSRR(p)    SR_REG((p) + 0x18u)
#define GPIO_AFRL(p)    SR_REG((p) + 0x20u)
#define GPIO_AFRH(p)    SR_REG((p) + 0x24u)

/* SPI1 */
#define SPI1_CR1 SR_REG(0x40013000u)
#define SPI1_CR2 SR_REG(0x40013004u)
#define SPI1_SR  SR_REG(0x40013008u)
#define SPI1_DR  SR_REG(0x4001300Cu)
#define SPI_CR1_CPHA  (1u << 0)
#define SPI_CR1_CPOL  (1u << 1)
#define SPI_CR1_MSTR  (1u << 2)
#define SPI_CR1_SPE   (1u << 6)
#define SPI_CR1_SSI   (1u << 8)
#define SPI_CR1_SSM   (1u << 9)
#define SPI_CR1_DFF   (1u << 11)
#define SPI_CR1_BIDIOE (1u << 14)
#define SPI_CR1_BIDIMODE (1u << 15)
#define SPI_CR2_TXDMAEN (1u << 1)
#define SPI_SR_TXE (1u << 1)
#define SPI_SR_BSY (1u << 7)

/* DMA2 stream 3 */
#define DMA2_LISR  SR_REG(0x40026400u)
#define DMA2_LIFCR SR_REG(0x40026408u)
#define DMA2_S3CR  SR_REG(0x40026458u)
#define DMA2_S3NDTR SR_REG(0x4002645Cu)
#define DMA2_S3PAR SR_REG(0x40026460u)
#define DMA2_S3M0AR SR_REG(0x40026464u)
#define DMA2_S3FCR SR_REG(0x4002646Cu)
#define DMA_S3_FLAGS (0x3Du << 22) /* FEIF3, DMEIF3, TEIF3, HTIF3, TCIF3 */
#define DMA_SxCR_EN 1u
#define DMA_TCIF3 (1u << 27)
#define DMA_TEIF3 (1u << 25)

/* USART1 */
#define USART1_SR  SR_REG(0x40011000u)
#define USART1_DR  SR_REG(0x40011004u)
#define USART1_BRR SR_REG(0x40011008u)
#define USART1_CR1 SR_REG(0x4001100Cu)
#define USART_SR_ORE  (1u << 3)
#define USART_SR_RXNE (1u << 5)
#define USART_SR_TXE  (1u << 7)
#define USART1_IRQ 37u

/* Pins */
#define PIN_CS   4u  /* PA4 */
#define PIN_DC   0u  /* PB0 */
#define PIN_RST  1u  /* PB1 */
#define PIN_BL   10u /* PB10 */
#define PIN_LED  13u /* PC13, active low */

static void pin_write(uint32_t port, uint32_t pin, uint32_t level)
{
    GPIO_BSRR(port) = level ? (1u << pin) : (1u << (pin + 16u));
}

static void pin_mode(uint32_t port, uint32_t pin, uint32_t mode, uint32_t af)
{
    GPIO_MODER(port) = (GPIO_MODER(port) & ~(3u << (2u * pin))) | (mode << (2u * pin));
    GPIO_OSPEEDR(port) |= 3u << (2u * pin); /* very high speed */
    if (pin < 8u) {
        GPIO_AFRL(port) = (GPIO_AFRL(port) & ~(15u << (4u * pin))) | (af << (4u * pin));
    } else {
        GPIO_AFRH(port) = (GPIO_AFRH(port) & ~(15u << (4u * (pin - 8u)))) |
                          (af << (4u * (pin - 8u)));
    }
}

void sr_board_fault(uint32_t exception);

/* Wait until (reg & mask) == want; a clock that never gets there is a
 * fault (a missing crystal, a broken PLL): blink. */
static void clock_wait(volatile uint32_t *reg, uint32_t mask, uint32_t want)
{
    uint32_t n;
    for (n = 0; (*reg & mask) != want; n++) {
        if (n >= CLOCK_SPINS) {
            sr_board_fault(0);
        }
    }
}

static void clock_init(void)
{
    /* From whatever clock runs now to HSI, then the PLL off: only then do
     * PLLCFGR and VOS take a new value. */
    if (RCC_CFGR_SWS(RCC_CFGR) != 0u) {
        RCC_CR |= RCC_CR_HSION;
        clock_wait(&RCC_CR, RCC_CR_HSIRDY, RCC_CR_HSIRDY);
        RCC_CFGR &= ~RCC_CFGR_SW_MASK;
        clock_wait(&RCC_CFGR, 3u << 2, 0u);
    }
    RCC_CR &= ~RCC_CR_PLLON;
    clock_wait(&RCC_CR, RCC_CR_PLLRDY, 0u);
    RCC_APB1ENR |= 1u << 28; /* PWREN */
    PWR_CR |= 3u << 14; /* VOS: scale 1 (up to 100 MHz) */
    RCC_CR |= RCC_CR_HSEON;
    clock_wait(&RCC_CR, RCC_CR_HSERDY, RCC_CR_HSERDY);
    /* PLLM 13, PLLN 104, PLLP 2 (00), source HSE, PLLQ 5 */
    RCC_PLLCFGR = 13u | (104u << 6) | (0u << 16) | (1u << 22) | (5u << 24);
    RCC_CR |= RCC_CR_PLLON;
    clock_wait(&RCC_CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY);
    /* VOS takes effect with the PLL on: wait for scale 1 before 100 MHz */
    clock_wait(&PWR_CSR, PWR_CSR_VOSRDY, PWR_CSR_VOSRDY);
    /* 3 wait states, prefetch, instruction and data caches */
    FLASH_ACR = 3u | (1u << 8) | (1u << 9) | (1u << 10);
    clock_wait(&FLASH_ACR, 15u, 3u);
    /* AHB /1, APB1 /2, APB2 /1, then switch to the PLL */
    RCC_CFGR = (RCC_CFGR & ~((15u << 4) | (7u << 10) | (7u << 13))) | (4u << 10);
    RCC_CFGR = (RCC_CFGR & ~RCC_CFGR_SW_MASK) | 2u;
    clock_wait(&RCC_CFGR, 3u << 2, 2u << 2);
}

/* Started by the ROM bootloader without a reset (MEM_MODE is what the BOOT
 * pins selected at the last reset: 0 for main flash, 1 for the ROM)?
 * Then reset once: BOOT0 is low again by now, so the image starts from
 * the reset state, with nothing of the ROM's left running. */
static void reset_if_started_by_rom(void)
{
    RCC_APB2ENR |= RCC_APB2ENR_SYSCFGEN;
    (void)RCC_APB2ENR; /* the clock is on before SYSCFG is read */
    if ((SYSCFG_MEMRMP & 3u) != 0u) {
        __asm__ volatile("dsb" ::: "memory");
        SCB_AIRCR = SCB_AIRCR_SYSRESET;
        __asm__ volatile("dsb" ::: "memory");
        for (;;) {
        }
    }
}

/* ---- SysTick: delays and STATS ---- */

static void delay_ms(uint32_t ms)
{
    uint32_t t0 = sr_systick_now();
    while (sr_systick_now() - t0 < ms * TICKS_PER_MS) {
    }
}

static uint32_t counter_us(void)
{
    return (uint32_t)(sr_systick_now64() / (CORE_HZ / 1000000u));
}

/* ---- fault reporting: the LED blinks ---- */

void sr_board_fault(uint32_t exception)
{
    (void)exception;
    for (;;) {
        volatile uint32_t i;
        GPIO_BSRR(GPIOC) = 1u << PIN_LED;
        for (i = 0; i < 2000000u; i++) {
        }
        GPIO_BSRR(GPIOC) = 1u << (PIN_LED + 16u);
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

/* ---- link: USART1, interrupt-driven receive ---- */

static sr_ring_t rx; /* filled by sr_board_irq, emptied by the link's read */

void sr_board_irq(uint32_t irq)
{
    if (irq == USART1_IRQ) {
        uint32_t sr = USART1_SR;
        if (sr & (USART_SR_RXNE | USART_SR_ORE)) {
            sr_ring_put(&rx, (uint8_t)USART1_DR); /* the read also clears ORE */
        }
        return;
    }
    sr_board_fault(16u + irq);
}

static void usart_init(void)
{
    RCC_APB2ENR |= 1u << 4; /* USART1EN */
    pin_mode(GPIOA, 9u, 2u, 7u);
    pin_mode(GPIOA, 10u, 2u, 7u);
    USART1_BRR = (CORE_HZ + SR_BOARD_BAUD / 2u) / SR_BOARD_BAUD;
    USART1_CR1 = (1u << 13) | (1u << 5) | (1u << 3) | (1u << 2); /* UE, RXNEIE, TE, RE */
    NVIC_ISER(USART1_IRQ / 32u) = 1u << (USART1_IRQ % 32u);
}

static int32_t usart_read(void *ctx, uint8_t *buf, uint32_t n, uint32_t timeout_ms)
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

static int32_t usart_write(void *ctx, const uint8_t *buf, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    for (i = 0; i < n; i++) {
        while (!(USART1_SR & USART_SR_TXE)) {
        }
        USART1_DR = buf[i];
    }
    return (int32_t)n;
}

static const sr_transport_t link = { NULL, usart_read, usart_write };

/* ---- panel bus: SPI1 + DMA2 stream 3 ---- */

static uint32_t spi_cr1_base;

static void spi_idle(void)
{
    while (!(SPI1_SR & SPI_SR_TXE)) {
    }
    while (SPI1_SR & SPI_SR_BSY) {
    }
}

static void spi_frame16(int on)
{
    spi_idle();
    SPI1_CR1 = spi_cr1_base;
    SPI1_CR1 = spi_cr1_base | (on ? SPI_CR1_DFF : 0u) | SPI_CR1_SPE;
}

static int bus_cmd(void *ctx, uint8_t cmd)
{
    (void)ctx;
    spi_idle();
    pin_write(GPIOB, PIN_DC, 0);
    pin_write(GPIOA, PIN_CS, 0);
    SPI1_DR = cmd;
    spi_idle();
    pin_write(GPIOA, PIN_CS, 1);
    return 0;
}

static int bus_data(void *ctx, const uint8_t *data, uint32_t n)
{
    uint32_t i;
    (void)ctx;
    pin_write(GPIOB, PIN_DC, 1);
    pin_write(GPIOA, PIN_CS, 0);
    for (i = 0; i < n; i++) {
        while (!(SPI1_SR & SPI_SR_TXE)) {
        }
        SPI1_DR = data[i];
    }
    spi_idle();
    pin_write(GPIOA, PIN_CS, 1);
    return 0;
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
    while (!(DMA2_LISR & (DMA_TCIF3 | DMA_TEIF3))) {
        if (sr_systick_now() - t0 > 100u * TICKS_PER_MS) {
            err = SR_EBUS_TIMEOUT;
            break;
        }
    }
    if (DMA2_LISR & DMA_TEIF3) {
        err = SR_EBUS_IO;
    }
    DMA2_S3CR &= ~DMA_SxCR_EN;
    {
        /* the stream stops after its current beat: EN reads 0 then, and
         * only then may the stream be set up again */
        uint32_t n;
        for (n = 0; (DMA2_S3CR & DMA_SxCR_EN) != 0u && n < 100000u; n++) {
        }
        if (DMA2_S3CR & DMA_SxCR_EN) {
            err = SR_EBUS_TIMEOUT;
        }
    }
    DMA2_LIFCR = DMA_S3_FLAGS;
    spi_idle();
    SPI1_CR2 = 0;
    pin_write(GPIOA, PIN_CS, 1);
    spi_frame16(0);
    dma_busy = 0;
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
    spi_frame16(1);
    pin_write(GPIOB, PIN_DC, 1);
    pin_write(GPIOA, PIN_CS, 0);
    DMA2_LIFCR = DMA_S3_FLAGS;
    DMA2_S3PAR = (uint32_t)(uintptr_t)&SPI1_DR;
    DMA2_S3M0AR = (uint32_t)(uintptr_t)px;
    DMA2_S3NDTR = n;
    DMA2_S3FCR = 0; /* direct mode */
    /* channel 3, 16-bit memory and peripheral, memory increment, mem->periph */
    DMA2_S3CR = (3u << 25) | (1u << 13) | (1u << 11) | (1u << 10) | (1u << 6);
    DMA2_S3CR |= DMA_SxCR_EN;
    SPI1_CR2 = SPI_CR2_TXDMAEN;
    dma_busy = 1;
    return 0;
}

static int bus_pin(void *ctx, uint8_t pin, uint8_t level)
{
    (void)ctx;
    if (pin == SR_PIN_RESET) {
        pin_write(GPIOB, PIN_RST, level);
    } else if (pin == SR_PIN_BACKLIGHT) {
        pin_write(GPIOB, PIN_BL, level);
    }
    return 0;
}

static void bus_delay(void *ctx, uint16_t ms)
{
    (void)ctx;
    delay_ms(ms);
}

static const sr_bus_t bus = { NULL, bus_cmd, bus_data, bus_pixels, bus_wait, bus_pin, bus_delay };

/* The LED first: the clock set-up's faults blink it. */
static void led_init(void)
{
    RCC_AHB1ENR |= 1u << 2; /* GPIOC */
    (void)RCC_AHB1ENR;
    pin_write(GPIOC, PIN_LED, 1);
    pin_mode(GPIOC, PIN_LED, 1u, 0u);
}

static void spi_init(uint32_t max_hz)
{
    uint32_t br = 0;
    RCC_AHB1ENR |= (1u << 0) | (1u << 1) | (1u << 2) | (1u << 22); /* GPIOA-C, DMA2 */
    RCC_APB2ENR |= 1u << 12;                                       /* SPI1EN */
    /* SCK pulled up to its idle level (CPOL 1) for the moments SPI is
     * disabled to change the frame size */
    GPIO_PUPDR(GPIOA) = (GPIO_PUPDR(GPIOA) & ~(3u << (2u * 5u))) | (1u << (2u * 5u));
    pin_mode(GPIOA, 5u, 2u, 5u);
    pin_mode(GPIOA, 7u, 2u, 5u);
    pin_write(GPIOA, PIN_CS, 1);
    pin_mode(GPIOA, PIN_CS, 1u, 0u);
    pin_mode(GPIOB, PIN_DC, 1u, 0u);
    pin_write(GPIOB, PIN_RST, 1);
    pin_mode(GPIOB, PIN_RST, 1u, 0u);
    pin_write(GPIOB, PIN_BL, 0);
    pin_mode(GPIOB, PIN_BL, 1u, 0u);
    /* fPCLK2 / 2^(br+1): the fastest clock the controller allows */
    while (br < 7u && (CORE_HZ >> (br + 1u)) > max_hz) {
        br++;
    }
    spi_cr1_base = SPI_CR1_CPHA | SPI_CR1_CPOL | SPI_CR1_MSTR | (br << 3) | SPI_CR1_SSI |
                   SPI_CR1_SSM | SPI_CR1_BIDIMODE | SPI_CR1_BIDIOE;
    SPI1_CR1 = spi_cr1_base | SPI_CR1_SPE;
}

/* ---- board ---- */

static sr_mipi_t dev;
static sr_panel_t panel = { &dev, 0, 0, sr_mipi_seam_begin, sr_mipi_seam_line,
                            sr_mipi_seam_end, NULL, sr_mipi_seam_rows };
static const sr_board_info_t info = { "stm32f411-blackpill", counter_us, 0u, 1u,
                                      (uint16_t)(CORE_HZ / 1000000u) };
static sr_app_t app;

SR_BOARD_SIZE_FACTS(sizeof app.arena, sizeof app.staging, 0u);

int main(void)
{
    const sr_panel_desc_t *desc = sr_panel_find(SR_BOARD_PANEL);
    sr_panel_t *p = &panel;
    uint32_t spi_hz = desc != NULL ? desc->max_spi_hz : 10000000u;
    reset_if_started_by_rom();
    led_init();
    clock_init();
    sr_systick_init();
    if (SR_BOARD_SPI_HZ != 0u && SR_BOARD_SPI_HZ < spi_hz) {
        spi_hz = SR_BOARD_SPI_HZ;
    }
    spi_init(spi_hz);
    usart_init();
    sr_irq_enable();
    if (desc == NULL || sr_mipi_init(&dev, desc, &bus, (uint8_t)SR_BOARD_ROTATION) != 0) {
        p = NULL; /* no panel: CAPTURE still works over the link */
    } else {
        panel.width = dev.width;
        panel.height = dev.height;
        pin_write(GPIOC, PIN_LED, 0);
    }
    if (sr_app_init(&app, &link, p, &info) != 0) {
        sr_board_fault(0);
    }
    (void)sr_app_run(&app);
    sr_board_fault(0);
    return 0;
}
