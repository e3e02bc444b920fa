#!/usr/bin/env python3
"""Finish an rp2040-pico image: set the boot block's CRC, write the UF2.

    uf2.py firmware.bin -o firmware.uf2

firmware.bin is the flash image from 0x10000000 (objcopy -O binary). Its
first 256 bytes are the second-stage boot block; the bootrom only runs it
if its last 4 bytes hold the CRC-32 of the first 252 (polynomial
0x04C11DB7, initial 0xFFFFFFFF, not reflected, no final XOR - the
"CRC-32/MPEG-2" variant; RP2040 datasheet 2.8.1.3). This tool writes that
CRC into firmware.bin (in place; running it twice changes nothing) and
writes the UF2 file the Pico's USB drive takes: 512-byte blocks of 256
bytes of payload each, flag 0x2000 (family ID present) and family
0xE48BFF56 (RP2040), in the format of Microsoft's UF2 specification.
"""
from __future__ import annotations

import argparse
import struct
import sys
import zlib
from pathlib import Path

FLASH_BASE = 0x10000000
FAMILY_RP2040 = 0xE48BFF56
MAGIC0, MAGIC1, MAGIC_END = 0x0A324655, 0x9E5D5157, 0x0AB16F30
FLAG_FAMILY = 0x00002000
PAYLOAD = 256
BOOT_SIZE = 256

_REV8 = bytes(int(f"{i:08b}"[::-1], 2) for i in range(256))


def crc32_mpeg2(data: bytes) -> int:
    """CRC-32/MPEG-2 through zlib's reflected CRC-32: feeding zlib the bytes
    bit-reversed gives the bit-reversed, complemented unreflected CRC."""
    r = zlib.crc32(data.translate(_REV8)) ^ 0xFFFFFFFF
    return int(f"{r:032b}"[::-1], 2)


def set_boot_crc(image: bytes) -> bytes:
    if len(image) < BOOT_SIZE:
        raise ValueError(f"image is {len(image)} bytes, shorter than the {BOOT_SIZE}-byte "
                         "boot block")
    crc = crc32_mpeg2(image[:BOOT_SIZE - 4])
    return image[:BOOT_SIZE - 4] + struct.pack("<I", crc) + image[BOOT_SIZE:]


def uf2_blocks(image: bytes, base: int = FLASH_BASE, family: int = FAMILY_RP2040) -> bytes:
    n = (len(image) + PAYLOAD - 1) // PAYLOAD
    out = bytearray()
    for i in range(n):
        chunk = image[i * PAYLOAD:(i + 1) * PAYLOAD].ljust(PAYLOAD, b"\0")
        head = struct.pack("<8I", MAGIC0, MAGIC1, FLAG_FAMILY, base + i * PAYLOAD, PAYLOAD, i, n,
                           family)
        out += head + chunk.ljust(476, b"\0") + struct.pack("<I", MAGIC_END)
    return bytes(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("bin", type=Path)
    ap.add_argument("-o", "--output", type=Path, required=True)
    args = ap.parse_args()
    try:
        image = set_boot_crc(args.bin.read_bytes())
    except (OSError, ValueError) as e:
        print(f"uf2: error: {args.bin}: {e}", file=sys.stderr)
        return 2
    args.bin.write_bytes(image)
    args.output.write_bytes(uf2_blocks(image))
    print(f"uf2: {args.output} ({len(image)} bytes of flash, boot block CRC "
          f"{struct.unpack_from('<I', image, BOOT_SIZE - 4)[0]:08x})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
