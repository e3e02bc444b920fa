"""The device client: one scanray device on a serial port (or any pyserial URL).

`Client` opens the port with `serial.serial_for_url` (so `socket://`,
`rfc2217://`, `loop://` and ptys work like a USB serial port), does the
HELLO handshake, and runs requests: each gets a fresh sequence number, and
only a response with that number counts. A request with no answer within the
timeout is sent again, waiting longer each time (backoff); an ERROR the
device sends about a frame it could not read (seq 0xFFFF) triggers the
resend at once. PROGRESS or LINES with the request's seq are signs of
life: each starts the wait again, so a long RENDER is not taken for
silence. Every request is idempotent on the device (LINK_PROTOCOL.md), so a
resend is always safe (one that reaches it while it still works on the
first try is dropped there). CAPTURE is resumable: rows
that did not arrive intact are asked for again by range.

Errors are `ScanrayError`s with a sentence for the user: port missing, busy,
no permission, nothing answering, protocol mismatch, device errors.
This module never prints; progress goes through callbacks.
"""

from __future__ import annotations

import errno
import os
import random
import re
import select
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass

import serial

from . import link
from .errors import EXIT_FAILURE, ScanrayError
from .link import T

DEFAULT_TIMEOUT = 1.0
DEFAULT_RETRIES = 4
#: The handshake gives up after this many resends at most (1 + 1.5 + 2.25 s at
#: the default timeout): a device that answers at all answers HELLO at once.
HELLO_RETRIES = 2
#: HELLO features bit: CAPTURE's last u16 carries render options (samples, dither).
FEAT_OPTIONS = link.FEAT_OPTIONS
#: The device's bound on a scene-space coordinate (SR_COORD_MAX in sr_scene.h).
COORD_MAX = 64
#: Seconds of silence after which `on_wait` is told that the host is waiting.
WAIT_NOTE_AFTER = 0.5
DEFAULT_BAUD = 115200
#: Poll interval for reads (seconds); short so responses are seen at once.
_READ_SLICE = 0.02


class LinkError(ScanrayError):
    """The link failed: nothing answers, the port vanished, garbage only."""

    def __init__(self, message: str, busy: bool = False) -> None:
        super().__init__(message, EXIT_FAILURE)
        self.busy = busy


class DeviceError(ScanrayError):
    """The device answered with an ERROR packet."""

    def __init__(self, what: str, code: int, detail: int, text: str,
                 message: str | None = None) -> None:
        try:
            meaning = link.CODE_TEXT[link.Code(code)]
        except ValueError:
            meaning = f"error code {code}"
        said = f" (device said: {text})" if text else ""
        super().__init__(message or f"{what}: {meaning}{said}", EXIT_FAILURE)
        self.code = code
        self.detail = detail
        self.text = text


@dataclass(frozen=True)
class Info:
    """What HELLO reports."""

    protocol: int
    max_payload: int
    capacity: int
    features: int
    panel_width: int
    panel_height: int
    panel_format: int
    max_width: int
    max_height: int
    scene_width: int
    scene_height: int
    scene_crc: int
    scale_log2: int
    board: str
    firmware: str

    @staticmethod
    def parse(p: bytes) -> Info:
        if len(p) < link.HELLO.size + 2:
            raise LinkError(f"HELLO answer too short ({len(p)} bytes)")
        (proto, maxp, cap, feat, pw, ph, pf, _r, maxw, sw, sh, crc, maxh, scale,
         _r2) = link.HELLO.unpack_from(p)
        k = link.HELLO.size
        bl = p[k]
        board = p[k + 1:k + 1 + bl].decode("ascii", "replace")
        k += 1 + bl
        fl = p[k] if k < len(p) else 0
        fw = p[k + 1:k + 1 + fl].decode("ascii", "replace")
        return Info(proto, maxp, cap, feat, pw, ph, pf, maxw, maxh, sw, sh, crc, scale, board, fw)

    def has(self, feature: int) -> bool:
        return bool(self.features & feature)

    def frame_limit(self, show: bool = False) -> tuple[int, int]:
        """The largest frame a CAPTURE may ask for (with SHOW it must also
        fit the panel; on a GLASS device HELLO's limit already does)."""
        if show and self.has(link.FEAT_PANEL):
            return (min(self.max_width, self.panel_width), min(self.max_height, self.panel_height))
        return (self.max_width, self.max_height)

    def default_frame(self, show: bool = False) -> tuple[int, int]:
        """The size a CAPTURE of 0 x 0 gets, as the device resolves it
        (sr_app.c frame_size): the panel's for a frame to the panel, else
        the scene's, or the panel's where the scene's is over the limit."""
        mw, mh = self.frame_limit(show)
        if self.has(link.FEAT_PANEL) and (show or self.has(link.FEAT_GLASS)):
            dw, dh = self.panel_width, self.panel_height
        else:
            dw, dh = self.scene_width, self.scene_height
            if ((dw > mw or dh > mh) and self.has(link.FEAT_PANEL)
                    and self.panel_width <= mw and self.panel_height <= mh):
                dw, dh = self.panel_width, self.panel_height
        return (min(dw, mw), min(dh, mh))


