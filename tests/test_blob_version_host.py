"""A device that refuses an uploaded scene for its blob version: the host
says in one sentence what to do (issue 7, Part 2).

The device answers the UPLOAD_COMMIT of a blob whose major version its
loader does not read with an ERROR of code SCENE and detail
SR_EBLOB_VERSION (-4); this firmware's text names the version it reads
("... (this firmware reads version 3)"; a version-3 loader reads version-2
blobs too), scanray 0.1's firmware says only "unsupported blob version".
The real simulator serving as a device gets hand-made blobs of major
versions 1 and 4 through the real CLI; a scripted
fake device stands in for a board (its name goes into the make command) and
for firmware older or newer than this one.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from pathlib import Path

import pytest

from device_helpers import FakeDevice, SimDevice, assert_user_error, hello_payload
from helpers import SIM, require_file, run_cli
from scanray import link
from scanray.blob import VERSION, compile_scene
from scanray.client import Client
from scanray.link import T
from scanray.scene import load_text

SCENE = """
[render]
width = 32
height = 24
[camera]
position = [0, 0, -8]
look_at = [0, 0, 0]
[[sphere]]
center = [0, 0, 0]
radius = 2
"""
THIS = "blob version not supported (this firmware reads version 3)"
OLD = "unsupported blob version"  # scanray 0.1's firmware


def blob_of_major(major: int) -> bytes:
    """A valid blob of this scanray with its major version set to `major` (the
    header's CRC covers only the body, so it stays right)."""
    b = bytearray(compile_scene(load_text(SCENE, "v.toml")).blob)
    struct.pack_into("<H", b, 4, major)
    assert zlib.crc32(bytes(b[16:])) == struct.unpack_from("<I", b, 12)[0]
    return bytes(b)


def error_line(stderr: str) -> str:
    lines = [x for x in stderr.splitlines() if x.startswith("scanray: error:")]
    assert len(lines) == 1, stderr
    return lines[0][len("scanray: error: "):]


def test_version_is_three() -> None:
    assert VERSION == 3  # the sentences below name it
    assert THIS.endswith(f"reads version {VERSION})")


def test_simulator_refuses_other_majors_with_the_sentence(tmp_path: Path) -> None:
    require_file(SIM, "run `make` first")
    with SimDevice("tcp") as d:
        with Client(d.url) as c:
            before = c.hello().scene_crc
        for major, want in (
            (4, "upload: this simulator (scanray-sim) is older than the scene format "
                "(version 4): rebuild it (make sim)"),
            (1, "upload: this simulator (scanray-sim) is newer than this scanray (it reads "
                "scene format version 3): update scanray"),
        ):
            f = tmp_path / f"v{major}.srb"
            f.write_bytes(blob_of_major(major))
            p = run_cli("upload", str(f), "--port", d.url, "--no-progress")
            assert_user_error(p)
            assert error_line(p.stderr) == want
        # the refused uploads left the device's scene alone; this version loads
        with Client(d.url) as c:
            assert c.hello().scene_crc == before
        f = tmp_path / "v3.srb"
        f.write_bytes(blob_of_major(VERSION))
        p = run_cli("upload", str(f), "--port", d.url, "--no-progress")
        assert p.returncode == 0, p.stderr
        with Client(d.url) as c:
            assert c.hello().scene_crc == link.crc32(blob_of_major(VERSION))


def refusing_board(board: str, detail: int, text: str) -> Callable[[int, int, bytes],
                                                                   list[tuple[int, bytes]]]:
    """A device named `board` that takes an upload and refuses it at COMMIT."""
    def h(t: int, s: int, p: bytes) -> list[tuple[int, bytes]]:
        if t == T.HELLO:
            return [(t | T.RESPONSE, hello_payload(board=board))]
        if t == T.UPLOAD_BEGIN:
            return [(t | T.RESPONSE, b"")]
        if t == T.UPLOAD_CHUNK:
            (off,) = struct.unpack_from("<I", p)
            return [(t | T.RESPONSE, struct.pack("<I", off + len(p) - 4))]
        if t == T.UPLOAD_COMMIT:
            return [(T.ERROR, struct.pack("<Hh", link.Code.SCENE, detail) + text.encode())]
        return []
    return h


BOARD = "stm32f411-blackpill"
OLDER = ("upload: this board's firmware is older than the scene format (version {v}): rebuild "
         "and flash it (make firmware BOARD={b} && make flash BOARD={b})")
NEWER = ("upload: this board's firmware is newer than this scanray (it reads scene format "
         "version {n}): update scanray")


@pytest.mark.parametrize("board,text,major,want", [
    (BOARD, OLD, 2, OLDER.format(v=2, b=BOARD)),  # scanray 0.1's firmware does not say
    (BOARD, THIS, 4, OLDER.format(v=4, b=BOARD)),
    ("mps2-an385", "blob version not supported (this firmware reads version 1)", 2,
     OLDER.format(v=2, b="mps2-an385")),
    (BOARD, "blob version not supported (this firmware reads version 4)", 3,
     NEWER.format(n=4)),
    (BOARD, THIS, 1, NEWER.format(n=3)),
    ("?", OLD, 2, OLDER.format(v=2, b="...")),  # a board name make cannot take
    ("my board", "", 2, OLDER.format(v=2, b="...")),
], ids=["old-firmware", "blob-newer", "reads-1", "reads-4", "blob-older", "no-name", "odd-name"])
def test_board_sentences(fake: Callable[..., FakeDevice], tmp_path: Path, board: str, text: str,
                         major: int, want: str) -> None:
    d = fake(refusing_board(board, -4, text))
    f = tmp_path / "s.srb"
    f.write_bytes(blob_of_major(major))
    p = run_cli("upload", str(f), "--port", d.url, "--timeout", "0.5", "--no-progress")
    assert_user_error(p)
    assert error_line(p.stderr) == want


def test_other_scene_errors_keep_the_devices_words(fake: Callable[..., FakeDevice],
                                                  tmp_path: Path) -> None:
    d = fake(refusing_board(BOARD, -7, "CRC-32 mismatch (corrupted blob)"))
    f = tmp_path / "s.srb"
    f.write_bytes(blob_of_major(VERSION))
    p = run_cli("upload", str(f), "--port", d.url, "--timeout", "0.5", "--no-progress")
    assert_user_error(p, "the device refused the scene", "device said: CRC-32 mismatch")
    assert "firmware is" not in p.stderr
