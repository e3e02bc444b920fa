"""Issue 23, part 3: adaptive sampling and progressive display reach the
device. CAPTURE's render options carry them (bits 7-8 and 9-10); a device
whose HELLO lacks the feature is refused `--adaptive` / `--progressive` in
one sentence before anything is sent, and is still sent a scene that asks
for them, with a warning that it draws it in full / top to bottom. A
scripted fake device records what the host sends; the simulator as a device
(`scanray-sim --serve`) has adaptive sampling (its arena holds the corners).
`scanray render` passes --adaptive to the simulator and says in one line
that --progressive means nothing to a PNG. The device's side of the option
bits is tests/c/test_link_app.c's."""
from __future__ import annotations

import os
import struct
from collections.abc import Callable
from pathlib import Path

import pytest

from device_helpers import FakeDevice, SimDevice, assert_user_error, hello_payload
from helpers import SIM, require_file, run_cli
from scanray import link
from scanray.blob import compile_scene
from scanray.client import Client, lacks_feature, render_options
from scanray.errors import ScanrayError
from scanray.link import T
from scanray.scene import load_text

#: a fake board's features: capture, panel, camera, rle, options (no adaptive, no progressive)
OLD_FEATURES = (link.FEAT_CAPTURE | link.FEAT_PANEL | link.FEAT_CAMERA | link.FEAT_RLE
                | link.FEAT_OPTIONS)
BOARD = "stm32f411-blackpill"

SCENE = """
[render]
width = 32
height = 24
{keys}
[camera]
position = [0, 1, -6]
look_at = [0, 0, 0]
[[light]]
position = [3, 5, -3]
[[sphere]]
center = [0, 0, 0]
radius = 1.5
[[plane]]
normal = [0, 1, 0]
offset = -1.5
"""


def error_line(stderr: str) -> str:
    lines = [x for x in stderr.splitlines() if x.startswith("scanray: error: ")]
    assert len(lines) == 1, stderr
    return lines[0][len("scanray: error: "):]


# ---- the option word


def test_options_encode_each_field_in_its_bits() -> None:
    assert render_options() == 0
    assert render_options(adaptive=True) == 2 << 7 == link.OPT_ON << link.OPT_ADAPTIVE_SHIFT
    assert render_options(adaptive=False) == 1 << 7 == link.OPT_OFF << link.OPT_ADAPTIVE_SHIFT
    assert render_options(progressive=True) == 2 << 9
    assert render_options(progressive=False) == 1 << 9
    assert render_options(4, True, False, True) == 4 | 2 << 5 | 1 << 7 | 2 << 9
    assert render_options(16, False, True, False) == 16 | 1 << 5 | 2 << 7 | 1 << 9
    with pytest.raises(ScanrayError):
        render_options(3)


# ---- the one sentence for a device without the feature


@pytest.mark.parametrize("board,feature,want", [
    (BOARD, link.FEAT_ADAPTIVE,
     "this board's firmware renders every pixel: it has no adaptive sampling (rebuild and "
     f"flash it: make firmware BOARD={BOARD} && make flash BOARD={BOARD})"),
    (BOARD, link.FEAT_PROGRESSIVE,
     "this board's firmware draws its panel top to bottom: it has no progressive display "
     f"(rebuild and flash it: make firmware BOARD={BOARD} && make flash BOARD={BOARD})"),
    ("sim", link.FEAT_ADAPTIVE, "this simulator (scanray-sim) renders every pixel: it has no "
     "adaptive sampling (rebuild it: make sim)"),
    ("my board", link.FEAT_ADAPTIVE, "this board's firmware renders every pixel: it has no "
     "adaptive sampling (rebuild and flash it: make firmware BOARD=... && make flash "
     "BOARD=...)"),
], ids=["adaptive", "progressive", "sim", "odd-name"])
def test_sentences(board: str, feature: int, want: str) -> None:
    assert lacks_feature(board, feature) == want


class Recorder:
    """A fake board with `features` that records each CAPTURE's options
    word and refuses the capture itself (so nothing more is needed), and
    takes uploads."""

    def __init__(self, features: int) -> None:
        self.features = features
        self.options: list[int] = []
        self.committed: list[bytes] = []
        self.blob = bytearray()

    def __call__(self, t: int, s: int, p: bytes) -> list[tuple[int, bytes]]:
        if t == T.HELLO:
            return [(t | T.RESPONSE, hello_payload(features=self.features, board=BOARD))]
        if t == T.CAPTURE:
            self.options.append(struct.unpack_from("<H", p, 10)[0])
            return [(T.ERROR, struct.pack("<Hh", link.Code.RENDER, 0) + b"refused")]
        if t == T.UPLOAD_BEGIN:
            self.blob = bytearray()
            return [(t | T.RESPONSE, struct.pack("<II", 16384, 508))]
        if t == T.UPLOAD_CHUNK:
            (off,) = struct.unpack_from("<I", p)
            self.blob[off:] = p[4:]
            return [(t | T.RESPONSE, struct.pack("<I", len(self.blob)))]
        if t == T.UPLOAD_COMMIT:
            self.committed.append(bytes(self.blob))
            return [(t | T.RESPONSE, struct.pack("<HHII", 32, 24, len(self.blob),
                                                 link.crc32(bytes(self.blob))))]
        return []


