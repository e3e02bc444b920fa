"""Every file and function a comment or a Markdown page names exists.

A name is a path with a folder and an extension (`firmware/core/sr_fx.h`,
`tests/reference/*.py` is a glob and not checked) or a bare file name with a
source extension (`sr_fx.h`, `blob.py`, `scene-format.md`, `board.mk`,
`demo.toml`). It is found when it exists relative to the repository root,
relative to the naming file's folder or one of that folder's parents, or (a
bare name) as the base name of a file in the tree (a name several files
share, such as each board's board.mk, names them all), or (a path) as the
tail of a file's path. Names in comments are read from C and
header comments, Python comments and docstrings, Makefile comments; a
Markdown page is read whole. ALLOWED lists the names that are deliberately
not files (outputs, examples, generated paths).

A function is a name written with empty parentheses (`sr_scene_load()`,
`cli.main()` counts as `main()`); it is found when that identifier occurs in
the code itself (C and Python with their comments and strings left out,
Makefiles, shell and JavaScript). NOT_CODE lists the few such names that
are deliberately not ours.

A section is a Markdown file name followed by a quoted heading
(`docs/numerics.md, "Shadow cones"`, `SCENE_BLOB.md "Header (16 bytes)"`); it is found
when that file has a heading of exactly that text. A link to `#anchor`
inside a page of docs/ must match one of the page's headings.

Every missing name is reported as FILE:LINE: NAME. The core's files
(firmware/core/, tests/c/) are checked by tests of their own.
"""
from __future__ import annotations

import ast
import functools
import io
import os
import re
import tokenize
from collections.abc import Iterator
from pathlib import Path

from helpers import ROOT

#: Folders never scanned nor searched (build outputs, tools' caches).
SKIP_DIRS = {".git", "build", ".venv", "node_modules", "__pycache__", ".pytest_cache",
             ".ruff_cache", ".mypy_cache"}

#: Bare names with these extensions are file names; with a folder, any extension is.
BARE_EXTS = {"c", "h", "py", "md", "mk", "toml"}

#: Names that are deliberately not files of the repository.
ALLOWED = {
    # outputs and examples in usage text
    "demo.png", "classic.png", "classic.srb", "demo_blob.c", "my.toml", "my.png",
    "my.srb", "my_sr.h", "out.png", "frame.png", "scene.toml", "scene.json",
    "models/bunny.obj",  # the [[mesh]] example's model (scene-format.md, `check`'s line)
    # files of other projects or of the system
    "pyproject.toml",  # named generically; host/pyproject.toml is the one
}

#: Prefixes of generated paths (the build tree, the virtual environment).
ALLOWED_PREFIXES = ("build/", "$(BUILD)/", ".venv/", "/")

#: Function names written with () in prose that are not identifiers of our code.
NOT_CODE = {
    "pow",      # the C library's, as the readings compare with it
    "_rgb888",  # README shorthand for sr_render_line_rgb888()
}

FUNC = re.compile(r"(?<![\w>$-])([A-Za-z_]\w*)\(\)")

NAME = re.compile(
    r"(?<![\w./:$*<>{}\[-])"                      # not inside a longer token or a URL
    r"((?:[\w.-]+/)*[\w-]+(?:\.[\w-]+)*\.([A-Za-z][A-Za-z0-9]*))"
    r"(?![\w/*{\[(-])")


@functools.cache
def tree() -> tuple[Path, ...]:
    """Every file of the repository (relative paths), build outputs left out."""
    out: list[Path] = []
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        rel = Path(dirpath).relative_to(ROOT)
        out.extend(rel / f for f in filenames)
    return tuple(out)


def c_comments(text: str) -> Iterator[tuple[int, str]]:
    """(line, text) of each comment in C source, string and char literals skipped."""
    i, n, line = 0, len(text), 1
    while i < n:
        ch = text[i]
        if ch == "\n":
            line += 1
            i += 1
        elif ch in "\"'":
            j = i + 1
            while j < n and text[j] != ch and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            line += text.count("\n", i, j)
            i = j + 1
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j
            yield line, text[i + 2:j]
            line += text.count("\n", i, j)
            i = j + 2
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            yield line, text[i + 2:j]
            i = j
        else:
            i += 1


def py_comments(text: str) -> Iterator[tuple[int, str]]:
    """(line, text) of each comment and docstring of Python source."""
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type == tokenize.COMMENT:
            yield tok.start[0], tok.string
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
                    and isinstance(body[0].value.value, str):
                yield body[0].lineno, body[0].value.value


