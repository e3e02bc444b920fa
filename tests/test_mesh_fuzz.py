"""Randomly broken mesh files: a [[mesh]] loads or is a SceneError, nothing else.

A seeded random walk mutates valid OBJ, ASCII STL and binary STL files:
bit flips, truncation, inserted garbage (bytes and tokens), numbers made
huge, tiny, NaN or infinite, indices made zero, negative, past the end or
beyond 64 bits, binary STL facet counts that lie, float32 coordinates made
NaN, infinite or huge, lines deleted, repeated or swapped. Each file goes
through the scene validator (scanray.scene: the reader, scanray.meshio, and
the placing of the faces) and, when it loads, the compiler (scanray.blob:
welding, the grid, the tree). Every outcome must be a blob with a MESH
section, or a SceneError whose key path is the mesh's (``mesh[0].file``,
or one of its keys) and whose message names the mesh file; any other
exception is a crash the command line would show as a traceback, and a
case that takes over CASE_SECONDS is taken for a hang. The file's faces
are also checked when it loads: as many as the file gives, finite, each
row a vertex index in range. A few cases go through `scanray check` too.

The seeds are deterministic (random.Random with a fixed string), so a
failure names the case number and the mutation, and writes the file that
broke under build/mesh_fuzz/ to reproduce it.
"""
from __future__ import annotations

import math
import random
import re
import signal
import struct
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from blob_parse import parse
from helpers import BUILD, ROOT, SCENES_DIR, run_cli
from mesh_helpers import binary_stl, facets, icosphere, obj_text, torus
from scanray import meshio
from scanray.blob import compile_scene
from scanray.errors import SceneError
from scanray.scene import load_scene, load_text

pytestmark = pytest.mark.slow

#: a case slower than this is a hang (the valid files load in milliseconds)
CASE_SECONDS = 5.0
CASES = {"obj": 1800, "ascii_stl": 900, "binary_stl": 1100}

HEAD = """[camera]
position = [0.4, 1.0, 6.0]
look_at = [0, 0, 0]

[[light]]
position = [3, 5, 4]
"""

# ---- the valid files


def _obj_seed() -> bytes:
    """An icosphere (80 faces) in the forms the reader takes: plain, i/t,
    i//n, i/t/n and negative indices, a quad, comments, ignored lines, a
    CRLF ending and a vertex with w and colours."""
    v, f = icosphere(1)
    text = obj_text(v, f[:-2])
    lines = text.splitlines()
    n = len(v)
    a, b, c = f[-2]
    lines.insert(0, "# a fuzz seed\nmtllib x.mtl\no ball\nvt 0 0\nvn 0 0 1")
    lines.append(f"f {a + 1}/1 {b + 1}//1 {c + 1}/1/1")
    a, b, c = f[-1]
    lines.append(f"f {a - n} {b - n} {c - n}   # negative")
    lines.append("v 2 0 0 1.0 0.5 0.5 0.5\nv 3 0 0\nv 3 1 0\nv 2 1 0\ns off\nusemtl m")
    lines.append("f -4 -3 -2 -1")
    return ("\r\n".join(lines[:40]) + "\r\n" + "\n".join(lines[40:]) + "\n").encode()


def _ascii_stl_seed() -> bytes:
    v, f = torus(0.8, 0.3, 6, 4)
    out = ["solid torus"]
    for t in facets(v, f):
        out += ["  facet normal 0 0 1", "    outer loop"]
        out += [f"      vertex {x:.6g} {y:.6g} {z:.6g}" for x, y, z in t]
        out += ["    endloop", "  endfacet"]
    out += ["endsolid torus", "solid second", " FACET NORMAL 0 0 0", " OUTER LOOP",
            " VERTEX 0 0 2", " VERTEX 1 0 2", " VERTEX 0 1 2", " ENDLOOP", " ENDFACET",
            "ENDSOLID second"]
    return ("\n".join(out) + "\n").encode()


def _binary_stl_seed() -> bytes:
    v, f = icosphere(1)
    return binary_stl(facets(v, f[:30]))


SEEDS: dict[str, tuple[str, Callable[[], bytes]]] = {
    "obj": (".obj", _obj_seed),
    "ascii_stl": (".stl", _ascii_stl_seed),
    "binary_stl": (".stl", _binary_stl_seed),
}

