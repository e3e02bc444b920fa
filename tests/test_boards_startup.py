"""The bare-metal startup (firmware/boards/cortex-m/startup.c) takes over the
vector table even when a bootloader jumps to the image without a reset, as
the STM32 DFU ROM does after `dfu-util ... :leave`.

Under QEMU's mps2-an385 a stand-in for that ROM runs first: the image's
reset vector is patched to point at it, it sets VTOR to its own table
(every handler of which reports "the ROM's vector table took an exception"
and ends QEMU with a failure) and jumps to the image's Reset_Handler. The
image is a probe built from the real startup.c and systick.c that waits
until the SysTick counter has passed three wraps - which takes at least two
SysTick interrupts (a reading counts one pending wrap itself, never two;
the probe shortens the reload so they come soon) - and then exits with
success. Without the VTOR write the first interrupt
lands in the stand-in ROM's table.
"""
from __future__ import annotations

import struct
import subprocess
from pathlib import Path

import pytest

from helpers import ROOT, require_tool

pytestmark = [pytest.mark.slow, pytest.mark.qemu, pytest.mark.cross]

B = ROOT / "firmware" / "boards"
ROM_AT = 0x00300000  # in the mps2-an385's 4 MiB of code SSRAM, above the probe

PROBE_C = r"""
#include <stdint.h>
#include "cortexm.h"
#include "semihost.h"

void sr_board_fault(uint32_t exception);
void sr_board_irq(uint32_t irq);
void sr_board_fault(uint32_t exception)
{
    sr_sh_put_dec("probe: fault ", exception);
    sr_sh_exit(0);
}
void sr_board_irq(uint32_t irq) { sr_sh_put_dec("probe: irq ", irq); sr_sh_exit(0); }

int main(void)
{
    sr_systick_init();
    SYST_RVR = 0xFFFFu; /* wrap every 2^16 ticks, not 2^24: the same interrupts, sooner */
    SYST_CVR = 0u;
    while (sr_systick_now64() < (3ull << 24)) {
    }
    sr_sh_put_dec("probe: wraps ", (uint32_t)(sr_systick_now64() >> 24));
    sr_sh_exit(1);
    return 0;
}
"""

ROM_S = r"""
    .syntax unified
    .cpu cortex-m3
    .thumb
    .text
    .global rom_reset
    .balign 512
rom_table:
    .word 0x20001000
    .word rom_reset + 1
    .rept 110
    .word rom_handler + 1
    .endr
    .thumb_func
rom_reset:
    ldr r0, =0xE000ED08     /* VTOR: the ROM's own table, as a bootloader leaves it */
    ldr r1, =rom_table
    str r1, [r0]
    dsb
    isb
    ldr r0, =APP_RESET
    bx r0
    .thumb_func
rom_handler:
    movs r0, #4             /* SYS_WRITE0 */
    ldr r1, =rom_msg
    bkpt 0xab
    movs r0, #0x18          /* SYS_EXIT, run-time error: QEMU exits 1 */
    ldr r1, =0x20023
    bkpt 0xab
1:  b 1b
    .ltorg
rom_msg:
    .asciz "probe: the ROM's vector table took an exception\n"
"""


def _build(tmp_path: Path) -> tuple[Path, Path]:
    cc = require_tool("arm-none-eabi-gcc")
    objcopy = require_tool("arm-none-eabi-objcopy")
    nm = require_tool("arm-none-eabi-nm")
    (tmp_path / "probe.c").write_text(PROBE_C)
    elf = tmp_path / "probe.elf"
    subprocess.run([cc, "-mcpu=cortex-m3", "-mthumb", "-O2", "-std=c99", "-Wall", "-Wextra",
                    "-Werror", f"-I{B / 'cortex-m'}", f"-I{B / 'shared'}", "-nostartfiles",
                    "--specs=nano.specs", f"-L{B / 'cortex-m'}",
                    f"-T{B / 'mps2-an385' / 'mps2.ld'}",
                    "-Wl,--no-warn-rwx-segments", str(tmp_path / "probe.c"),
                    str(B / "cortex-m" / "startup.c"), str(B / "cortex-m" / "systick.c"),
                    str(B / "cortex-m" / "semihost.c"), "-o", str(elf)], check=True)
    syms = syms_of(elf, nm)
    (tmp_path / "rom.S").write_text(ROM_S)
    rom_elf = tmp_path / "rom.elf"
    subprocess.run([cc, "-mcpu=cortex-m3", "-mthumb", "-nostdlib", "-nostartfiles",
                    f"-Wl,-Ttext={ROM_AT:#x}",
                    f"-Wl,--defsym=APP_RESET={syms['Reset_Handler'] | 1:#x}",
                    "-Wl,-e,rom_reset", "-Wl,--no-warn-rwx-segments", str(tmp_path / "rom.S"),
                    "-o", str(rom_elf)], check=True)
    rom = tmp_path / "rom.bin"
    subprocess.run([objcopy, "-O", "binary", str(rom_elf), str(rom)], check=True)
    image = tmp_path / "probe.bin"
    subprocess.run([objcopy, "-O", "binary", str(elf), str(image)], check=True)
    blob = bytearray(image.read_bytes())
    rom_reset = syms_of(rom_elf, nm)["rom_reset"]
    struct.pack_into("<I", blob, 4, rom_reset | 1)  # reset enters the stand-in ROM
    image.write_bytes(bytes(blob))
    return image, rom


def syms_of(elf: Path, nm: str) -> dict[str, int]:
    out = subprocess.run([nm, str(elf)], capture_output=True, text=True, check=True).stdout
    return {p[2]: int(p[0], 16) for p in (ln.split() for ln in out.splitlines()) if len(p) == 3}


def test_interrupts_reach_the_image_after_a_jump_from_a_bootloader(tmp_path: Path) -> None:
    qemu = require_tool("qemu-system-arm")
    image, rom = _build(tmp_path)
    r = subprocess.run([qemu, "-M", "mps2-an385", "-icount", "shift=0", "-display", "none",
                        "-monitor", "none", "-serial", "null", "-semihosting-config",
                        "enable=on,target=native",
                        "-device", f"loader,file={image},addr=0x0",
                        "-device", f"loader,file={rom},addr={ROM_AT:#x}"],
                       capture_output=True, text=True, timeout=120, check=False)
    out = r.stdout + r.stderr
    assert "ROM's vector table" not in out, out
    assert r.returncode == 0 and "probe: wraps 3" in out, out