@dataclass(frozen=True)
class Stats:
    valid: bool
    kind: str  # "render", "capture" or "none"
    counts_instructions: bool
    has_counter: bool
    width: int
    height: int
    lines: int
    ticks: int  # inside the renderer
    scale: int
    rays: int
    tests: int
    bad_frames: int
    packets: int
    frame_ticks: int
    counts_cycles: bool = False  # the counter counts core clock cycles (byte 2 == 2)
    cut_frames: int = 0  # frames cut short by a request since boot (0 on older firmware)
    clock_mhz: int = 0  # the core clock those cycles run at (0: the device does not say)
    pass1_ticks: int = 0  # frame ticks to the end of a progressive frame's first pass (else 0)

    @staticmethod
    def parse(p: bytes) -> Stats:
        if len(p) < link.STATS.size:
            raise LinkError(f"STATS answer too short ({len(p)} bytes)")
        (valid, kind, instr, has_counter, w, h, lines, mhz, ticks, scale, rays, tests, bad,
         packets, frame) = link.STATS.unpack_from(p)
        try:
            kind_name = link.StatsKind(kind).name.lower()
        except ValueError:
            kind_name = "?"
        cut = (link.STATS_CUT.unpack_from(p, link.STATS.size)[0]
               if len(p) >= link.STATS.size + link.STATS_CUT.size else 0)
        pass1 = (link.STATS_PASS1.unpack_from(p, link.STATS.size + link.STATS_CUT.size)[0]
                 if len(p) >= link.STATS_SIZE else 0)
        # byte 2: what the counter counts: 1 instructions (QEMU -icount), 2 cycles
        return Stats(bool(valid), kind_name, instr == 1, bool(has_counter), w, h,
                     lines, ticks, scale, rays, tests, bad, packets, frame,
                     counts_cycles=instr == 2, cut_frames=cut, clock_mhz=mhz,
                     pass1_ticks=pass1)


@dataclass(frozen=True)
class Camera:
    """The device's camera, converted back to the scene's own units."""

    scale_log2: int
    position: tuple[float, float, float]
    forward: tuple[float, float, float]
    right: tuple[float, float, float]
    up: tuple[float, float, float]
    look_at: tuple[float, float, float] | None
    tan_half_fov: float

    @staticmethod
    def parse(p: bytes) -> Camera:
        if len(p) < link.CAMERA_RESP_SIZE_V1:
            raise LinkError(f"CAMERA answer too short ({len(p)} bytes)")
        scale = struct.unpack_from("<b", p, 0)[0]
        known = p[1]
        v = struct.unpack_from("<15i", p, 4)
        (tan,) = struct.unpack_from("<i", p, 64)
        # scene space = user units x 2^scale - origin (the scene's ORIGIN section)
        origin = struct.unpack_from("<3q", p, 68) if len(p) >= link.CAMERA_RESP_SIZE else (0, 0, 0)
        to_user = 1.0 / (65536.0 * 2.0 ** scale)
        unit = 1.0 / 2 ** 30

        def vec(i: int, s: float) -> tuple[float, float, float]:
            return (v[i] * s, v[i + 1] * s, v[i + 2] * s)

        def point(i: int) -> tuple[float, float, float]:
            return ((v[i] + origin[0]) * to_user, (v[i + 1] + origin[1]) * to_user,
                    (v[i + 2] + origin[2]) * to_user)

        return Camera(scale, point(0), vec(3, unit), vec(6, unit), vec(9, unit),
                      point(12) if known else None, tan / 2 ** 28)


@dataclass
class Frame:
    width: int
    height: int
    rows: list[bytes]  # each width*2 bytes, little-endian RGB565
    ticks: int = 0
    rays: int = 0
    retries: int = 0
    wire_bytes: int = 0
    payload_bytes: int = 0


def _f32(x: float) -> bytes:
    return struct.pack("<f", x)