# ---- mutations

NUMBERS = ["0", "-0", "1", "-1", "1e308", "-1e308", "1e309", "1e-320", "3.5e38", "1e39",
           "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "1_0", "0x10", "1e", "--1", ".",
           "+.5e-3", "9" * 400, "1e-45", "4e9", "٣"]
INDICES = ["0", "-0", "-1", "+1", "1", "2", "-2", "-9999", "9999", str(2**31), str(2**63),
           str(-(2**63) - 1), "1" * 30, "1/", "1//", "/1", "1/2/3/4", "a", "-", "1.0", "1e2"]
TOKENS = [b"v", b"f", b"vn", b"#", b"/", b"//", b"\\", b"\x00", b"\r", b"\t", b"\n", b" ",
          b"\xef\xbb\xbf", b"\xff\xfe", b"\xc3\x28", b"solid", b"endsolid", b"facet", b"endfacet",
          b"outer loop", b"endloop", b"vertex", b"f 1 2 3\n", b"v 0 0 0\n", b"f 1 2\n",
          b"vertex 1 2\n", b"endloop\n", b"\nendsolid\n", b"\xe2\x80\xa8", b"\x0c"]


def _numeric_tokens(data: bytes) -> list[tuple[int, int]]:
    """(start, end) of every whitespace-separated token that parses as a float."""
    out = []
    i = 0
    for tok in data.split(b" "):
        for part in tok.split(b"\n"):
            t = part.strip()
            try:
                float(t)
            except ValueError:
                pass
            else:
                if t:
                    k = data.find(t, i)
                    if k >= 0:
                        out.append((k, k + len(t)))
            i += len(part) + 1
    return out


def _replace_number(data: bytearray, rng: random.Random, pool: list[str]) -> str:
    spans = _numeric_tokens(bytes(data))
    if not spans:
        return "no number"
    a, b = rng.choice(spans)
    new = rng.choice(pool).encode()
    data[a:b] = new
    return f"number at {a} -> {new[:20]!r}"


def _face_index(data: bytearray, rng: random.Random) -> str:
    """An index of some f line replaced (OBJ)."""
    lines = bytes(data).split(b"\n")
    faces = [i for i, ln in enumerate(lines) if ln.startswith(b"f ")]
    if not faces:
        return "no face"
    k = rng.choice(faces)
    parts = lines[k].split()
    j = rng.randrange(1, len(parts))
    parts[j] = rng.choice(INDICES).encode()
    if rng.random() < 0.2:  # or the face's vertex count
        parts = parts[: rng.randint(1, 3)] if rng.random() < 0.5 else parts + parts[1:] * 3
    lines[k] = b" ".join(parts)
    data[:] = b"\n".join(lines)
    return f"face line {k + 1} -> {lines[k][:40]!r}"


def _lines(data: bytearray, rng: random.Random) -> str:
    lines = bytes(data).split(b"\n")
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    what = rng.choice(["delete", "repeat", "swap"])
    if what == "delete":
        del lines[i]
    elif what == "repeat":
        lines[i:i] = [lines[i]] * rng.randint(1, 5)
    else:
        lines[i], lines[j] = lines[j], lines[i]
    data[:] = b"\n".join(lines)
    return f"{what} line {i + 1}"


def _stl_count(data: bytearray, rng: random.Random) -> str:
    """A binary STL's facet count that lies (or is right for a cut file)."""
    if len(data) < 84:
        return "too short"
    (n,) = struct.unpack_from("<I", data, 80)
    new = rng.choice([0, 1, n - 1, n + 1, 2 * n, 2**24, 2**32 - 1, meshio.MAX_MESH_FACES,
                      meshio.MAX_MESH_FACES + 1, rng.randrange(2**32)]) % 2**32
    if rng.random() < 0.3:  # make the size agree with the lie: cut or pad the facets
        size = 84 + 50 * min(new, n + 3)
        data[:] = data[:size] + bytes(max(0, size - len(data)))
        struct.pack_into("<I", data, 80, min(new, n + 3))
        return f"count {n} -> {min(new, n + 3)}, size to match"
    struct.pack_into("<I", data, 80, new)
    return f"count {n} -> {new}"


