"""firmware/boards/shared/sr_ring.h, the UART receive ring of the bare-metal
boards, on the host under ASan and UBSan: it keeps order across the wrap,
holds SR_RING_SIZE - 1 bytes and drops what comes when it is full, and an
SR_RING_SIZE that is not a power of two does not compile."""
from __future__ import annotations

import subprocess
from pathlib import Path

from helpers import ROOT, require_tool

PROG = r"""
#include <stdio.h>
#include "sr_ring.h"

static sr_ring_t r;

int main(void)
{
    uint8_t out[64];
    uint32_t i, n, next = 0, want = 0, bad = 0;
    if (!sr_ring_empty(&r) || sr_ring_get(&r, out, 8) != 0) {
        return 1;
    }
    /* fill to the brim, one more is dropped */
    for (i = 0; i < SR_RING_SIZE; i++) {
        sr_ring_put(&r, (uint8_t)next++);
    }
    n = sr_ring_get(&r, out, sizeof out);
    for (i = 0; i < n; i++) {
        bad += out[i] != (uint8_t)want++;
    }
    while (!sr_ring_empty(&r)) {
        n += sr_ring_get(&r, out, 5);
        for (i = 0; i < 5 && want < SR_RING_SIZE - 1u; i++) {
            bad += out[i] != (uint8_t)want++;
        }
    }
    printf("held %u\n", (unsigned)n);
    /* many wraps, a put and a short get interleaved */
    for (i = 0; i < 10u * SR_RING_SIZE; i++) {
        uint32_t k, got;
        sr_ring_put(&r, (uint8_t)(i * 7u));
        sr_ring_put(&r, (uint8_t)(i * 7u + 1u));
        got = sr_ring_get(&r, out, 2);
        for (k = 0; k < got; k++) {
            bad += out[k] != (uint8_t)(i * 7u + k);
        }
        bad += got != 2u;
    }
    printf("bad %u\n", (unsigned)bad);
    return 0;
}
"""


def _cc(tmp_path: Path, *defs: str) -> subprocess.CompletedProcess[str]:
    cc = require_tool("cc")
    (tmp_path / "ring.c").write_text(PROG)
    return subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Wconversion",
                           "-Werror", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                           *defs, f"-I{ROOT / 'firmware' / 'boards' / 'shared'}",
                           str(tmp_path / "ring.c"), "-o", str(tmp_path / "ring")],
                          capture_output=True, text=True, check=False)


def test_ring_order_capacity_and_wrap(tmp_path: Path) -> None:
    for size in (1024, 16):
        r = _cc(tmp_path, f"-DSR_RING_SIZE={size}u")
        assert r.returncode == 0, r.stderr
        run = subprocess.run([str(tmp_path / "ring")], capture_output=True, text=True,
                             timeout=60, check=False)
        assert run.returncode == 0, run.stderr
        assert run.stdout.split("\n")[:2] == [f"held {size - 1}", "bad 0"], run.stdout


def test_ring_size_must_be_a_power_of_two(tmp_path: Path) -> None:
    r = _cc(tmp_path, "-DSR_RING_SIZE=1000u")
    assert r.returncode != 0 and "power of two" in r.stderr, r.stderr


def test_bare_metal_boards_share_it() -> None:
    """No board keeps a ring of its own (the one it had: rx_head / rx_tail)."""
    for board in (ROOT / "firmware" / "boards").glob("*/board.c"):
        text = board.read_text()
        assert "rx_head" not in text and "rx_tail" not in text, board
    for name in ("rp2040-pico", "stm32f411-blackpill"):  # interrupt-driven receive
        text = (ROOT / "firmware" / "boards" / name / "board.c").read_text()
        assert '#include "sr_ring.h"' in text and "sr_ring_put(" in text, name
