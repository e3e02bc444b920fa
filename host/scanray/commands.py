"""One typed function per `scanray` subcommand.

These do the work and return what happened; they never print and never
exit. Errors are raised as `ScanrayError` (see errors.py); `cli.main` is the
only place that turns them into messages and exit codes.

Output files are written atomically: to a temporary file in the target's
directory, renamed over the target only when everything succeeded, so a
failed command leaves no (partial) output behind.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .blob import Compiled, c_array, compile_scene, is_c_identifier
from .errors import EXIT_FAILURE, EXIT_USAGE, ScanrayError
from .scene import BLOB_MAGIC, BLOB_SUFFIX, MAX_SIZE, SAMPLES, Scene, load_scene, read_limited

FORMATS = ("rgb888", "rgb565")
SIM_ENV = "SCANRAY_SIM"
SIM_NAME = "scanray-sim"
_PKG = Path(__file__).resolve().parent
#: The checkout's simulator, <repo>/build/sim/scanray-sim, when this package
#: runs from a checkout (host/scanray/, an editable install); None when it is
#: installed (site-packages/scanray/), which has no build directory.
REPO_SIM: Path | None = (_PKG.parents[1] / "build" / "sim" / SIM_NAME
                         if _PKG.parent.name == "host" else None)
#: How find_simulator looks, for --help and its error (host/README.md says
#: the same).
SIM_RULE = (f"${SIM_ENV} if set, else the checkout's build/sim/{SIM_NAME} (when the "
            f"host tool runs from a checkout), else {SIM_NAME} on PATH")


@dataclass(frozen=True)
class CompileResult:
    output: Path
    size: int  # bytes written
    compiled: Compiled


@dataclass(frozen=True)
class RenderResult:
    output: Path
    width: int
    height: int
    fmt: str
    simulator: Path
    compiled: Compiled | None  # None when the input was a compiled blob


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def _temp_beside(out: Path, suffix: str) -> Path:
    """A new empty file in out's directory (raises ScanrayError if impossible)."""
    try:
        fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=suffix,
                                    dir=out.parent if str(out.parent) else ".")
    except OSError as e:
        raise ScanrayError(f"{out}: cannot write: {e.strerror or e}") from None
    os.close(fd)
    return Path(name)


def _commit(tmp: Path, out: Path) -> None:
    """Give tmp the usual new-file mode and rename it over out."""
    try:
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, out)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise ScanrayError(f"{out}: cannot write: {e.strerror or e}") from None


def write_atomic(out: Path, data: bytes) -> None:
    """Write data to out via a temporary file and a rename."""
    if out.is_dir():
        raise ScanrayError(f"{out}: cannot write: is a directory")
    tmp = _temp_beside(out, ".tmp")
    try:
        tmp.write_bytes(data)
        _commit(tmp, out)
    except OSError as e:
        raise ScanrayError(f"{out}: cannot write: {e.strerror or e}") from None
    finally:
        tmp.unlink(missing_ok=True)  # gone already unless something (a signal too) failed


def _guard_output(scene: Path, out: Path) -> None:
    if _same_file(scene, out):
        raise ScanrayError(f"{out}: refusing to overwrite the input scene")


def check(scene: Path) -> tuple[Scene, Compiled]:
    """Load, validate and compile `scene` without writing anything."""
    sc = load_scene(scene)
    return sc, compile_scene(sc)


#: C99 keywords and the names <stdint.h> defines: not usable as --c-array NAME.
_C_RESERVED = frozenset("""
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef
union unsigned void volatile while _Bool _Complex _Imaginary
int8_t int16_t int32_t int64_t uint8_t uint16_t uint32_t uint64_t intptr_t uintptr_t
intmax_t uintmax_t size_t
""".split())


