"""`make flash BOARD=stm32f411-blackpill` (dfu-util) judges dfu-util by what
it printed: dfu-util 0.9 exits 74 ("Error during download get_status")
after a complete download with `:leave`, which is a good flash and gets a
note; any other failure stays one. The decision
(firmware/boards/stm32f411-blackpill/dfu_flash.py `verdict`) is checked on
transcripts, and the make recipe end to end with a stand-in dfu-util."""
from __future__ import annotations

import importlib.util
import stat
import subprocess
from pathlib import Path

import pytest

from helpers import BUILD, ROOT

SCRIPT = ROOT / "firmware" / "boards" / "stm32f411-blackpill" / "dfu_flash.py"

HEAD = """dfu-util 0.9

Opening DFU capable USB device...
ID 0483:df11
Run-time device DFU version 011a
Claiming USB DFU Interface...
Setting Alternate Setting #0 ...
Determining device status: state = dfuIDLE, status = 0
dfuIDLE, continuing
DFU mode device DFU version 011a
Device returned transfer size 2048
DfuSe interface name: "Internal Flash  "
Downloading to address = 0x08000000, size = 61234
"""
GOOD_LEAVE_09 = HEAD + """Download\t[=========================] 100%        61234 bytes
Download done.
File downloaded successfully
Transitioning to dfuMANIFEST state
dfu-util: Error during download get_status
"""
GOOD_NEWER = HEAD + """Download\t[=========================] 100%        61234 bytes
Download done.
File downloaded successfully
Submitting leave request...
Transitioning to dfuMANIFEST state
"""
NO_DEVICE = """dfu-util 0.9

dfu-util: No DFU capable USB device available
"""
CUT_OFF = HEAD + """Download\t[=========                ]  36%        22528 bytes
dfu-util: Error during download get_status
"""
WRITE_FAILED_AFTER = HEAD + """Download\t[=========================] 100%        61234 bytes
Download done.
File downloaded successfully
dfu-util: can't detach
"""


def _module():
    spec = importlib.util.spec_from_file_location("dfu_flash", SCRIPT)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("rc, output, want, noted", [
    (74, GOOD_LEAVE_09, 0, True),     # 0.9 after a good flash: success, with the note
    (0, GOOD_NEWER, 0, False),        # later dfu-util: nothing to explain
    (74, NO_DEVICE, 74, False),       # no board in DFU: a failure
    (74, CUT_OFF, 74, False),         # the download broke off: a failure
    (74, WRITE_FAILED_AFTER, 74, False),  # 74 for another reason after the download
    (1, GOOD_LEAVE_09, 1, False),     # only status 74 is the 0.9 case
    (64, "dfu-util: Invalid option\n", 64, False),
])
def test_verdict(rc: int, output: str, want: int, noted: bool) -> None:
    status, note = _module().verdict(rc, output)
    assert status == want
    assert (note is not None) == noted
    if note:
        assert "dfu-util exited 74" in note and "image was written" in note


def _fake_dfu_util(tmp_path: Path, transcript: str, rc: int) -> Path:
    (tmp_path / "transcript.txt").write_text(transcript)
    fake = tmp_path / "dfu-util"
    fake.write_text("#!/bin/sh\n"
                    f'echo "$@" > "{tmp_path}/args.txt"\n'
                    f'cat "{tmp_path}/transcript.txt"\n'
                    f"exit {rc}\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    return fake


def _make_flash(fake: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["make", "--no-print-directory", "-s", "-C", str(ROOT),
                           "flash-stm32f411-blackpill", f"DFU_UTIL={fake}", f"BUILD={BUILD}"],
                          capture_output=True, text=True, timeout=60, check=False)


def test_make_flash_takes_dfu_util_09_exit_74_for_success(tmp_path: Path) -> None:
    fake = _fake_dfu_util(tmp_path, GOOD_LEAVE_09, 74)
    r = _make_flash(fake)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "File downloaded successfully" in r.stdout  # dfu-util's output passed through
    assert "flash: note: dfu-util exited 74" in r.stderr
    args = (tmp_path / "args.txt").read_text().split()
    assert args[:6] == ["-a", "0", "-d", "0483:df11", "-s", "0x08000000:leave"]
    assert args[6] == "-D" and args[7].endswith("stm32f411-blackpill/firmware.bin")


def test_make_flash_fails_when_dfu_util_really_failed(tmp_path: Path) -> None:
    fake = _fake_dfu_util(tmp_path, NO_DEVICE, 74)
    r = _make_flash(fake)
    assert r.returncode != 0
    assert "No DFU capable USB device" in r.stdout
    assert "flash: dfu-util failed (exit status 74)" in r.stderr
