"""The rp2040-pico image and its tools: the UF2 file parses back to the
flash image (RP2040 family, 256-byte blocks from 0x10000000), the boot
block carries the CRC the bootrom checks (computed here bit by bit, not with
the tool's own function), the vector table follows it; the emulator runner
refuses an image with a bad boot CRC and fails the run on an emulator
warning or on the firmware's fault marker (tiny images assembled here)."""
from __future__ import annotations

import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers import ROOT, free_port, require_tool
from rp2040_helpers import IMAGE, UF2, build, runner_command

pytestmark = [pytest.mark.slow, pytest.mark.rp2040, pytest.mark.cross]

UF2_TOOL = ROOT / "firmware" / "boards" / "rp2040-pico" / "uf2.py"


def crc32_mpeg2_bitwise(data: bytes) -> int:
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7) if crc & 0x80000000 else crc << 1
            crc &= 0xFFFFFFFF
    return crc


def test_crc_matches_the_known_check_value() -> None:
    assert crc32_mpeg2_bitwise(b"123456789") == 0x0376E6E7  # CRC-32/MPEG-2 check


def test_uf2_parses_back_to_the_flash_image() -> None:
    build("fw-rp2040-pico")
    image, uf2 = IMAGE.read_bytes(), UF2.read_bytes()
    assert len(uf2) % 512 == 0
    n = len(uf2) // 512
    assert n == (len(image) + 255) // 256
    payload = bytearray()
    for i in range(n):
        blk = uf2[i * 512:(i + 1) * 512]
        m0, m1, flags, addr, size, no, total, family = struct.unpack_from("<8I", blk)
        assert (m0, m1) == (0x0A324655, 0x9E5D5157)
        assert struct.unpack_from("<I", blk, 508)[0] == 0x0AB16F30
        assert flags == 0x2000 and family == 0xE48BFF56  # family ID present: RP2040
        assert (addr, size, no, total) == (0x10000000 + 256 * i, 256, i, n)
        payload += blk[32:32 + size]
    assert bytes(payload[:len(image)]) == image
    assert not any(payload[len(image):])
    # The boot block: the CRC the bootrom checks, then the vector table.
    assert struct.unpack_from("<I", image, 252)[0] == crc32_mpeg2_bitwise(image[:252])
    sp, reset = struct.unpack_from("<2I", image, 256)
    assert 0x20000000 < sp <= 0x20040000
    assert reset & 1 and 0x10000100 < reset < 0x10000000 + len(image)