@pytest.mark.parametrize("flag,feature", [("--adaptive", link.FEAT_ADAPTIVE),
                                          ("--progressive", link.FEAT_PROGRESSIVE)])
def test_capture_on_is_refused_without_the_feature(fake: Callable[..., FakeDevice],
                                                   tmp_path: Path, flag: str,
                                                   feature: int) -> None:
    rec = Recorder(OLD_FEATURES)
    d = fake(rec)
    out = tmp_path / "f.png"
    p = run_cli("capture", "--port", d.url, "-o", str(out), flag, "--timeout", "0.5",
                "--no-progress")
    assert_user_error(p)
    assert error_line(p.stderr) == f"capture: {flag}: {lacks_feature(BOARD, feature)}"
    assert rec.options == [] and not out.exists(), "nothing was asked of the device"


def test_capture_off_goes_unsaid_to_a_device_without_it(fake: Callable[..., FakeDevice],
                                                        tmp_path: Path) -> None:
    """Off is what such a device does anyway: the options word stays 0 (a
    firmware from before the bits would refuse them)."""
    rec = Recorder(OLD_FEATURES)
    d = fake(rec)
    p = run_cli("capture", "--port", d.url, "-o", str(tmp_path / "f.png"), "--no-adaptive",
                "--no-progressive", "--timeout", "0.5", "--no-progress")
    assert_user_error(p, "device said: refused")
    assert rec.options and set(rec.options) == {0}


@pytest.mark.parametrize("args,want", [
    (["--adaptive"], 2 << 7), (["--no-adaptive"], 1 << 7), (["--progressive"], 2 << 9),
    (["--no-progressive"], 1 << 9), (["--adaptive", "--progressive", "--samples", "4"],
                                     4 | 2 << 7 | 2 << 9),
    ([], 0)])
def test_capture_sends_the_option_bits(fake: Callable[..., FakeDevice], tmp_path: Path,
                                       args: list[str], want: int) -> None:
    rec = Recorder(OLD_FEATURES | link.FEAT_ADAPTIVE | link.FEAT_PROGRESSIVE)
    d = fake(rec)
    p = run_cli("capture", "--port", d.url, "-o", str(tmp_path / "f.png"), *args,
                "--timeout", "0.5", "--no-progress")
    assert_user_error(p, "device said: refused")
    assert rec.options and set(rec.options) == {want}


def test_the_option_flags_exclude_each_other() -> None:
    p = run_cli("capture", "--port", "loop://", "-o", "f.png", "--adaptive", "--no-adaptive")
    assert p.returncode == 2 and "not allowed with argument" in p.stderr


# ---- upload: the scene goes, with a warning


WARN_ADAPTIVE = (f"the scene asks for render.adaptive, which this board ({BOARD}) does not "
                 f"have: it draws every pixel, the full picture, only slower (rebuild and "
                 f"flash it: make firmware BOARD={BOARD} && make flash BOARD={BOARD})")
WARN_PROGRESSIVE = (f"the scene asks for render.progressive, which this board ({BOARD}) does "
                    f"not have: it draws its panel top to bottom (rebuild and flash it: make "
                    f"firmware BOARD={BOARD} && make flash BOARD={BOARD})")


@pytest.mark.parametrize("keys,features,want", [
    ("adaptive = true\nprogressive = true\n", OLD_FEATURES, [WARN_ADAPTIVE, WARN_PROGRESSIVE]),
    ("adaptive = true\n", OLD_FEATURES, [WARN_ADAPTIVE]),
    ("progressive = true\n", OLD_FEATURES | link.FEAT_ADAPTIVE, [WARN_PROGRESSIVE]),
    ("adaptive = true\nprogressive = true\n",
     OLD_FEATURES | link.FEAT_ADAPTIVE | link.FEAT_PROGRESSIVE, []),
    ("", OLD_FEATURES, []),
], ids=["both", "adaptive", "progressive", "has-both", "neither"])
def test_upload_warns_and_uploads(fake: Callable[..., FakeDevice], tmp_path: Path, keys: str,
                                  features: int, want: list[str]) -> None:
    rec = Recorder(features)
    d = fake(rec)
    f = tmp_path / "s.toml"
    f.write_text(SCENE.format(keys=keys))
    p = run_cli("upload", str(f), "--port", d.url, "--timeout", "0.5", "--no-progress")
    assert p.returncode == 0, p.stderr
    assert rec.committed == [compile_scene(load_text(f.read_text(), str(f))).blob]
    warnings = [x for x in p.stderr.splitlines() if x.startswith("scanray: warning: ")]
    assert warnings == [f"scanray: warning: {f}: {w}" for w in want], p.stderr
    assert "committed" in p.stdout


