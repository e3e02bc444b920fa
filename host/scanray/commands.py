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
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .blob import Compiled, c_array, compile_scene, is_c_identifier
from .errors import EXIT_FAILURE, EXIT_USAGE, ScanrayError
from .scene import MAX_SIZE, load_scene

FORMATS = ("rgb888", "rgb565")
SIM_ENV = "SCANRAY_SIM"
SIM_NAME = "scanray-sim"
#: <repo root>/build/sim/scanray-sim, found relative to this package (host/scanray/).
REPO_SIM = Path(__file__).resolve().parents[2] / "build" / "sim" / SIM_NAME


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
    compiled: Compiled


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
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise ScanrayError(f"{out}: cannot write: {e.strerror or e}") from None
    _commit(tmp, out)


def _guard_output(scene: Path, out: Path) -> None:
    if _same_file(scene, out):
        raise ScanrayError(f"{out}: refusing to overwrite the input scene")


def check(scene: Path) -> Compiled:
    """Load, validate and compile `scene` without writing anything."""
    return compile_scene(load_scene(scene))


def compile_(scene: Path, output: Path, c_name: str | None = None) -> CompileResult:
    """Compile `scene` to a blob file, or to C source defining `c_name` if given."""
    if c_name is not None and not is_c_identifier(c_name):
        raise ScanrayError(f"--c-array: '{c_name}' is not a C identifier")
    _guard_output(scene, output)
    compiled = compile_scene(load_scene(scene))
    data = compiled.blob
    if c_name is not None:
        source = scene.name.replace("*/", "*_/")
        data = c_array(compiled.blob, c_name, source).encode("ascii")
    write_atomic(output, data)
    return CompileResult(output, len(data), compiled)


def find_simulator() -> Path:
    """The simulator: $SCANRAY_SIM, else <repo>/build/sim/scanray-sim, else on PATH."""
    env = os.environ.get(SIM_ENV)
    if env:
        p = Path(env)
        if not (p.is_file() and os.access(p, os.X_OK)):
            raise ScanrayError(f"simulator not found: {SIM_ENV}={env} is not an executable "
                               "file", EXIT_FAILURE)
        return p
    if REPO_SIM.is_file() and os.access(REPO_SIM, os.X_OK):
        return REPO_SIM
    found = shutil.which(SIM_NAME)
    if found:
        return Path(found)
    raise ScanrayError(f"simulator not found: no {REPO_SIM} and no {SIM_NAME} on PATH; "
                       f"run `make` in the repository root to build it (or set {SIM_ENV})",
                       EXIT_FAILURE)


def render(scene: Path, output: Path, width: int | None = None, height: int | None = None,
           fmt: str = "rgb888", cull: bool = True) -> RenderResult:
    """Compile `scene` and render it to PNG `output` with the native simulator."""
    if fmt not in FORMATS:
        raise ScanrayError(f"--format: must be one of {', '.join(FORMATS)}, got '{fmt}'")
    for name, v in (("--width", width), ("--height", height)):
        if v is not None and not 1 <= v <= MAX_SIZE:
            raise ScanrayError(f"{name}: must be 1..{MAX_SIZE}, got {v}")
    _guard_output(scene, output)
    compiled = compile_scene(load_scene(scene))
    sim = find_simulator()
    w = width if width is not None else compiled.width
    h = height if height is not None else compiled.height
    with tempfile.TemporaryDirectory(prefix="scanray-") as tmpdir:
        blob = Path(tmpdir) / "scene.srb"
        blob.write_bytes(compiled.blob)
        png = _temp_beside(output, ".png")
        cmd = [str(sim), str(blob), "-o", str(png), "--width", str(w), "--height", str(h),
               "--format", fmt]
        if not cull:
            cmd.append("--no-cull")
        try:
            proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True,
                                  text=True, errors="replace", check=False)
        except OSError as e:
            png.unlink(missing_ok=True)
            raise ScanrayError(f"cannot run the simulator {sim}: {e.strerror or e}",
                               EXIT_FAILURE) from None
        if proc.returncode != 0 or png.stat().st_size == 0:
            png.unlink(missing_ok=True)
            detail = (proc.stderr or proc.stdout).strip() or f"exit status {proc.returncode}"
            raise ScanrayError(f"the simulator failed ({sim}): {detail}", EXIT_FAILURE)
        _commit(png, output)
    return RenderResult(output, w, h, fmt, sim, compiled)


__all__ = ["EXIT_USAGE", "CompileResult", "RenderResult", "check", "compile_", "find_simulator",
           "render", "write_atomic"]
