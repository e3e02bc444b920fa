#!/usr/bin/env python3
"""Run the mps2-an385 (or lm3s6965evb) firmware under QEMU, its link on a TCP port.

    qemu_run.py [--machine mps2-an385] [--port 4444] [--host 127.0.0.1] [--once]
                [--qmp PATH] [--timeout S] firmware.elf

QEMU runs with instruction counting (-icount shift=0: one instruction is one
nanosecond of virtual time, so the firmware's SysTick counts instructions)
and semihosting (the firmware's messages and its exit status). UART0 is a
server socket that QEMU waits on before the guest starts; this wrapper
listens on HOST:PORT, and when a client connects it joins the client to
QEMU's socket and pumps bytes both ways. Like a board, it stays up: when a
client leaves it waits for the next, the guest running on, so one CLI
command after another talks to the same board. It stops QEMU on Ctrl-C or
SIGTERM, after --timeout seconds, or (with --once, for scripts) when the
first link closes. (--keep, the old opt-in to serving client after client,
is accepted and changes nothing.) Exit status: QEMU's (the
firmware's semihosting exit status) if it ended by itself, else 0 after a
closed link, 130 after Ctrl-C, 124 after the timeout.
"""
from __future__ import annotations

import argparse
import os
import selectors
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time


def qemu_command(qemu: str, machine: str, elf: str, chardev: str, qmp: str | None) -> list[str]:
    cmd = [qemu, "-M", machine, "-icount", "shift=0", "-display", "none",
           "-monitor", "none", "-serial", chardev,
           "-semihosting-config", "enable=on,target=native", "-kernel", elf]
    if qmp:  # a QMP socket, e.g. for `screendump` of the lm3s6965evb's OLED
        cmd += ["-qmp", f"unix:{qmp},server=on,wait=off"]
    return cmd


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def connect_unix(path: str, proc: subprocess.Popen, deadline: float) -> socket.socket:
    while True:
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            s.connect(path)
            return s
        except OSError:
            s.close()
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("QEMU did not open its serial socket") from None
            time.sleep(0.05)


def pump(a: socket.socket, b: socket.socket, proc: subprocess.Popen, deadline: float) -> str:
    sel = selectors.DefaultSelector()
    sel.register(a, selectors.EVENT_READ, b)
    sel.register(b, selectors.EVENT_READ, a)
    while True:
        if proc.poll() is not None:
            return "qemu"
        if deadline and time.monotonic() > deadline:
            return "timeout"
        for key, _ in sel.select(timeout=0.2):
            try:
                data = key.fileobj.recv(65536)
            except OSError:
                data = b""
            if not data:
                return "client" if key.fileobj is a else "qemu"
            key.data.sendall(data)


def die_with_parent() -> None:
    """In the child: let the kernel kill QEMU if this wrapper dies (Linux)."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def drain(s: socket.socket) -> None:
    s.setblocking(False)
    try:
        while s.recv(65536):
            pass
    except (BlockingIOError, InterruptedError):
        pass
    finally:
        s.setblocking(True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("elf")
    ap.add_argument("--port", type=int, default=4444)
    ap.add_argument("--host", default="127.0.0.1")
    ap.add_argument("--qemu", default="qemu-system-arm")
    ap.add_argument("--machine", default="mps2-an385", choices=["mps2-an385", "lm3s6965evb"])
    ap.add_argument("--qmp", help="also open a QMP server socket at this path")
    ap.add_argument("--timeout", type=float, default=0, help="stop after S seconds (0: never)")
    ap.add_argument("--once", action="store_true",
                    help="stop when the first link closes (default: serve client after client)")
    ap.add_argument("--keep", action="store_true",
                    help="(the default; accepted for old instructions)")
    args = ap.parse_args()
    qemu = shutil.which(args.qemu)
    if qemu is None:
        print(f"qemu_run: {args.qemu} not found (apt-get install qemu-system-arm)", file=sys.stderr)
        return 2
    if not os.path.exists(args.elf):
        print(f"qemu_run: {args.elf}: no such firmware (make firmware BOARD=mps2-an385)",
              file=sys.stderr)
        return 2
    deadline = time.monotonic() + args.timeout if args.timeout else 0.0
    signal.signal(signal.SIGTERM, lambda *_: (_ for _ in ()).throw(KeyboardInterrupt()))
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listener.bind((args.host, args.port))
    except OSError as e:
        print(f"qemu_run: cannot listen on {args.host}:{args.port}: {e.strerror}", file=sys.stderr)
        return 2
    listener.listen(1)
    with tempfile.TemporaryDirectory(prefix="scanray-qemu-") as tmp:
        path = os.path.join(tmp, "uart0.sock")
        cmd = qemu_command(qemu, args.machine, args.elf, f"unix:{path},server=on,wait=on",
                           args.qmp)
        print("qemu_run: " + " ".join(cmd), file=sys.stderr)
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, preexec_fn=die_with_parent)
        client = guest = None
        why = "qemu"
        try:
            print(f"qemu_run: link on socket://{args.host}:{args.port}", file=sys.stderr,
                  flush=True)
            listener.settimeout(0.2)
            while True:
                client = None
                while client is None:
                    if proc.poll() is not None:
                        break
                    if deadline and time.monotonic() > deadline:
                        why = "timeout"
                        break
                    try:
                        client, _ = listener.accept()
                    except TimeoutError:
                        pass
                    if guest is not None:
                        drain(guest)  # output for a client that left goes nowhere
                if client is None:
                    break
                client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                if guest is None:
                    guest = connect_unix(path, proc, time.monotonic() + 10)
                why = pump(client, guest, proc, deadline)
                client.close()
                client = None
                if why != "client" or args.once:
                    break
        except KeyboardInterrupt:
            why = "interrupt"
        finally:
            for s in (client, guest, listener):
                if s is not None:
                    s.close()
            if why != "qemu":
                stop(proc)
            else:
                try:
                    proc.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    stop(proc)
    print(f"qemu_run: stopped ({why}, QEMU status {proc.returncode})", file=sys.stderr)
    if why == "qemu":
        return proc.returncode
    return {"client": 0, "interrupt": 130, "timeout": 124}[why]


if __name__ == "__main__":
    sys.exit(main())