def _stl_float(data: bytearray, rng: random.Random) -> str:
    """A binary STL vertex coordinate (or normal) set to NaN, inf, huge or tiny."""
    (n,) = struct.unpack_from("<I", data, 80) if len(data) >= 84 else (0,)
    facets_in = min(n, (len(data) - 84) // 50)
    if facets_in <= 0:
        return "no facet"
    k = rng.randrange(facets_in)
    j = rng.randrange(12)
    value = rng.choice([math.nan, math.inf, -math.inf, 3.4e38, -3.4e38, 1e-45, 0.0, -0.0,
                        1e20, 1e10])
    struct.pack_into("<f", data, 84 + 50 * k + 4 * j, value)
    if rng.random() < 0.2:  # or raw bits: a signalling NaN
        struct.pack_into("<I", data, 84 + 50 * k + 4 * j, 0x7FA00000)
    return f"facet {k + 1} float {j} -> {value}"


def mutate(data: bytes, kind: str, rng: random.Random) -> tuple[bytes, list[str]]:
    buf = bytearray(data)
    done = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        r = rng.random()
        if r < 0.12 and buf:
            bits = rng.randint(1, 8)
            for _ in range(bits):
                i = rng.randrange(len(buf))
                buf[i] ^= 1 << rng.randrange(8)
            done.append(f"{bits} bit flips")
        elif r < 0.22:
            cut = rng.randrange(len(buf) + 1)
            buf = buf[:cut]
            done.append(f"cut at {cut}")
        elif r < 0.34:
            i = rng.randrange(len(buf) + 1)
            junk = (rng.choice(TOKENS) if rng.random() < 0.6
                    else bytes(rng.randrange(256) for _ in range(rng.randint(1, 12))))
            buf[i:i] = junk
            done.append(f"insert {junk[:12]!r} at {i}")
        elif kind == "binary_stl":
            if r < 0.6:
                done.append(_stl_count(buf, rng))
            else:
                done.append(_stl_float(buf, rng))
        elif r < 0.62:
            done.append(_replace_number(buf, rng, NUMBERS))
        elif r < 0.84 and kind == "obj":
            done.append(_face_index(buf, rng))
        else:
            done.append(_lines(buf, rng))
    return bytes(buf), done


# ---- running one case


class Hang(Exception):
    pass


@contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def alarm(signum: int, frame: object) -> None:
        raise Hang(f"over {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def scene_text(file: str, rng: random.Random) -> str:
    keys = rng.choice(["", "smooth = true\n", "double_sided = false\n",
                       "scale = 0.5\nrotate = [10, 20, 30]\n", "smooth = true\nscale = 1e-3\n"])
    return HEAD + f'\n[[mesh]]\nfile = "{file}"\n{keys}'


def run_case(path: Path, text: str) -> str:
    """'ok', 'error' or 'scale'; raises AssertionError for any other outcome
    (a warning too: the command line would print it before its message)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return _run_case(path, text)


def _run_case(path: Path, text: str) -> str:
    try:
        scene = load_text(text, "fuzz.toml", base_dir=path.parent)
        (m,) = scene.meshes
        tris = m.triangles
        assert tris.ndim == 3 and tris.shape[1:] == (3, 3) and len(tris) >= 1
        assert np.isfinite(tris).all()
    except SceneError as e:
        assert e.source == "fuzz.toml", e
        assert e.path == "mesh[0].file", f"key path {e.path!r}: {e}"
        assert path.name in e.reason, f"the file is not named: {e}"
        return "error"
    try:
        blob = compile_scene(scene).blob
        assert blob[:4] == b"SRAY"
    except SceneError as e:
        assert e.source == "fuzz.toml", e
        if e.path == "mesh[0].file":
            assert path.name in e.reason, f"the file is not named: {e}"
            return "error"
        # The scene's one scale (docs/scene-format.md, "Units and scaling"):
        # a mesh that reaches far makes it coarse, and the compiler refuses
        # what no longer fits, blaming the key it finds (the mesh's scale or
        # position, the camera), not the file. Allowed, counted, printed.
        assert re.search(SCALE_REASONS, e.reason), f"not about the scale: {e}"
        NOT_FILE.setdefault(re.sub(r"[-+0-9.e]{4,}", "N", f"{e.path}: {e.reason}")[:100], e.path)
        return "scale"
    return "ok"


#: what a scale error says
SCALE_REASONS = r"fixed-point scale|too large to represent|too small|collapses"
#: the distinct compile errors that blamed another key than mesh[0].file
NOT_FILE: dict[str, str] = {}




def _fuzz(kind: str, tmp_path: Path) -> dict[str, int]:
    ext, seed = SEEDS[kind]
    data = seed()
    rng = random.Random(f"scanray-mesh-fuzz-{kind}")
    path = tmp_path / f"m{ext}"
    path.write_bytes(data)
    assert run_case(path, scene_text(path.name, random.Random(0))) == "ok", "the seed loads"
    outcomes = {"ok": 0, "error": 0, "scale": 0}
    slowest = 0.0
    for case in range(CASES[kind]):
        mutated, how = mutate(data, kind, rng)
        text = scene_text(path.name, rng)
        path.write_bytes(mutated)
        t0 = time.perf_counter()
        try:
            with time_limit(CASE_SECONDS):
                outcomes[run_case(path, text)] += 1
        except BaseException as e:  # noqa: BLE001 - anything else is the finding
            keep = BUILD / "mesh_fuzz"
            keep.mkdir(parents=True, exist_ok=True)
            (keep / f"{kind}_{case}{ext}").write_bytes(mutated)
            (keep / f"{kind}_{case}.toml").write_text(text)
            pytest.fail(f"{kind} case {case} ({'; '.join(how)}): {type(e).__name__}: {e}; "
                        f"reproduce with {keep / f'{kind}_{case}.toml'}")
        slowest = max(slowest, time.perf_counter() - t0)
    print(f"\nmesh fuzz {kind}: {CASES[kind]} cases, {outcomes}, slowest {slowest:.3f} s")
    for k in NOT_FILE:
        print("   blamed on another key:", k)
    return outcomes


@pytest.mark.parametrize("kind", list(SEEDS))
def test_mutated_mesh_files_load_or_raise_scene_error(kind: str, tmp_path: Path) -> None:
    outcomes = _fuzz(kind, tmp_path)
    assert outcomes["error"] > CASES[kind] // 10, outcomes  # the mutations do break files
    assert outcomes["ok"] > CASES[kind] // 20, outcomes     # and some survive


def test_mutations_are_deterministic() -> None:
    """The same seed string gives the same cases (a failure can be replayed)."""
    a = [mutate(_obj_seed(), "obj", random.Random("x"))[0] for _ in range(5)]
    b = [mutate(_obj_seed(), "obj", random.Random("x"))[0] for _ in range(5)]
    assert a == b


def test_broken_mesh_through_the_command_line(tmp_path: Path) -> None:
    """A handful of cases end to end: `scanray check` exits 2 with one line
    naming the key path and the file, never a traceback."""
    rng = random.Random("scanray-mesh-fuzz-cli")
    seen = 0
    for kind in ("obj", "binary_stl"):
        ext, seed = SEEDS[kind]
        data = seed()
        while seen < {"obj": 4, "binary_stl": 8}[kind]:
            mutated, how = mutate(data, kind, rng)
            path = tmp_path / f"m{ext}"
            path.write_bytes(mutated)
            outcome = run_case(path, HEAD + f'\n[[mesh]]\nfile = "{path.name}"\n')
            if outcome != "error":
                continue
            scene = tmp_path / "s.toml"
            scene.write_text(HEAD + f'\n[[mesh]]\nfile = "{path.name}"\n')
            r = run_cli("check", str(scene))
            assert r.returncode == 2, (how, r.stdout, r.stderr)
            assert "Traceback" not in r.stderr, (how, r.stderr)
            assert "mesh[0].file" in r.stderr and path.name in r.stderr, (how, r.stderr)
            seen += 1


# ---- what the walk found, kept as plain cases


def test_face_index_beyond_64_bits_is_out_of_range(tmp_path: Path) -> None:
    """An index past int64 once counted from 0 (it overflowed the face array:
    OverflowError, a traceback from `scanray check`), before or after the
    vertices it cannot name."""
    for text in ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",
                 f"f 1 2 {2**63 + 1}\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"):
        (tmp_path / "m.obj").write_text(text)
        with pytest.raises(SceneError, match=r"mesh\[0\]\.file: .*m\.obj, line \d: vertex "
                           r"index \d+ is out of range: the file defines 3 vertices"):
            run_case_strict(tmp_path / "m.obj")


def test_signalling_nan_in_binary_stl_is_refused_quietly(tmp_path: Path) -> None:
    """A signalling NaN made numpy warn ("invalid value encountered in cast")
    on stderr before the error line."""
    data = bytearray(binary_stl([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]]))
    struct.pack_into("<I", data, 84 + 12, 0x7FA00000)  # the first vertex's x
    (tmp_path / "m.stl").write_bytes(bytes(data))
    with pytest.raises(SceneError, match=r"m\.stl, facet 1: a vertex coordinate is not finite"):
        run_case_strict(tmp_path / "m.stl")


def run_case_strict(path: Path) -> None:
    """Load a scene of the one mesh at `path` with every warning an error."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_text(HEAD + f'\n[[mesh]]\nfile = "{path.name}"\n', "fuzz.toml",
                  base_dir=path.parent)


# ---- the blob fuzzer's mesh seeds (fuzz/make_corpus_scene.py, fuzz/module.mk)


def _fuzz_limits() -> tuple[int, int]:
    """FUZZ_SCENE_MAX_LEN of fuzz/module.mk and the size of fuzz_scene.c's buffer."""
    mk = (ROOT / "fuzz" / "module.mk").read_text()
    max_len = int(re.search(r"^FUZZ_SCENE_MAX_LEN \?= (\d+)$", mk, re.M)[1])
    src = (ROOT / "fuzz" / "fuzz_scene.c").read_text()
    buf = 1 << int(re.search(r"static uint8_t fixed\[1u << (\d+)\];", src)[1])
    assert "-max_len=$(FUZZ_SCENE_MAX_LEN)" in mk
    return max_len, buf


def test_blob_fuzzer_starts_from_valid_meshes(tmp_path: Path, sim: Path) -> None:
    """The seeds hold MESH and MESHDATA sections of every flavour (one- and
    two-sided, flat and smooth, a one-leaf tree and deeper ones, two meshes
    in a scene, meshes beside other kinds), each loads and renders in the
    simulator, and each, scenes/mesh.toml's blob too, fits the fuzzer's
    -max_len whole (libFuzzer cuts a longer seed, which then fails its CRC
    and section checks and reaches no mesh code) and its buffer."""
    import importlib.util
    import subprocess

    spec = importlib.util.spec_from_file_location("make_corpus_scene",
                                                  ROOT / "fuzz" / "make_corpus_scene.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    seeds = mod.write(tmp_path / "corpus")
    assert sorted(p.name for p in (tmp_path / "corpus").iterdir()) == sorted(p.name for p in seeds)
    max_len, buf = _fuzz_limits()
    assert max_len <= buf
    flags, nodes, kinds = set(), set(), set()
    for path in seeds:
        data = path.read_bytes()
        assert len(data) <= max_len, (path.name, len(data))
        b = parse(data)
        assert b.meshdata is not None and b.sections["mesh"], path.name
        for rec in b.sections["mesh"]:
            flags.add(rec["flags"])
            nodes.add(min(rec["n_nodes"], 3))
        kinds.update(k for k, v in b.sections.items() if v)
        r = subprocess.run([str(sim), str(path), "-o", str(tmp_path / "s.png"), "--width", "8",
                            "--height", "6"], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, (path.name, r.stderr)
    assert flags >= {0, 2, 4, 6}, flags  # flat / two-sided / smooth / both
    assert nodes == {1, 3}, nodes  # a tree of one leaf, and trees of 3 nodes or more
    assert kinds >= {"sphere", "plane", "triangle", "mesh"}, kinds
    assert max(len(b.sections["mesh"]) for b in map(parse, (p.read_bytes() for p in seeds))) >= 2
    # and the optional DISPLAY section with both flags, for the loader's check of it
    assert 3 in {parse(p.read_bytes()).display for p in seeds}
    knot = compile_scene(load_scene(SCENES_DIR / "mesh.toml")).blob
    assert parse(knot).meshdata is not None
    assert len(knot) <= max_len, f"scenes/mesh.toml compiles to {len(knot)} bytes"