def test_uf2_tool_refuses_a_short_image(tmp_path: Path) -> None:
    short = tmp_path / "short.bin"
    short.write_bytes(b"\0" * 100)
    r = subprocess.run([sys.executable, str(UF2_TOOL), str(short), "-o", str(tmp_path / "x.uf2")],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 2 and "uf2: error:" in r.stderr and "Traceback" not in r.stderr
    assert short.read_bytes() == b"\0" * 100  # not touched
    assert not (tmp_path / "x.uf2").exists()


def _run(image: Path, *options: str, seconds: float = 60) -> subprocess.CompletedProcess:
    """The runner on image with one client connected until it ends."""
    port = free_port()
    proc = subprocess.Popen(runner_command(image, port, "--timeout", str(seconds), *options),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        for _ in range(200):
            try:
                with socket.create_connection(("127.0.0.1", port), timeout=0.1) as s:
                    s.settimeout(seconds)
                    try:
                        while s.recv(4096):
                            pass
                    except OSError:
                        pass
                break
            except OSError:
                if proc.poll() is not None:
                    break
                time.sleep(0.05)
        out, _ = proc.communicate(timeout=seconds + 10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, "")


def _tiny_image(tmp_path: Path, body: str) -> Path:
    """A boot block of our own that runs `body` (Thumb assembly), CRC set."""
    require_tool("arm-none-eabi-gcc")
    src = tmp_path / "t.S"
    src.write_text(".syntax unified\n.cpu cortex-m0plus\n.thumb\n.global _start\n_start:\n"
                   + body + "\n1: b 1b\n.ltorg\n")
    elf, raw = tmp_path / "t.elf", tmp_path / "t.bin"
    subprocess.run(["arm-none-eabi-gcc", "-nostdlib", "-Wl,-Ttext=0x20041f00",
                    "-Wl,--no-warn-rwx-segments", "-o", str(elf), str(src)], check=True)
    subprocess.run(["arm-none-eabi-objcopy", "-O", "binary", str(elf), str(raw)], check=True)
    code = raw.read_bytes()
    assert len(code) <= 252
    block = code.ljust(252, b"\0")
    image = tmp_path / "image.bin"
    image.write_bytes(block + struct.pack("<I", crc32_mpeg2_bitwise(block)))
    return image


def test_runner_refuses_a_bad_boot_crc(tmp_path: Path) -> None:
    build("fw-rp2040-pico", "rp2040-emulator")
    bad = bytearray(IMAGE.read_bytes())
    bad[8] ^= 0x01
    image = tmp_path / "bad.bin"
    image.write_bytes(bytes(bad))
    r = subprocess.run(runner_command(image, free_port()), capture_output=True, text=True,
                       timeout=30, check=False)
    assert r.returncode == 2 and "bootrom would not start this image" in r.stderr, r.stderr


def test_an_emulator_warning_fails_the_run(tmp_path: Path) -> None:
    build("rp2040-emulator")
    # ROSC (0x40060000) is a register block rp2040js leaves unimplemented.
    image = _tiny_image(tmp_path, "ldr r0, =0x40060000\nldr r1, [r0]")
    r = _run(image)
    assert r.returncode == 3 and "emulator warning" in r.stdout, r.stdout


@pytest.mark.parametrize("exception", [3, 0])
def test_the_fault_marker_fails_the_run(tmp_path: Path, exception: int) -> None:
    build("rp2040-emulator")
    image = _tiny_image(tmp_path, f"ldr r0, =0x4005800c\nldr r1, =0x5ca1f00{exception}\n"
                                  "str r1, [r0]")
    r = _run(image)
    assert r.returncode == 4 and f"firmware fault (exception {exception})" in r.stdout, r.stdout


# GP8 (DC) and GP9 (CS) as SIO outputs, both low; SPI1 (the default pack's)
# in 8-bit mode 3 at clk_peri / 2; one command byte; then DC goes high -
# at once (racy) or after BSY clears (right) - and, 100 loops later, the
# fault marker with exception 7 ends the run.
_SPI_PROLOGUE = """
ldr r0, =0x40014044
movs r1, #5
str r1, [r0]
str r1, [r0, #8]
ldr r0, =0xd0000000
ldr r1, =0x300
str r1, [r0, #0x24]
str r1, [r0, #0x18]
ldr r2, =0x40040000
movs r3, #2
str r3, [r2, #0x10]
movs r3, #0xc7
str r3, [r2, #0]
movs r3, #2
str r3, [r2, #4]
movs r3, #0x2a
str r3, [r2, #8]
"""
_WAIT_BSY = """
2: ldr r3, [r2, #0xc]
movs r4, #0x10
tst r3, r4
bne 2b
"""
_DC_HIGH_AND_END = """
ldr r1, =0x100
str r1, [r0, #0x14]
movs r5, #100
3: subs r5, #1
bne 3b
ldr r0, =0x4005800c
ldr r1, =0x5ca1f007
str r1, [r0]
"""


@pytest.mark.parametrize("wait_bsy, instant, status", [
    (False, False, 5),  # the race, caught in timed mode
    (True, False, 4),   # done right: no SPI error, the run ends at the marker
    (False, True, 4),   # instant SPI cannot see the race: why the tests use timed mode
])
def test_timed_spi_catches_dc_changing_mid_frame(tmp_path: Path, wait_bsy: bool, instant: bool,
                                                 status: int) -> None:
    build("rp2040-emulator")
    image = _tiny_image(tmp_path, _SPI_PROLOGUE + (_WAIT_BSY if wait_bsy else "") +
                        _DC_HIGH_AND_END)
    r = _run(image, *(["--instant-spi"] if instant else []))
    assert r.returncode == status, r.stdout
    if status == 5:
        assert "DC changed while a frame was on the wire" in r.stdout
    else:
        assert "firmware fault (exception 7)" in r.stdout and "SPI:" not in r.stdout


def test_make_flash_copies_the_uf2_to_an_rpi_rp2_drive(tmp_path: Path) -> None:
    build("fw-rp2040-pico")
    drive = tmp_path / "RPI-RP2"
    drive.mkdir()
    (drive / "INFO_UF2.TXT").write_text("UF2 Bootloader v3.0\nModel: Raspberry Pi RP2\n"
                                        "Board-ID: RPI-RP2\n")
    r = subprocess.run(["make", "--no-print-directory", "-s", "flash", "BOARD=rp2040-pico",
                        f"RP2040_DRIVE={drive}"], cwd=ROOT, capture_output=True, text=True,
                       check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (drive / "firmware.uf2").read_bytes() == UF2.read_bytes()


def test_make_flash_refuses_a_folder_that_is_not_the_drive(tmp_path: Path) -> None:
    build("fw-rp2040-pico")
    r = subprocess.run(["make", "--no-print-directory", "-s", "flash", "BOARD=rp2040-pico",
                        f"RP2040_DRIVE={tmp_path}"], cwd=ROOT, capture_output=True, text=True,
                       check=False)
    assert r.returncode != 0 and "not an RPI-RP2 drive" in r.stdout + r.stderr
    assert not (tmp_path / "firmware.uf2").exists()