def check_c_name(name: str) -> str:
    """`name` if it can name the C array (and NAME_len), else a ScanrayError."""
    if not is_c_identifier(name):
        raise ScanrayError(f"--c-array: '{name}' is not a C identifier")
    if name in _C_RESERVED or f"{name}_len" in _C_RESERVED:
        raise ScanrayError(f"--c-array: '{name}' is a C keyword or a <stdint.h> type; "
                           f"choose another name, e.g. {name}_blob")
    if name.startswith("__") or (name.startswith("_") and name[1:2].isupper()):
        raise ScanrayError(f"--c-array: '{name}' is reserved for the C implementation (it "
                           f"starts with __ or _ and a capital); choose another name")
    return name


def compile_file(scene: Path) -> Compiled:
    """Load and compile `scene`; the compiler's warnings (e.g. a bias below what
    the renderer can honour) go to standard error, as `check` prints them."""
    compiled = compile_scene(load_scene(scene))
    for w in compiled.warnings:
        print(f"scanray: warning: {scene}: {w}", file=sys.stderr)
    return compiled


#: The name endings `compile` writes to: a blob, or C source with --c-array.
BLOB_OUTPUTS = (BLOB_SUFFIX,)
C_OUTPUTS = (".c", ".h")
#: An ending a build rule may add after those for a file it renames later
#: (`-o boot_scene.c.new`).
_PENDING_SUFFIXES = (".tmp", ".new", ".part")


def check_compile_output(output: Path, c_array: bool) -> None:
    """Refuse an output name whose ending says another format than compile writes:
    .srb for a blob, .c or .h for C source (either may carry one more ending of
    _PENDING_SUFFIXES)."""
    endings = [x.lower() for x in output.suffixes]
    if len(endings) >= 2 and endings[-1] in _PENDING_SUFFIXES:
        endings.pop()
    exts = C_OUTPUTS if c_array else BLOB_OUTPUTS
    if not endings or endings[-1] not in exts:
        what, other = (("C source", f"a blob, without --c-array: {' or '.join(BLOB_OUTPUTS)}")
                       if c_array else
                       ("a scene blob", f"C source, with --c-array NAME: {' or '.join(C_OUTPUTS)}"))
        raise ScanrayError(f"-o {output}: compile writes {what}: the file name must end in "
                           f"{' or '.join(exts)} ({other})")


def compile_(scene: Path, output: Path, c_name: str | None = None) -> CompileResult:
    """Compile `scene` to a blob file, or to C source defining `c_name` if given."""
    if c_name is not None:
        check_c_name(c_name)
    _guard_output(scene, output)
    check_compile_output(output, c_name is not None)
    compiled = compile_file(scene)
    data = compiled.blob
    if c_name is not None:
        source = scene.name.replace("*/", "*_/")
        data = c_array(compiled.blob, c_name, source).encode("ascii")
    write_atomic(output, data)
    return CompileResult(output, len(data), compiled)


#: The scene format reference, package data: a copy of docs/scene-format.md
#: (the one to edit; tests/test_host_package.py holds the two equal), so an
#: installed package prints it without a checkout.
FORMAT_DOC = _PKG / "scene-format.md"


def format_reference() -> str:
    """The text of docs/scene-format.md, as shipped in the package."""
    try:
        return FORMAT_DOC.read_text(encoding="utf-8")
    except OSError as e:
        raise ScanrayError(f"the scene format reference is not here ({FORMAT_DOC}: "
                           f"{e.strerror or e}); the package is incomplete (reinstall it), "
                           f"or read docs/scene-format.md in the scanray repository",
                           EXIT_FAILURE) from None


def read_blob(path: Path) -> bytes | None:
    """The bytes of `path` if it is a compiled scene blob, else None."""
    try:
        with open(path, "rb") as f:
            head = f.read(len(BLOB_MAGIC))
    except OSError:
        return None  # load_scene says what is wrong with it
    if head != BLOB_MAGIC:
        return None
    return read_limited(path)