# ---- the simulator as a device


def test_the_simulator_has_adaptive_sampling(tmp_path: Path) -> None:
    require_file(SIM, "run `make` first")
    with SimDevice("tcp") as d:
        with Client(d.url) as c:
            assert c.info is not None and c.info.has(link.FEAT_ADAPTIVE)
        p = run_cli("info", "--port", d.url)
        assert p.returncode == 0, p.stderr
        (feats,) = [x for x in p.stdout.splitlines() if x.startswith("features:")]
        assert "adaptive" in feats.split(": ", 1)[1].split(", ")
        for flag in ("--adaptive", "--no-adaptive"):
            out = tmp_path / f"{flag[2:]}.png"
            p = run_cli("capture", "--port", d.url, "-o", str(out), "--width", "32",
                        "--height", "24", flag, "--no-progress")
            assert p.returncode == 0, p.stderr
            assert out.stat().st_size > 0


def test_a_scene_with_the_keys_runs_on_the_simulator(tmp_path: Path) -> None:
    """Upload warns only about what the simulator lacks; capture follows."""
    require_file(SIM, "run `make` first")
    f = tmp_path / "s.toml"
    f.write_text(SCENE.format(keys="adaptive = true\nprogressive = true\n"))
    with SimDevice("tcp") as d:
        with Client(d.url) as c:
            assert c.info is not None
            has_prog = c.info.has(link.FEAT_PROGRESSIVE)
        p = run_cli("upload", str(f), "--port", d.url, "--no-progress")
        assert p.returncode == 0, p.stderr
        warnings = [x for x in p.stderr.splitlines() if x.startswith("scanray: warning: ")]
        assert not any("render.adaptive" in w for w in warnings), warnings
        assert any("render.progressive" in w for w in warnings) != has_prog, warnings
        p = run_cli("capture", "--port", d.url, "-o", str(tmp_path / "c.png"), "--no-progress")
        assert p.returncode == 0, p.stderr


def test_adaptive_casts_fewer_rays_on_the_device() -> None:
    """The option reaches the renderer: CAPTURE's ray count drops with it."""
    require_file(SIM, "run `make` first")
    blob = compile_scene(load_text(SCENE.format(keys=""), "s.toml")).blob
    with SimDevice("tcp") as d, Client(d.url) as c:
        c.upload(blob)
        full = c.capture(96, 72, adaptive=False)
        fast = c.capture(96, 72, adaptive=True)
        assert full.rays >= 96 * 72
        assert fast.rays < full.rays, (fast.rays, full.rays)


# ---- scanray render (the simulator writing a PNG)


FAKE_SIM = """#!/bin/sh
echo "$@" > "{log}"
out=""
while [ $# -gt 0 ]; do
  if [ "$1" = "-o" ]; then out="$2"; fi
  shift
done
printf "PNGDATA" > "$out"
"""


@pytest.mark.parametrize("args,passed,note", [
    (["--adaptive"], ["--adaptive"], None),
    (["--no-adaptive"], ["--no-adaptive"], None),
    (["--progressive"], [], "--progressive"),
    (["--no-progressive", "--adaptive"], ["--adaptive"], "--no-progressive"),
    ([], [], None),
])
def test_render_passes_adaptive_and_notes_progressive(tmp_path: Path, args: list[str],
                                                      passed: list[str],
                                                      note: str | None) -> None:
    log = tmp_path / "args.log"
    sim = tmp_path / "fake-sim"
    sim.write_text(FAKE_SIM.format(log=log))
    sim.chmod(0o755)
    f = tmp_path / "s.toml"
    f.write_text(SCENE.format(keys=""))
    out = tmp_path / "img.png"
    env = dict(os.environ, SCANRAY_SIM=str(sim))
    p = run_cli("render", str(f), "-o", str(out), "--no-progress", *args, env=env)
    assert p.returncode == 0, p.stderr
    sent = log.read_text().split()
    assert [a for a in sent if a.startswith("--") and ("adaptive" in a or "progressive" in a)] \
        == passed
    notes = [x for x in p.stderr.splitlines() if x.startswith("scanray: note: ")]
    if note is None:
        assert notes == []
    else:
        assert notes == [f"scanray: note: {note}: a PNG render has no panel to draw passes on, "
                         f"so the picture is the same either way (a board draws them: scanray "
                         f"capture --show --progressive)"]
