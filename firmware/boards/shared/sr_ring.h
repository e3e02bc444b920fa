/*
 * sr_ring.h - the receive ring buffer of an interrupt-driven UART, shared
 * by the bare-metal boards whatever their CPU.
 *
 * One producer (the UART's interrupt handler: sr_ring_put) and one consumer
 * (the link's read: sr_ring_get), on one core. Each index is written by one
 * side only and is a single aligned 32-bit word, so neither side needs to
 * mask interrupts: the producer stores the byte before it publishes head,
 * and the consumer takes the byte before it frees the slot through tail.
 * The ring holds SR_RING_SIZE - 1 bytes; a byte that arrives when it is
 * full is dropped (the link's CRC and retries see to it).
 */
#ifndef SR_RING_H
#define SR_RING_H

#include <stdint.h>

#ifndef SR_RING_SIZE
#define SR_RING_SIZE 1024u
#endif
#if SR_RING_SIZE < 2u || (SR_RING_SIZE & (SR_RING_SIZE - 1u)) != 0u
#error "SR_RING_SIZE must be a power of two of at least 2"
#endif

typedef struct {
    volatile uint8_t buf[SR_RING_SIZE];
    volatile uint32_t head; /* next slot to fill; written by the producer only */
    volatile uint32_t tail; /* next byte to take; written by the consumer only */
} sr_ring_t;

/* Producer (interrupt handler): append b, or drop it when the ring is full. */
static inline void sr_ring_put(sr_ring_t *r, uint8_t b)
{
    uint32_t head = r->head;
    uint32_t next = (head + 1u) & (SR_RING_SIZE - 1u);
    if (next != r->tail) {
        r->buf[head] = b;
        r->head = next;
    }
}

/* Consumer: 1 when no byte is waiting. */
static inline int sr_ring_empty(const sr_ring_t *r)
{
    return r->head == r->tail;
}

/* Consumer: move up to n waiting bytes into buf, oldest first; returns how
 * many (0 when the ring is empty). */
static inline uint32_t sr_ring_get(sr_ring_t *r, uint8_t *buf, uint32_t n)
{
    uint32_t got = 0;
    uint32_t tail = r->tail;
    while (got < n && r->head != tail) {
        buf[got++] = r->buf[tail];
        tail = (tail + 1u) & (SR_RING_SIZE - 1u);
        r->tail = tail;
    }
    return got;
}

#endif
