#!/usr/bin/env python3
"""Host CPU an idle emulated board costs: start the firmware under
firmware/boards/mps2-an385/qemu_run.py, run one `scanray info` (the guest
starts with the first client), wait a second, then read QEMU's utime+stime
from /proc/PID/stat over SECONDS and print it as a share of one core.

    tools/qemu_idle_cpu.py [--machine mps2-an385|lm3s6965evb] [--seconds 5] [ELF]

A measurement for people, not a test (it depends on the machine); Linux only.
"""
from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("elf", nargs="?")
    ap.add_argument("--machine", default="mps2-an385", choices=["mps2-an385", "lm3s6965evb"])
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args()
    elf = Path(args.elf or ROOT / "build" / "fw" / args.machine / "firmware.elf")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tempfile.TemporaryFile("w+") as log:
        runner = subprocess.Popen(
            [sys.executable, str(ROOT / "firmware/boards/mps2-an385/qemu_run.py"), "--machine",
             args.machine, "--port", str(port), "--timeout", str(args.seconds + 60), str(elf)],
            stdout=log, stderr=log)
        try:
            url = f"socket://127.0.0.1:{port}"
            for _ in range(100):
                r = subprocess.run([str(ROOT / ".venv/bin/scanray"), "info", "--port", url],
                                   capture_output=True, text=True, timeout=60, check=False)
                if r.returncode == 0:
                    break
                time.sleep(0.2)
            else:
                log.seek(0)
                print(f"qemu_idle_cpu: the board did not answer: {r.stderr}{log.read()}",
                      file=sys.stderr)
                return 1
            qemu = int(subprocess.check_output(["pgrep", "-P", str(runner.pid)]).split()[0])
            time.sleep(1.0)
            c0, t0 = cpu_seconds(qemu), time.monotonic()
            time.sleep(args.seconds)
            c1, t1 = cpu_seconds(qemu), time.monotonic()
        finally:
            runner.terminate()
            runner.wait(timeout=30)
    print(f"{args.machine}: idle QEMU used {100 * (c1 - c0) / (t1 - t0):.1f}% of a core "
          f"over {t1 - t0:.1f} s ({elf})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