def make_comments(text: str) -> Iterator[tuple[int, str]]:
    """(line, text) of each Makefile comment: from a # at a line start or after a blank."""
    for no, raw in enumerate(text.splitlines(), 1):
        m = re.search(r"(?:^|\s)#(.*)$", raw)
        if m:
            yield no, m.group(1)


def whole(text: str) -> Iterator[tuple[int, str]]:
    yield 1, text


def reader(path: Path):  # noqa: ANN201
    """The comment reader for a file, or None for a file that is not scanned."""
    if path.suffix in (".c", ".h"):
        return c_comments
    if path.suffix == ".py":
        return py_comments
    if path.suffix == ".mk" or path.name == "Makefile":
        return make_comments
    if path.suffix == ".md":
        return whole
    return None


@functools.cache
def comments(path: Path) -> tuple[tuple[int, str], ...]:
    """(line, text) of each comment of a scanned file (each read once)."""
    read = reader(path)
    return tuple(read((ROOT / path).read_text(encoding="utf-8")))


def names(path: Path) -> Iterator[tuple[int, str]]:
    """(line, name) of every file name that path's comments mention."""
    for start, chunk in comments(path):
        for m in NAME.finditer(chunk):
            name, ext = m.group(1), m.group(2)
            if "/" not in name and ext not in BARE_EXTS:
                continue
            if name.startswith(".") or name[0].isdigit():
                continue
            yield start + chunk.count("\n", 0, m.start()), name


class Index:
    """Lookups over the repository's files."""

    def __init__(self, files: tuple[Path, ...]) -> None:
        self.paths = {p.as_posix() for p in files}
        self.dirs = {q.as_posix() for p in files for q in p.parents}
        self.by_base = {p.name for p in files}

    def exists(self, name: str, where: Path) -> bool:
        if name in ALLOWED or name.startswith(ALLOWED_PREFIXES):
            return True
        for base in [where, *where.parents]:
            cand = os.path.normpath((base / name).as_posix())
            if cand in self.paths or cand in self.dirs:
                return True
        if "/" not in name:
            return name in self.by_base
        return any(p.endswith("/" + name) for p in self.paths)


def strip_c(text: str) -> str:
    """C source with its comments and string and char literals blanked."""
    out, last = [], 0
    spans = []
    i, n = 0, len(text)
    while i < n:
        ch = text[i]
        if ch in "\"'":
            j = i + 1
            while j < n and text[j] != ch and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            spans.append((i, j + 1))
            i = j + 1
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            spans.append((i, j))
            i = j
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            spans.append((i, j))
            i = j
        else:
            i += 1
    for a, b in spans:
        out.append(text[last:a])
        out.append(" ")
        last = b
    out.append(text[last:])
    return "".join(out)


def code_identifiers(files: list[Path] | tuple[Path, ...]) -> set[str]:
    """Every identifier that occurs in the repository's code (not its comments)."""
    ids: set[str] = set()
    word = re.compile(r"[A-Za-z_]\w*")
    for path in files:
        if path.suffix in (".c", ".h", ".S"):
            ids.update(word.findall(strip_c((ROOT / path).read_text(errors="replace"))))
        elif path.suffix == ".py":
            text = (ROOT / path).read_text(encoding="utf-8")
            ids.update(tok.string for tok in tokenize.generate_tokens(io.StringIO(text).readline)
                       if tok.type == tokenize.NAME)
        elif path.suffix in (".mk", ".sh", ".mjs", ".js", ".ld") or path.name == "Makefile":
            ids.update(word.findall((ROOT / path).read_text(errors="replace")))
    return ids


@functools.cache
def all_identifiers() -> frozenset[str]:
    return frozenset(code_identifiers(tree()) | NOT_CODE)


def missing_functions(part: str) -> list[str]:
    """FILE:LINE: NAME() for each function named in files of `part` that the code lacks."""
    files = tree()
    ids = all_identifiers()
    out = []
    for path in sorted(files):
        posix = path.as_posix()
        lead = posix.startswith(("firmware/core/", "tests/c/"))
        if reader(path) is None or lead != (part == "core"):
            continue
        for start, chunk in comments(path):
            for m in FUNC.finditer(chunk):
                if m.group(1) not in ids:
                    line = start + chunk.count("\n", 0, m.start())
                    out.append(f"{posix}:{line}: {m.group(1)}()")
    return out


def missing(part: str) -> list[str]:
    """FILE:LINE: NAME for each name that no file answers, in files of `part`."""
    files = tree()
    index = Index(files)
    out = []
    for path in sorted(files):
        posix = path.as_posix()
        lead = posix.startswith(("firmware/core/", "tests/c/"))
        if reader(path) is None or lead != (part == "core"):
            continue
        for line, name in names(path):
            if not index.exists(name, path.parent):
                out.append(f"{posix}:{line}: {name}")
    return out


