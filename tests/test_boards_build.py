"""Every board builds warning-free (-Werror with the project's warning set):

- linux-spidev against libgpiod v1 (the installed libgpiod-dev) and against
  the v2 API (libgpiod 2.x C sources as vendored in PyPI's `gpiod` sdist,
  compiled here into a static library) - both link and run far enough to
  report their GPIO API and a clear error for a missing chip, a label no
  chip has, and (on a machine without GPIO chips) the default chip;
- stm32f411-blackpill links and fits the STM32F411CE (512 KiB flash,
  128 KiB RAM) with a 32 KiB scene capacity, rp2040-pico its 256 KiB of
  RAM with 80 KiB; mps2-an385 links (1 MiB); lm3s6965evb fits its
  256 KiB / 64 KiB with an 8 KiB scene capacity;
- no firmware image links a soft-float helper (no float in firmware/), and
  each vector table points at RAM for the stack and at Thumb code for reset.
"""
from __future__ import annotations

import os
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import BUILD, ROOT, require_all, require_tool

pytestmark = [pytest.mark.slow, pytest.mark.cross, pytest.mark.build]

FW = BUILD / "fw"
MAKE = ["make", "--no-print-directory", "-s", "-C", str(ROOT)]


def _make(*args: str) -> None:
    r = subprocess.run([*MAKE, *args], capture_output=True, text=True, check=False)
    assert r.returncode == 0, f"make {' '.join(args)} failed:\n{r.stdout}\n{r.stderr}"
    assert "warning:" not in r.stderr, r.stderr


def _run(cmd: list[str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=30, check=False)


# ---- linux-spidev -------------------------------------------------------

def test_linux_spidev_libgpiod_v1() -> None:
    if (shutil.which("pkg-config") is None
            or _run(["pkg-config", "--exists", "libgpiod"]).returncode):
        msg = "libgpiod-dev (v1) not installed"
        if require_all():
            pytest.fail(msg)
        pytest.skip(msg)
    version = _run(["pkg-config", "--modversion", "libgpiod"]).stdout.strip()
    assert version.startswith("1."), f"expected libgpiod 1.x here, found {version}"
    _make("fw-linux-spidev", "GPIOD_API=1", f"LX_OUT={FW}/linux-spidev-v1")
    exe = FW / "linux-spidev-v1" / "scanray-spidev"
    assert "libgpiod v1" in _run([str(exe), "--help"]).stdout
    r = _run([str(exe), "--gpiochip", "gpiochip77"])
    assert r.returncode == 1
    assert "GPIO chip gpiochip77" in r.stderr and "gpiodetect" in r.stderr
    _check_chip_choice(exe)


@pytest.fixture(scope="module")
def libgpiod_v2() -> tuple[Path, Path]:
    """(include dir, static library) of libgpiod v2 from the `gpiod` sdist."""
    cache = BUILD / "gpiod-v2"
    lib = cache / "libgpiod.a"
    inc = cache / "include"
    if lib.exists() and (inc / "gpiod.h").exists():
        return inc, lib
    cache.mkdir(parents=True, exist_ok=True)
    dl = cache / "sdist"
    r = subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps", "--no-binary",
                        ":all:", "gpiod>=2.1", "-d", str(dl)], capture_output=True, text=True,
                       timeout=300, check=False)
    tarballs = sorted(dl.glob("gpiod-*.tar.gz"))
    if r.returncode or not tarballs:
        msg = f"cannot download the gpiod sdist from PyPI: {r.stderr.strip()[-300:]}"
        if require_all():
            pytest.fail(msg)
        pytest.skip(msg)
    src = cache / "src"
    shutil.rmtree(src, ignore_errors=True)
    src.mkdir()
    subprocess.run(["tar", "xzf", str(tarballs[-1]), "-C", str(src), "--strip-components=1"],
                   check=True)
    vfile = src / "libgpiod-version.txt"
    version = vfile.read_text().strip() if vfile.exists() else "2"
    objs = []
    for c in sorted((src / "lib").glob("*.c")):
        o = cache / (c.stem + ".o")
        subprocess.run([os.environ.get("CC", "cc"), "-O2", "-D_GNU_SOURCE",
                        f'-DGPIOD_API_VERSION_STR="{version}"', f"-I{src / 'include'}",
                        f"-I{src / 'lib'}", "-c", str(c), "-o", str(o)], check=True)
        objs.append(str(o))
    subprocess.run(["ar", "rcs", str(lib), *objs], check=True)
    shutil.rmtree(inc, ignore_errors=True)
    shutil.copytree(src / "include", inc)
    return inc, lib


def test_linux_spidev_libgpiod_v2(libgpiod_v2: tuple[Path, Path]) -> None:
    inc, lib = libgpiod_v2
    header = (inc / "gpiod.h").read_text()
    assert "gpiod_chip_request_lines" in header, "not the v2 API"
    _make("fw-linux-spidev", "GPIOD_API=2", f"GPIOD_CFLAGS=-I{inc}", f"GPIOD_LIBS={lib}",
          f"LX_OUT={FW}/linux-spidev-v2")
    exe = FW / "linux-spidev-v2" / "scanray-spidev"
    assert "libgpiod v2" in _run([str(exe), "--help"]).stdout
    r = _run([str(exe), "--gpiochip", "gpiochip77"])
    assert r.returncode == 1
    assert "/dev/gpiochip77" in r.stderr and "gpiodetect" in r.stderr
    r = _run([str(exe), "--gpiochip", "pinctrl-nowhere"])
    assert r.returncode == 1
    assert "GPIO chip pinctrl-nowhere: no chip has that name or label" in r.stderr, r.stderr
    _check_chip_choice(exe)


