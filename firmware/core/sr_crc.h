/*
 * sr_crc.h - CRC-32.
 */
#ifndef SR_CRC_H
#define SR_CRC_H

#include <stdint.h>

/* CRC-32 (IEEE 802.3, reflected, init and final xor 0xFFFFFFFF, as zlib)
 * of data[0..len), continuing from crc (start with 0). */
uint32_t sr_crc32(uint32_t crc, const uint8_t *data, uint32_t len);

#endif /* SR_CRC_H */
