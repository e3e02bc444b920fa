#!/usr/bin/env python3
"""Run dfu-util for `make flash`, and judge its result by what it printed.

    dfu_flash.py [--dfu-util PATH] -- DFU-UTIL-ARGUMENTS...

With `-s 0x08000000:leave` the STM32 ROM bootloader starts the new image as
soon as it gets the leave request, without answering dfu-util's last status
request. dfu-util 0.9 (Debian 11, Ubuntu 22.04) then prints "Error during
download get_status" and exits 74 (EX_IOERR), although it had printed "File
downloaded successfully" just before; later versions do not complain. So
exit status 74 after that line is a good flash, said with a note, and
every other failure stays a failure. dfu-util's output is passed through as
it comes (its progress bars included).
"""
from __future__ import annotations

import argparse
import subprocess
import sys

EX_IOERR = 74
DONE = "File downloaded successfully"
LEAVE_STATUS = "Error during download get_status"
NOTE = ("flash: note: dfu-util exited 74 (\"" + LEAVE_STATUS + "\") after \"" + DONE + "\": "
        "the board left DFU on :leave before answering the last status request, as "
        "dfu-util 0.9 reports it; the image was written and is running")


def verdict(returncode: int, output: str) -> tuple[int, str | None]:
    """The exit status `make flash` should have, and a note to print (or
    None), for dfu-util's exit status and everything it printed."""
    if returncode == EX_IOERR and DONE in output:
        tail = output[output.rindex(DONE):]
        if LEAVE_STATUS in tail:
            return 0, NOTE
    return returncode, None


def run(cmd: list[str]) -> tuple[int, str]:
    """Run cmd with its stdout and stderr passed through; (status, output)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    assert proc.stdout is not None
    seen = bytearray()
    out = sys.stdout.buffer
    while True:
        chunk = proc.stdout.read1(4096)
        if not chunk:
            break
        seen += chunk
        out.write(chunk)
        out.flush()
    return proc.wait(), seen.decode("utf-8", "replace")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dfu-util", default="dfu-util", help="the dfu-util to run")
    ap.add_argument("args", nargs=argparse.REMAINDER, help="dfu-util's arguments (after --)")
    a = ap.parse_args(argv)
    args = a.args[1:] if a.args[:1] == ["--"] else a.args
    try:
        rc, output = run([a.dfu_util, *args])
    except OSError as e:
        print(f"flash: cannot run {a.dfu_util}: {e.strerror} (apt-get install dfu-util)",
              file=sys.stderr)
        return 2
    status, note = verdict(rc, output)
    if note:
        print(note, file=sys.stderr)
    elif status:
        print(f"flash: dfu-util failed (exit status {status})", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())