def open_port(port: str, baudrate: int = DEFAULT_BAUD) -> serial.SerialBase:
    """Open `port` (device path or pyserial URL); clear errors for the usual failures."""
    is_url = "://" in port
    kwargs = {} if is_url else {"exclusive": True}
    _check_url(port)
    try:
        return serial.serial_for_url(port, baudrate=baudrate, timeout=_READ_SLICE,
                                     write_timeout=5.0, **kwargs)
    except serial.SerialException as e:
        raise LinkError(_open_error(port, e)) from None
    except (OSError, ValueError, TypeError) as e:
        raise LinkError(_open_error(port, e)) from None


def _check_url(port: str) -> None:
    """A socket:// or rfc2217:// URL needs host:port with a port 1..65535 (pyserial's
    own errors about those are about its internals)."""
    import urllib.parse

    scheme = port.split("://", 1)[0].lower() if "://" in port else ""
    if scheme not in ("socket", "rfc2217"):
        return
    u = urllib.parse.urlsplit(port)
    example = f"{scheme}://127.0.0.1:4444"
    try:
        num = u.port
    except ValueError:
        raise LinkError(f"--port {port}: the port number must be 1..65535 (e.g. {example})") \
            from None
    if not u.hostname or num is None:
        raise LinkError(f"--port {port}: give a host and a port number, e.g. {example}")
    if not 1 <= num <= 65535:
        raise LinkError(f"--port {port}: the port number must be 1..65535 (e.g. {example})")


def _open_error(port: str, e: Exception) -> str:
    text = str(e)
    code = getattr(e, "errno", None)
    if code == errno.ENOENT or "No such file" in text:
        return (f"port {port} does not exist: check the cable and the name "
                f"(`scanray ports` lists the serial ports)")
    if code == errno.EACCES or "Permission denied" in text:
        return (f"no permission to open {port}: add yourself to the dialout group "
                f"(sudo usermod -aG dialout $USER, then log out and in again)")
    if code in (errno.EBUSY, errno.EAGAIN) or "exclusively lock" in text or "busy" in text:
        return f"port {port} is busy: another program (a terminal, another scanray) has it open"
    if "Connection refused" in text or "refused" in text:
        return (f"nothing is listening at {port}: start the device first "
                f"(e.g. build/sim/scanray-sim --serve tcp:PORT, or make qemu)")
    if "could not resolve" in text.lower() or "Name or service" in text:
        return f"cannot resolve the host in {port}"
    if code == errno.ENOTTY or "Inappropriate ioctl" in text or "(25," in text:
        return f"{port} is not a serial port (a board's port is e.g. /dev/ttyACM0 or COM3)"
    if code == errno.EISDIR:
        return f"{port} is a directory, not a serial port"
    if isinstance(e, TypeError) or "://" in port:
        return (f"cannot open {port}: not a port scanray can use (give a device such as "
                f"/dev/ttyACM0, or a URL such as socket://127.0.0.1:4444)")
    reason = getattr(e, "strerror", None) or text
    return f"cannot open {port}: {reason}"