def test_pointers_outside_the_core_exist() -> None:
    bad = missing("rest")
    assert not bad, "named files that do not exist:\n" + "\n".join(bad)


def test_pointers_in_the_core_exist() -> None:
    bad = missing("core")
    assert not bad, "named files that do not exist:\n" + "\n".join(bad)


def test_functions_named_outside_the_core_exist() -> None:
    bad = missing_functions("rest")
    assert not bad, "named functions that do not exist:\n" + "\n".join(bad)


def test_functions_named_in_the_core_exist() -> None:
    bad = missing_functions("core")
    assert not bad, "named functions that do not exist:\n" + "\n".join(bad)


SECTION = re.compile(r"([\w./-]*[\w-]+\.md)[,:]?\s+(?:section\s+)?"
                     r"[\"\u201c]([^\"\u201d\n]+)[\"\u201d]")


def headings(path: Path) -> set[str]:
    """The text of every heading of a Markdown file."""
    out = set()
    fence = False
    for raw in (ROOT / path).read_text(encoding="utf-8").splitlines():
        if raw.startswith("```"):
            fence = not fence
        elif not fence and re.match(r"#{1,6} ", raw):
            out.add(raw.lstrip("#").strip())
    return out


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as -."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def missing_sections() -> list[str]:
    """FILE:LINE: DOC "HEADING" for each section pointer that no heading answers."""
    files = tree()
    docs = {p.name: p for p in files if p.suffix == ".md"}
    out = []
    for path in sorted(files):
        if reader(path) is None:
            continue
        for start, chunk in comments(path):
            for m in SECTION.finditer(chunk):
                doc = docs.get(Path(m.group(1)).name)
                if doc is not None and m.group(2).strip() not in headings(doc):
                    line = start + chunk.count("\n", 0, m.start())
                    out.append(f"{path.as_posix()}:{line}: {m.group(1)} \"{m.group(2)}\"")
        if path.suffix == ".md" and path.parts[0] == "docs":
            known = {anchor(h) for h in headings(path)}
            for no, raw in enumerate((ROOT / path).read_text(encoding="utf-8").splitlines(), 1):
                for a in re.findall(r"\]\(#([\w-]+)\)", raw):
                    if a not in known:
                        out.append(f"{path.as_posix()}:{no}: #{a}")
    return out


def test_sections_named_exist() -> None:
    bad = missing_sections()
    assert not bad, "named sections that do not exist:\n" + "\n".join(bad)


def test_the_checker_finds_a_missing_name(tmp_path: Path) -> None:
    """The reader sees names in every comment form, and the index refuses a missing one."""
    c = "int x; /* see sr_fx.h and no_such_file.c */ // tools/nope.py\nchar *s = \"a.c\";\n"
    assert [n for _, n in c_comments(c)] == [" see sr_fx.h and no_such_file.c ", " tools/nope.py"]
    index = Index(tree())
    assert index.exists("sr_fx.h", Path("firmware/app"))
    assert index.exists("firmware/core/sr_fx.h", Path("tests"))
    assert index.exists("core/sr_fx.h", Path("docs"))
    assert not index.exists("no_such_file.c", Path("firmware/app"))
    assert not index.exists("tools/nope.py", Path("."))
    assert not index.exists("DESIGN.md", Path("firmware/core"))
    stripped = strip_c(c)
    assert "sr_fx" not in stripped and "a.c" not in stripped and "int x;" in stripped
    ids = code_identifiers((Path("firmware/core/sr_scene.h"),))
    assert "sr_scene_load" in ids and "alignment" not in ids  # (a word of its comments)
    assert [m.group(1) for m in FUNC.finditer("calls sr_scene_load() then cli.main()")] == \
        ["sr_scene_load", "main"]
    assert anchor("Planned (version 3)") == "planned-version-3"
    assert anchor("Slabs, caps and saturating quotients") == "slabs-caps-and-saturating-quotients"
    assert "Shadow cones" in headings(Path("docs/numerics.md"))
    m = SECTION.search('the argument: docs/numerics.md, "Shadow cones".')
    assert m is not None and m.groups() == ("docs/numerics.md", "Shadow cones")
    py = '"""Module doc naming host/README.md."""\n# a comment naming blob.py\nx = "nope.py"\n'
    assert sorted(n for _, n in py_comments(py)) == ["# a comment naming blob.py",
                                                    "Module doc naming host/README.md."]