def _check_chip_choice(exe: Path) -> None:
    """--help names the label order and mode 3; with no chips in /dev the
    default falls back to gpiochip0 and says so."""
    out = _run([str(exe), "--help"]).stdout
    assert "pinctrl-rp1" in out and "SPI mode 0..3 [3" in out, out
    if not list(Path("/dev").glob("gpiochip*")):
        r = _run([str(exe)])
        assert r.returncode == 1 and "gpiochip0" in r.stderr, r.stderr


def test_linux_spidev_rejects_bad_options() -> None:
    exe = FW / "linux-spidev-v1" / "scanray-spidev"
    if not exe.exists():
        pytest.skip("the v1 build did not run")
    for args, text in [(["--panel", "st7789-1x1"], "not a known panel"),
                       (["--rotation", "5"], "--rotation"),
                       (["--mode", "x"], "--mode"),
                       (["--dc"], "needs a value"),
                       (["--frobnicate", "1"], "unknown option")]:
        r = _run([str(exe), *args])
        assert r.returncode == 2 and text in r.stderr, (args, r.stderr)


# ---- bare-metal images --------------------------------------------------

def _sections(elf: Path) -> dict[str, tuple[int, int]]:
    out = _run(["arm-none-eabi-size", "-A", str(elf)]).stdout
    return {m.group(1): (int(m.group(2)), int(m.group(3)))
            for m in re.finditer(r"^(\.\S+)\s+(\d+)\s+(\d+)", out, re.M)}


def _symbols(elf: Path) -> dict[str, int]:
    out = _run(["arm-none-eabi-nm", str(elf)]).stdout
    return {p[2]: int(p[0], 16) for p in (ln.split() for ln in out.splitlines()) if len(p) == 3}


@pytest.mark.parametrize("board, flash, ram, capacity", [
    ("stm32f411-blackpill", (0x08000000, 512 * 1024), (0x20000000, 128 * 1024), 32768),
    ("mps2-an385", (0x00000000, 4 * 1024 * 1024), (0x20000000, 4 * 1024 * 1024), 1048576),
    ("lm3s6965evb", (0x00000000, 256 * 1024), (0x20000000, 64 * 1024), 8192),
    ("rp2040-pico", (0x10000000, 2 * 1024 * 1024), (0x20000000, 256 * 1024), 81920),
])
def test_bare_metal_image_links_and_fits(board: str, flash: tuple[int, int],
                                         ram: tuple[int, int], capacity: int,
                                         tmp_path: Path) -> None:
    require_tool("arm-none-eabi-gcc")
    _make(f"fw-{board}")
    elf = FW / board / "firmware.elf"
    sec = _sections(elf)
    boot = sec.get(".sr_boot", (0, 0))[0]  # a boot block before the vector table
    text = boot + sec[".text"][0] + sec.get(".ARM.exidx", (0, 0))[0] + sec[".data"][0]
    ram_used = sec[".data"][0] + sec[".bss"][0] + sec[".stack"][0] + sec.get(".vpanel", (0, 0))[0]
    assert text <= flash[1], f"{board}: {text} bytes of flash > {flash[1]}"
    assert ram_used <= ram[1], f"{board}: {ram_used} bytes of RAM > {ram[1]}"
    syms = _symbols(elf)
    floats = sorted(s for s in syms if re.match(r"__aeabi_[fd]|__(add|sub|mul|div)[sd]f3", s))
    assert not floats, f"{board}: soft-float helpers linked: {floats}"
    blob = (FW / board / "firmware.bin").read_bytes()
    sp, reset = struct.unpack_from("<II", blob, boot)
    assert ram[0] < sp <= ram[0] + ram[1] and sp == syms["_estack"]
    assert reset & 1 and flash[0] <= (reset & ~1) < flash[0] + text
    assert (reset & ~1) == syms["Reset_Handler"]
    # the scene capacity the app reports is what the image holds
    dump = tmp_path / "sr_info.bin"
    subprocess.run(["arm-none-eabi-objcopy", f"--dump-section=.sr_info={dump}", str(elf),
                    str(tmp_path / "scratch.elf")], capture_output=True, check=True)
    info = dump.read_bytes()
    magic, arena, staging, _gram = struct.unpack("<4I", info[:16])
    assert magic == 0x53524946
    # two blob buffers (meshes are drawn from the running scene's blob) and
    # two arenas, each able to hold any scene's records
    assert staging == 2 * capacity, f"{board}: blob buffers {staging}, want 2 x {capacity}"
    assert arena >= 2 * min(capacity + capacity // 4, 23000)


def test_stm32_spi_hz_option_reaches_the_image(tmp_path: Path) -> None:
    """`make firmware BOARD=stm32f411-blackpill SPI_HZ=N` hands N to the image
    build (as PANEL, ROTATION and LINK_BAUD are), which compiles it in as
    SR_BOARD_SPI_HZ; without it the panel's own limit is used (0). Dry runs:
    nothing is built."""
    def dry(*args: str) -> str:
        r = subprocess.run([*MAKE, "-n", *args], capture_output=True, text=True,
                           check=False, cwd=ROOT)
        assert r.returncode == 0, r.stderr
        return r.stdout

    assert "SPI_HZ=12500000" in dry("fw-stm32f411-blackpill", "SPI_HZ=12500000")
    # an empty build directory: a dry run then shows every compile with its flags
    image = ["-f", "firmware/boards/fw.mk", "FW_BOARD=stm32f411-blackpill", f"BUILD={tmp_path}"]
    assert "-DSR_BOARD_SPI_HZ=12500000u" in dry(*image, "SPI_HZ=12500000")
    assert "-DSR_BOARD_SPI_HZ=0u" in dry(*image)