class Client:
    """A scanray device on `port`. Use as a context manager."""

    def __init__(self, port: str, timeout: float = DEFAULT_TIMEOUT,
                 retries: int = DEFAULT_RETRIES, baudrate: int = DEFAULT_BAUD,
                 handshake: bool = True,
                 on_wait: Callable[[str], None] | None = None) -> None:
        self.port_name = port
        self.timeout = timeout
        self.retries = retries
        #: told once, after WAIT_NOTE_AFTER s of silence, that the host is waiting
        self.on_wait = on_wait
        self._waited = False
        self.ser = open_port(port, baudrate)
        self.decoder = link.Decoder()
        self.seq = random.randrange(0, 0x8000)
        self.info: Info | None = None
        self.bad_frames = 0
        self.resends = 0
        self.rx_bytes = 0
        self._pending: list[link.Packet] = []
        self._fd: int | None = None
        self._setup_reads()
        if "://" not in port:
            # a tty may hold stale output of an earlier session; a fresh socket
            # holds nothing, or the device's first word (BUSY) - keep that
            try:
                self.ser.reset_input_buffer()
            except (serial.SerialException, OSError, NotImplementedError):
                pass
        if handshake:
            for attempt in range(3):
                try:
                    self.hello()
                    break
                except LinkError as e:
                    if not e.busy or attempt == 2:
                        self.close()
                        raise
                    # the previous host may be on its way out: try again shortly
                    self.close()
                    time.sleep(0.25)
                    self.ser = open_port(port, baudrate)
                    self.decoder.reset()
                    self._pending.clear()
                    self._setup_reads()
                except BaseException:
                    self.close()
                    raise
        self._waited = True  # the note is for the handshake: later requests may take long

    # ---------------------------------------------------------- plumbing

    def _setup_reads(self) -> None:
        """Ports with a descriptor (ttys, ptys, socket://) are read non-blocking
        after select(); others (loop://, rfc2217://) with a short timeout."""
        try:
            self._fd = self.ser.fileno()
            self.ser.timeout = 0
        except (AttributeError, NotImplementedError, serial.SerialException, OSError):
            self._fd = None

    def close(self) -> None:
        sock = getattr(self.ser, "_socket", None)
        try:
            if sock is not None and type(self.ser).__module__.endswith("protocol_socket"):
                # pyserial's socket:// close() sleeps 0.3 s "for quick reconnects";
                # the devices here accept the next connection at once.
                sock.close()
                self.ser._socket = None
                self.ser.is_open = False
            else:
                self.ser.close()
        except (serial.SerialException, OSError):
            pass

    def __enter__(self) -> Client:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _next_seq(self) -> int:
        self.seq = (self.seq + 1) & 0x7FFF
        return self.seq

    def _lost(self, what: str, e: Exception) -> LinkError:
        return LinkError(f"{what}: the connection to {self.port_name} was lost ({e})")

    def _send(self, what: str, type_: int, seq: int, payload: bytes) -> None:
        try:
            self.ser.write(link.encode(type_, seq, payload))
            self.ser.flush()
        except (serial.SerialException, OSError) as e:
            raise self._lost(what, e) from None

    def _packets(self, what: str, deadline: float) -> link.Packet | None:
        """The next valid packet before `deadline`, or None at the deadline."""
        while True:
            if self._pending:
                return self._pending.pop(0)
            if time.monotonic() >= deadline:
                return None
            try:
                data = self._read_some(min(deadline - time.monotonic(), 0.05))
            except (serial.SerialException, OSError) as e:
                raise self._lost(what, e) from None
            except TypeError as e:  # pyserial's socket handler on a closed socket
                raise self._lost(what, e) from None
            if not data:
                continue
            self.rx_bytes += len(data)
            for item in self.decoder.feed(data):
                if isinstance(item, link.FrameError):
                    self.bad_frames += 1
                else:
                    self._pending.append(item)

    def _read_some(self, wait: float) -> bytes:
        """Whatever has arrived, waiting at most `wait` seconds for the first byte."""
        if self._fd is not None:
            ready, _, _ = select.select([self._fd], [], [], max(0.0, wait))
            return self.ser.read(65536) if ready else b""
        return self.ser.read(max(1, min(self.ser.in_waiting, 65536)))

    def _wait_time(self, attempt: int, timeout: float | None) -> float:
        base = self.timeout if timeout is None else timeout
        return base * (1.5 ** attempt)

    def request(self, what: str, type_: int, payload: bytes = b"",
                timeout: float | None = None, retries: int | None = None) -> link.Packet:
        """Send a request and return its response; resend on silence or NAK.

        `what` names the operation in error messages ("upload", "capture").
        """
        seq = self._next_seq()
        want = type_ | T.RESPONSE
        tries = self.retries + 1 if retries is None else retries + 1
        start = time.monotonic()
        for attempt in range(tries):
            if attempt:
                self.resends += 1
            self._send(what, type_, seq, payload)
            wait = self._wait_time(attempt, timeout)
            deadline = time.monotonic() + wait
            while True:
                note_at = start + WAIT_NOTE_AFTER
                if self.on_wait is not None and not self._waited and note_at < deadline:
                    pkt = self._packets(what, note_at)
                    if pkt is None:
                        self._waited = True
                        self.on_wait(f"{what}: waiting for {self.port_name} to answer "
                                     f"(giving up after {tries} tries)...")
                        continue
                else:
                    pkt = self._packets(what, deadline)
                if pkt is None:
                    break  # timeout: resend
                if pkt.type == T.ERROR and pkt.seq == link.SEQ_UNKNOWN:
                    if _is_busy(pkt):
                        raise LinkError(f"{what}: {self.port_name} is busy: another host is "
                                        f"connected to that device; close it first", busy=True)
                    # The device saw a damaged frame - maybe ours; resend after a beat.
                    time.sleep(0.01)
                    break
                if pkt.seq != seq:
                    continue  # stale: an answer to an earlier request
                if pkt.type == T.ERROR:
                    raise _device_error(what, pkt.payload)
                if pkt.type == want:
                    return pkt
                if pkt.type in _SIGNS_OF_LIFE:
                    # the device is working on this request (a long RENDER):
                    # the wait starts again from its last word
                    deadline = time.monotonic() + wait
        raise self._silent(what, tries)

    def _silent(self, what: str, tries: int | None = None) -> LinkError:
        got = (f"; {self.bad_frames} damaged frame(s) arrived, check the baud rate and "
               f"the wiring" if self.bad_frames else "")
        n = self.retries + 1 if tries is None else tries
        return LinkError(f"{what}: nothing answers on {self.port_name} after "
                         f"{n} tries: check that the board is powered and "
                         f"running scanray firmware, and that this is its port{got}")

    # ---------------------------------------------------------- requests

    def hello(self) -> Info:
        pkt = self.request("handshake", T.HELLO, struct.pack("<H", link.VERSION),
                           retries=min(self.retries, HELLO_RETRIES))
        info = Info.parse(pkt.payload)
        if info.protocol != link.VERSION:
            raise LinkError(
                f"protocol version mismatch: the device on {self.port_name} speaks "
                f"version {info.protocol}, this scanray speaks version {link.VERSION}; "
                f"update the {'host tool' if info.protocol > link.VERSION else 'firmware'}")
        self.info = info
        return info

    def ping(self, data: bytes = b"") -> bytes:
        return self.request("ping", T.PING, data).payload

    def stats(self) -> Stats:
        return Stats.parse(self.request("stats", T.STATS).payload)

    def upload(self, blob: bytes, progress: Callable[[int], None] | None = None) -> None:
        """Upload and commit `blob`; on any failure the old scene keeps running."""
        assert self.info is not None
        if len(blob) > self.info.capacity:
            board = self.info.board
            raise ScanrayError(
                f"upload: the scene is {len(blob)} bytes, larger than the "
                f"{self.info.capacity} bytes this device ({board}) holds (its scene "
                f"capacity): build its firmware with a larger one if the chip's RAM allows "
                f"(make firmware BOARD={board} SCENE_CAPACITY={len(blob)}), or make the scene "
                f"its boot scene in flash (make firmware BOARD={board} SCENE=your.toml)",
                EXIT_FAILURE)
        crc = link.crc32(blob)
        head = struct.pack("<II", len(blob), crc)
        try:
            self.request("upload", T.UPLOAD_BEGIN, head)
            chunk = max(16, min(self.info.max_payload - 4, 1024))
            off = 0
            while off < len(blob):
                part = blob[off:off + chunk]
                pkt = self.request("upload", T.UPLOAD_CHUNK, struct.pack("<I", off) + part)
                (received,) = struct.unpack_from("<I", pkt.payload)
                if received < off + len(part):
                    raise LinkError(f"upload: the device acknowledged {received} bytes, "
                                    f"expected {off + len(part)}")
                off += len(part)
                if progress:
                    progress(len(part))
        except LinkError as e:
            raise LinkError(f"{e}; the upload did not complete, so the device keeps "
                            f"running its previous scene") from None
        try:
            pkt = self.request("upload", T.UPLOAD_COMMIT, head, timeout=max(self.timeout, 2.0))
        except DeviceError as e:
            raise blob_version_error(e, blob, self.info.board) or e from None
        w, h, n, c = struct.unpack_from("<HHII", pkt.payload)
        if n != len(blob) or c != crc:
            raise LinkError("upload: the device committed a different scene than was sent")
        self.info = Info(**{**self.info.__dict__, "scene_width": w, "scene_height": h,
                            "scene_crc": c})

    def abort_upload(self) -> None:
        self.request("upload", T.UPLOAD_ABORT)

    def render(self, width: int = 0, height: int = 0) -> tuple[int, int, int, int]:
        # a device sends PROGRESS every 16 rows of a RENDER (each restarts the
        # wait); firmware before that sends nothing until the frame is done
        pkt = self.request("render", T.RENDER, struct.pack("<HH", width, height),
                           timeout=max(self.timeout, 10.0))
        return struct.unpack_from("<HHII", pkt.payload)

    def camera(self, position: tuple[float, float, float] | None = None,
               look_at: tuple[float, float, float] | None = None,
               up: tuple[float, float, float] | None = None,
               fov: float | None = None) -> Camera:
        """Set (any subset of) the camera pose in the scene's units; None keeps a field.
        With no arguments, just reads the camera."""
        import math

        if position is None and look_at is None and up is None and fov is None:
            return Camera.parse(self.request("camera", T.CAMERA).payload)
        flags = 0
        body = b""
        for bit, vec in ((link.CAMERA_POSITION, position), (link.CAMERA_LOOK_AT, look_at),
                         (link.CAMERA_UP, up)):
            if vec is not None:
                flags |= bit
            v = vec if vec is not None else (0.0, 0.0, 0.0)
            body += b"".join(_f32(float(c)) for c in v)
        tan = 0.0
        if fov is not None:
            from .scene import MAX_FOV

            if not 0 < fov <= MAX_FOV:
                raise ScanrayError(f"camera: --fov must be in (0, {MAX_FOV:g}] degrees, as in "
                                   f"a scene, got {fov:g}")
            flags |= link.CAMERA_FOV
            tan = math.tan(math.radians(fov) / 2)
        for vec in (position, look_at, up):
            if vec is not None and not all(math.isfinite(c) and abs(c) < 3e38 for c in vec):
                raise ScanrayError("camera: coordinates must be finite numbers")
        payload = bytes([flags, 0, 0, 0]) + body + _f32(tan)
        try:
            return Camera.parse(self.request("camera", T.CAMERA, payload).payload)
        except DeviceError as e:
            if e.code != link.Code.RANGE or e.detail not in (0, 1):
                raise
            vec = position if e.detail == 0 else look_at
            opt = "--position" if e.detail == 0 else "--look-at"
            scale = Camera.parse(self.request("camera", T.CAMERA).payload).scale_log2
            lim = COORD_MAX / 2.0 ** scale
            given = " ".join(f"{c:g}" for c in vec) if vec is not None else "?"
            raise DeviceError(
                "camera", e.code, e.detail, e.text,
                f"camera: {opt} {given} is outside the scene's range: each coordinate must "
                f"be within +-{lim:g} in the scene's units (the device holds the scene "
                f"scaled by 2^{scale}, and +-{COORD_MAX} is the most it represents; device "
                f"said: {e.text or e.code})") from None

    def capture(self, width: int = 0, height: int = 0, lines_per_packet: int = 0,
                show: bool = False,
                progress: Callable[[int], None] | None = None,
                line_timeout: float | None = None, rle: bool | None = None,
                samples: int | None = None, dither: bool | None = None,
                adaptive: bool | None = None, progressive: bool | None = None) -> Frame:
        """Render on the device and stream the frame back; rows lost on the way
        are asked for again. width/height 0: the device's default. samples,
        dither, adaptive and progressive (None: the scene's) override the
        scene's render keys; adaptive or progressive on is refused, in one
        sentence, for a device whose HELLO lacks the feature.
        line_timeout: the longest silence between packets (default: the
        client's timeout, at least 2 s, since a slow board may take that
        long for a row, or for a whole frame before streaming its glass).
        rle: run-length coded rows (default: when the device offers them)."""
        assert self.info is not None
        for name, want, feat in (("--adaptive", adaptive, link.FEAT_ADAPTIVE),
                                 ("--progressive", progressive, link.FEAT_PROGRESSIVE)):
            if want and not self.info.has(feat):
                raise ScanrayError(f"capture: {name}: {lacks_feature(self.info.board, feat)}",
                                   EXIT_FAILURE)
        # off is all a device without the feature does: no need to say so
        options = render_options(samples, dither,
                                 adaptive if self.info.has(link.FEAT_ADAPTIVE) else None,
                                 progressive if self.info.has(link.FEAT_PROGRESSIVE) else None)
        if options and not self.info.has(FEAT_OPTIONS):
            which = " and ".join(n for n, v in (("--samples", samples),
                                                 ("--dither/--no-dither", dither))
                                 if v is not None)
            raise ScanrayError(f"capture: {which}: the firmware of this device "
                               f"({self.info.board}, {self.info.firmware}) does not support "
                               f"render options; rebuild it and flash it (or leave the "
                               f"option out to use the scene's own)", EXIT_FAILURE)
        dw, dh = self.info.default_frame(show)
        w = width or dw
        h = height or dh
        if lines_per_packet <= 0:
            lines_per_packet = max(1, min(255, 2048 // max(1, 2 * w)))
        rows: list[bytes | None] = [None] * h
        frame = Frame(w, h, [])
        start_rx = self.rx_bytes
        attempts = 0
        if line_timeout is None:
            line_timeout = max(self.timeout, 2.0)
        while True:
            missing = [y for y in range(h) if rows[y] is None]
            if not missing:
                break
            if attempts > self.retries:
                raise self._silent("capture") if not any(rows) else LinkError(
                    f"capture: {len(missing)} of {h} rows did not arrive intact after "
                    f"{attempts} tries on {self.port_name}")
            y0, y1 = missing[0], missing[-1] + 1
            seq = self._next_seq()
            if attempts:
                self.resends += 1
                frame.retries += 1
            if rle is None:
                rle = self.info.has(link.FEAT_RLE)
            flags = (link.CAPTURE_SHOW if show else 0) | (link.CAPTURE_RLE if rle else 0)
            payload = link.CAPTURE_REQ.pack(w, h, y0, y1 - y0, lines_per_packet, flags, options)
            self._send("capture", T.CAPTURE, seq, payload)
            attempts += 1
            deadline = time.monotonic() + line_timeout * (1.5 ** (attempts - 1)) + h * 0.002
            got_any = False
            while True:
                pkt = self._packets("capture", deadline)
                if pkt is None:
                    break
                if pkt.type == T.ERROR and pkt.seq == link.SEQ_UNKNOWN:
                    if not got_any:
                        time.sleep(0.01)
                        break
                    continue
                if pkt.seq != seq:
                    continue
                if pkt.type == T.ERROR:
                    raise _device_error("capture", pkt.payload)
                if pkt.type == T.PROGRESS:
                    got_any = True  # our request arrived: a NAK now is about other bytes
                    deadline = time.monotonic() + line_timeout
                    continue
                if pkt.type == T.LINES_RLE:
                    got_any = True
                    deadline = time.monotonic() + line_timeout
                    if len(pkt.payload) < 2:
                        continue
                    (y,) = struct.unpack_from("<H", pkt.payload)
                    row = link.rle_decode(pkt.payload[2:], w)
                    if row is None or y >= h:
                        continue
                    frame.payload_bytes += len(row)
                    if rows[y] is None:
                        rows[y] = row
                        if progress:
                            progress(1)
                    continue
                if pkt.type == T.LINES:
                    got_any = True
                    deadline = time.monotonic() + line_timeout
                    body = pkt.payload
                    if len(body) < 2 or (len(body) - 2) % (2 * w):
                        continue
                    (y,) = struct.unpack_from("<H", body)
                    n = (len(body) - 2) // (2 * w)
                    if y + n > h:
                        continue
                    frame.payload_bytes += len(body) - 2
                    for i in range(n):
                        if rows[y + i] is None:
                            rows[y + i] = body[2 + i * 2 * w: 2 + (i + 1) * 2 * w]
                            if progress:
                                progress(1)
                    continue
                if pkt.type == T.CAPTURE | T.RESPONSE:
                    rw, rh, _ry0, _rc, ticks, rays = struct.unpack_from("<HHHHII", pkt.payload)
                    if (rw, rh) != (w, h):
                        raise LinkError(f"capture: asked for {w}x{h}, the device sent {rw}x{rh}")
                    if y0 == 0 and y1 == h:
                        frame.ticks, frame.rays = ticks, rays
                    break
        frame.rows = [r for r in rows if r is not None]
        frame.wire_bytes = self.rx_bytes - start_rx
        return frame


#: CAPTURE render options (the request's last u16; LINK_PROTOCOL.md)
OPT_SAMPLES_MASK = 0x1F  # bits 0-4: 0 = the scene's, else 1, 4, 9 or 16


def render_options(samples: int | None = None, dither: bool | None = None,
                   adaptive: bool | None = None, progressive: bool | None = None) -> int:
    """The CAPTURE request's render options: 0 keeps everything as the scene says
    (None for each); adaptive and progressive go only to a device with the feature."""
    v = 0
    for on, shift in ((adaptive, link.OPT_ADAPTIVE_SHIFT),
                      (progressive, link.OPT_PROGRESSIVE_SHIFT)):
        if on is not None:
            v |= (link.OPT_ON if on else link.OPT_OFF) << shift
    if samples is not None:
        if samples not in (1, 4, 9, 16):
            raise ScanrayError(f"--samples must be 1, 4, 9 or 16, got {samples}")
        v |= samples
    if dither is not None:
        v |= (link.OPT_DITHER_ON if dither else link.OPT_DITHER_OFF) << link.OPT_DITHER_SHIFT
    return v


def _rebuild(board: str) -> str:
    """What to do for firmware older than this scanray: rebuild (and flash) it."""
    if board == SIM_BOARD:
        return "rebuild it: make sim"
    name = board if _BOARD_NAME.fullmatch(board) else "..."
    return f"rebuild and flash it: make firmware BOARD={name} && make flash BOARD={name}"


def lacks_feature(board: str, feature: int) -> str:
    """The sentence for a device (HELLO's board name) that lacks adaptive
    sampling (FEAT_ADAPTIVE) or progressive display (FEAT_PROGRESSIVE)."""
    what = "this simulator (scanray-sim)" if board == SIM_BOARD else "this board's firmware"
    if feature == link.FEAT_ADAPTIVE:
        return f"{what} renders every pixel: it has no adaptive sampling ({_rebuild(board)})"
    assert feature == link.FEAT_PROGRESSIVE
    return (f"{what} draws its panel top to bottom: it has no progressive display "
            f"({_rebuild(board)})")


def display_warnings(blob: bytes, info: Info) -> list[str]:
    """One sentence for each drawing option the scene `blob` asks for
    (its DISPLAY section) and the device (`info`) cannot give."""
    from .blob import DISPLAY, DISPLAY_ADAPTIVE, DISPLAY_PROGRESSIVE

    flags, off = 0, 16
    while off + 8 <= len(blob):
        tag, _, count, size = struct.unpack_from("<BBHI", blob, off)
        if tag == DISPLAY.tag and count == 1 and size >= 1 and off + 9 <= len(blob):
            flags = blob[off + 8]
        off += 8 + size
    what = "this simulator" if info.board == SIM_BOARD else f"this board ({info.board})"
    out = []
    if flags & DISPLAY_ADAPTIVE and not info.has(link.FEAT_ADAPTIVE):
        out.append(f"the scene asks for render.adaptive, which {what} does not have: it draws "
                   f"every pixel, the full picture, only slower ({_rebuild(info.board)})")
    if flags & DISPLAY_PROGRESSIVE and not info.has(link.FEAT_PROGRESSIVE):
        out.append(f"the scene asks for render.progressive, which {what} does not have: it "
                   f"draws its panel top to bottom ({_rebuild(info.board)})")
    return out


#: Packets a device sends, with a request's seq, while it works on it.
_SIGNS_OF_LIFE = (T.PROGRESS, T.LINES, T.LINES_RLE)


def _is_busy(pkt: link.Packet) -> bool:
    return len(pkt.payload) >= 2 and struct.unpack_from("<H", pkt.payload)[0] == link.Code.BUSY


def _device_error(what: str, payload: bytes) -> DeviceError:
    if len(payload) >= 4:
        code, detail = struct.unpack_from("<Hh", payload)
        text = payload[4:].decode("ascii", "replace")
    else:
        code, detail, text = 0, 0, ""
    return DeviceError(what, code, detail, text)


#: SR_EBLOB_VERSION (firmware/core/sr_scene.h): the device's loader reads
#: another major version of the scene blob than the one uploaded.
EBLOB_VERSION = -4
#: How a firmware says which major version it reads ("blob version not supported
#: (this firmware reads version 3)"); firmware of scanray 0.1 says only
#: "unsupported blob version".
_READS_VERSION = re.compile(r"reads version (\d+)")
#: A board name as `make firmware BOARD=...` takes it.
_BOARD_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
#: The board name the simulator (`scanray-sim --serve`) reports in HELLO.
SIM_BOARD = "sim"


def blob_version_error(e: DeviceError, blob: bytes, board: str) -> DeviceError | None:
    """The one sentence for a device that refused `blob` for its major version
    (an ERROR of code SCENE with detail SR_EBLOB_VERSION), saying what to do;
    None for any other error.

    The device's text names the version it reads when its firmware is this
    scanray's or later; a firmware that does not say is older than the
    version-2 format, which introduced the number in the text."""
    if e.code != link.Code.SCENE or e.detail != EBLOB_VERSION:
        return None
    from .blob import VERSION

    sent = struct.unpack_from("<H", blob, 4)[0] if len(blob) >= 6 else VERSION
    m = _READS_VERSION.search(e.text)
    reads = int(m.group(1)) if m else None
    if reads is not None and reads == sent:
        return None  # the device contradicts itself: leave its own words
    if reads is not None and reads > sent:
        what = "simulator (scanray-sim)" if board == SIM_BOARD else "board's firmware"
        msg = (f"this {what} is newer than this scanray (it reads scene format version "
               f"{reads}): update scanray")
    elif board == SIM_BOARD:
        msg = (f"this simulator (scanray-sim) is older than the scene format (version {sent}): "
               f"rebuild it (make sim)")
    else:
        name = board if _BOARD_NAME.fullmatch(board) else "..."
        msg = (f"this board's firmware is older than the scene format (version {sent}): "
               f"rebuild and flash it (make firmware BOARD={name} && make flash BOARD={name})")
    return DeviceError("upload", e.code, e.detail, e.text, f"upload: {msg}")


def env_port() -> str | None:
    return os.environ.get("SCANRAY_PORT") or None