def find_simulator() -> Path:
    """The simulator, by SIM_RULE: $SCANRAY_SIM, else the checkout's
    build/sim/scanray-sim, else scanray-sim on PATH. A set $SCANRAY_SIM that
    is not an executable file is an error, not a reason to look further."""
    env = os.environ.get(SIM_ENV)
    if env:
        p = Path(env)
        if not (p.is_file() and os.access(p, os.X_OK)):
            raise ScanrayError(f"simulator not found: {SIM_ENV}={env} is not an executable "
                               "file", EXIT_FAILURE)
        return p
    if REPO_SIM is not None and REPO_SIM.is_file() and os.access(REPO_SIM, os.X_OK):
        return REPO_SIM
    found = shutil.which(SIM_NAME)
    if found:
        return Path(found)
    looked = (f"{SIM_ENV} is not set, there is no {REPO_SIM} and no {SIM_NAME} on PATH"
              if REPO_SIM is not None else
              f"{SIM_ENV} is not set and there is no {SIM_NAME} on PATH")
    raise ScanrayError(f"simulator not found: {looked} (the rule: {SIM_RULE}); run `make` "
                       f"in the repository root to build it, or set {SIM_ENV}", EXIT_FAILURE)


def _check_png_output(output: Path) -> None:
    if str(output) == "":
        raise ScanrayError("-o: the file name is empty")
    if str(output) == "-":
        if sys.stdout.isatty():
            raise ScanrayError("-o -: standard output is a terminal; redirect it to a file "
                               "(scanray render ... -o - > out.png)")
        return
    if output.suffix.lower() != ".png":
        raise ScanrayError(f"-o {output}: the simulator writes PNG only: the file name must "
                           f"end in .png")
    if output.is_dir():
        raise ScanrayError(f"{output}: cannot write: is a directory")


def _blob_size(blob: bytes) -> tuple[int, int] | None:
    """width, height of a version-1 blob's RENDER record, if that is how it starts."""
    if len(blob) >= 28 and blob[16] == 1:
        w, h = struct.unpack_from("<HH", blob, 24)
        if 1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE:
            return w, h
    return None


def _png_size(path: Path) -> tuple[int, int]:
    try:
        head = path.read_bytes()[:24]
        if head[:8] == b"\x89PNG\r\n\x1a\n":
            w, h = struct.unpack(">II", head[16:24])
            return int(w), int(h)
    except OSError:
        pass
    return 0, 0


def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    """Linux: the simulator gets SIGTERM when scanray dies, even by SIGKILL."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


_PROGRESS_RE = re.compile(r"line (\d+) of (\d+)")


def _run_simulator(cmd: list[str], sim: Path, height: int, progress: bool) -> tuple[int, str]:
    """Run the simulator; return (status, its messages). On a terminal its line
    progress (which it prints only to a terminal) drives a progress bar. The child
    never outlives this call: interrupted, it is stopped and waited for."""
    use_pty = progress and sys.stderr.isatty() and hasattr(os, "openpty")
    master = slave = -1
    if use_pty:
        master, slave = os.openpty()
        out: Any = slave
    else:
        out = subprocess.PIPE
    preexec = _die_with_parent if sys.platform.startswith("linux") else None
    try:
        proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out,
                                stderr=subprocess.STDOUT, preexec_fn=preexec)
    except OSError as e:
        for fd in (master, slave):
            if fd >= 0:
                os.close(fd)
        raise ScanrayError(f"cannot run the simulator {sim}: {e.strerror or e}",
                           EXIT_FAILURE) from None
    try:
        if not use_pty:
            data, _ = proc.communicate()
            return proc.returncode, data.decode("utf-8", "replace")
        os.close(slave)
        slave = -1
        from tqdm import tqdm

        # a terminal that reports no size (a fresh pty) gets 80 x 24, not a hidden bar
        cols, rows = shutil.get_terminal_size((80, 24))
        bar = tqdm(total=height, unit="line", desc="render", leave=False, file=sys.stderr,
                   ncols=cols, nrows=rows)
        text = ""
        try:
            while True:
                try:
                    chunk = os.read(master, 4096)
                except OSError:  # EIO: the child closed the terminal
                    break
                if not chunk:
                    break
                text += chunk.decode("utf-8", "replace")
                found = _PROGRESS_RE.findall(text[-200:])
                if found:
                    bar.update(max(0, int(found[-1][0]) - bar.n))
        finally:
            bar.close()
        proc.wait()
        # keep the messages, not the progress lines
        lines = [x for x in re.split(r"[\r\n]+", text) if x and not _PROGRESS_RE.search(x)]
        return proc.returncode, "\n".join(lines)
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        for fd in (master, slave):
            if fd >= 0:
                os.close(fd)


def render(scene: Path, output: Path, width: int | None = None, height: int | None = None,
           fmt: str = "rgb888", cull: bool = True, samples: int | None = None,
           dither: bool | None = None, progress: bool = False,
           adaptive: bool | None = None) -> RenderResult:
    """Compile `scene` (or take it as a compiled blob) and render it to PNG `output`
    ('-': standard output) with the native simulator. `samples`, `dither` and
    `adaptive` override the scene's render.samples, .dither and .adaptive
    when given."""
    if fmt not in FORMATS:
        raise ScanrayError(f"--format: must be one of {', '.join(FORMATS)}, got '{fmt}'")
    for name, v in (("--width", width), ("--height", height)):
        if v is not None and not 1 <= v <= MAX_SIZE:
            raise ScanrayError(f"{name}: must be 1..{MAX_SIZE}, got {v}")
    if samples is not None and samples not in SAMPLES:
        raise ScanrayError(f"--samples: must be one of 1, 4, 9, 16, got {samples}")
    _check_png_output(output)
    to_stdout = str(output) == "-"
    if not to_stdout:
        _guard_output(scene, output)
    blob = read_blob(scene)
    compiled: Compiled | None = None
    size: tuple[int, int] | None
    if blob is None:
        compiled = compile_file(scene)
        blob = compiled.blob
        size = (compiled.width, compiled.height)
    else:
        size = _blob_size(blob)
    sim = find_simulator()
    w = width if width is not None else (size[0] if size else None)
    h = height if height is not None else (size[1] if size else None)
    with tempfile.TemporaryDirectory(prefix="scanray-") as tmpdir:
        blob_path = Path(tmpdir) / "scene.srb"
        blob_path.write_bytes(blob)
        png = Path(tmpdir) / "out.png"
        try:
            if not to_stdout:
                png = _temp_beside(output, ".png")
            cmd = [str(sim), str(blob_path), "-o", str(png)]
            if w is not None:
                cmd += ["--width", str(w)]
            if h is not None:
                cmd += ["--height", str(h)]
            cmd += ["--format", fmt]
            if not cull:
                cmd.append("--no-cull")
            if samples is not None:
                cmd += ["--samples", str(samples)]
            if dither is not None:
                cmd.append("--dither" if dither else "--no-dither")
            if adaptive is not None:
                cmd.append("--adaptive" if adaptive else "--no-adaptive")
            status, detail = _run_simulator(cmd, sim, h or 0, progress)
            if status != 0 or not png.is_file() or png.stat().st_size == 0:
                detail = detail.strip() or f"exit status {status}"
                raise ScanrayError(f"the simulator failed ({sim}): {detail}", EXIT_FAILURE)
            if w is None or h is None:
                w, h = _png_size(png)
            if to_stdout:
                try:
                    sys.stdout.buffer.write(png.read_bytes())
                    sys.stdout.flush()
                except OSError as e:
                    raise ScanrayError(f"-o -: cannot write to standard output: "
                                       f"{e.strerror or e}") from None
            else:
                _commit(png, output)
        finally:
            if not to_stdout:
                png.unlink(missing_ok=True)
                Path(f"{png}.tmp").unlink(missing_ok=True)  # the simulator's own temporary
    return RenderResult(output, w or 0, h or 0, fmt, sim, compiled)


__all__ = ["EXIT_USAGE", "CompileResult", "RenderResult", "check", "check_c_name", "compile_",
           "find_simulator", "format_reference", "read_blob", "render", "write_atomic"]
