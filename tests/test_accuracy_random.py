"""The Render spec on scenes nobody wrote by hand: seeded random scenes
(spheres, planes with non-unit normals, one- and double-sided triangles,
checkers, coloured lights, mirrors, 0-3 bounces, shadows on or off, scales
from centimetres to kilometres) rendered by the simulator and by the
double-precision reference (tests/reference), held to the same bar as the
example scenes: PSNR >= 40 dB and >= 99% of pixels within 8/255.

A second set of seeds (issue 7) adds rotated boxes, tilted cylinders, csg
trees of two to four leaves (every operation, nested, half-spaces, node
materials over leaf materials), glass (transparency with ior 1..2.4, on
solids and thin panes), up to four bounces and 4-sample anti-aliasing; those
are also rendered with culling off, which must give the identical image."""
from __future__ import annotations

import random
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent))
from conftest import ROOT  # noqa: E402
from reference import render as reference_render  # noqa: E402

SCANRAY = ROOT / ".venv" / "bin" / "scanray"
SIZE = 96
SEEDS = range(1000, 1024)


def _col(r: random.Random) -> list[float]:
    return [round(r.random(), 3) for _ in range(3)]


def _material(r: random.Random, scale: float) -> str:
    keys = [f"color = {_col(r)}", f"diffuse = {round(r.uniform(0, 1), 2)}",
            f"specular = {round(r.uniform(0, 1), 2)}",
            f"shininess = {r.choice([0, 1, 5, 20, 64, 200])}",
            f"reflect = {r.choice([0, 0, 0.3, 0.8, 1.0])}"]
    if r.random() < 0.3:
        keys.append(f"checker = [{_col(r)}, {_col(r)}]")
        keys.append(f"checker_size = {round(r.uniform(0.2, 2), 2) * scale}")
    return "\n".join(keys)


def _vec(r: random.Random, s: float, *ranges: tuple[float, float]) -> list[float]:
    return [round(r.uniform(lo, hi), 2) * s for lo, hi in ranges]


def random_scene(seed: int) -> str:
    r = random.Random(seed)
    s = r.choice([0.01, 1.0, 1.0, 7.3, 1000.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 3)}",
           f"shadows = {str(r.random() < 0.8).lower()}",
           f"ambient = {round(r.uniform(0, 0.3), 3)}", f"bias = {0.001 * s * r.choice([1, 10])}",
           "[camera]",
           f"position = {_vec(r, s, (-6, 6), (0.3, 5), (4, 9))}",
           f"look_at = {_vec(r, s, (-1, 1), (0, 1.5), (-1, 1))}",
           f"fov = {r.choice([30, 45, 60, 75, 90])}", "[background]"]
    out.append(f"color = {_col(r)}" if r.random() < 0.5
               else f"horizon = {_col(r)}\nzenith = {_col(r)}")
    for _ in range(r.randint(0, 3)):
        out += ["[[light]]",
                f"position = {_vec(r, s, (-6, 6), (1, 8), (-4, 8))}",
                f"color = {_col(r)}", f"intensity = {round(r.uniform(0.3, 1.5), 2)}"]
    for _ in range(r.randint(1, 6)):
        out += ["[[sphere]]",
                f"center = {_vec(r, s, (-3, 3), (0, 2.5), (-3, 3))}",
                f"radius = {round(r.uniform(0.1, 1.5), 2) * s}", _material(r, s)]
    for _ in range(r.randint(0, 2)):
        n = r.choice([[0, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 0], [0.1, 1, 0.2], [0, 2, 1]])
        out += ["[[plane]]", f"normal = {n}", f"offset = {round(r.uniform(-3, 0), 2) * s}",
                _material(r, s)]
    for _ in range(r.randint(0, 4)):
        c = [r.uniform(-3, 3), r.uniform(0, 2), r.uniform(-3, 3)]
        vs = [[round((c[k] + r.uniform(-1.5, 1.5)) * s, 3) for k in range(3)] for _ in range(3)]
        out += ["[[triangle]]", f"vertices = {vs}",
                f"double_sided = {str(r.random() < 0.6).lower()}", _material(r, s)]
    return "\n".join(out) + "\n"


SOLID_SEEDS = range(2000, 2024)


def _glass(r: random.Random) -> list[str]:
    """Transparency and ior keys, sometimes none; kr + kt <= 1 is kept by the caller."""
    if r.random() < 0.45:
        return []
    return [f"transparency = {r.choice([0.4, 0.6, 0.8, 0.9, 1.0])}",
            f"ior = {round(r.uniform(1.0, 2.4), 2)}"]


def _material2(r: random.Random, scale: float, glass: bool = True) -> str:
    keys = _material(r, scale).split("\n")
    extra = _glass(r) if glass else []
    if extra:
        kt = float(extra[0].split("= ")[1])
        keys = [k for k in keys if not k.startswith("reflect")]
        keys.append(f"reflect = {r.choice([0.0, round(min(0.1, 1 - kt), 2)])}")
        keys += extra
    return "\n".join(keys)


def _leaf(r: random.Random, s: float, c: list[float], name: str) -> list[str]:
    """One csg operand near the tree's centre c (unit coordinates, scaled by s)."""
    kind = r.choice(["sphere", "sphere", "box", "box", "cylinder", "plane"])
    at = [round(c[k] + r.uniform(-0.5, 0.5), 2) for k in range(3)]
    own = [_material2(r, s)] if r.random() < 0.6 else []
    if kind == "sphere":
        body = [f"center = {[v * s for v in at]}", f"radius = {round(r.uniform(0.4, 1.1), 2) * s}"]
    elif kind == "box":
        body = [f"center = {[v * s for v in at]}",
                f"size = {[round(r.uniform(0.4, 1.6), 2) * s for _ in range(3)]}",
                f"rotate = {[r.choice([0, 0, r.randint(-90, 90)]) for _ in range(3)]}"]
    elif kind == "cylinder":
        a = [round(at[k] + r.uniform(-0.8, 0.8), 2) * s for k in range(3)]
        b = [round(at[k] + r.uniform(-0.8, 0.8), 2) * s for k in range(3)]
        if a == b:
            b[1] += 0.5 * s
        body = [f"from = {a}", f"to = {b}", f"radius = {round(r.uniform(0.15, 0.6), 2) * s}"]
    else:
        n = r.choice([[0, 1, 0], [0, -1, 0], [1, 0, 0], [0.3, 1, -0.2], [0, 0.5, 1]])
        body = [f"normal = {n}", f"point = {[v * s for v in at]}"]
    return [f"[[{kind}]]", f'name = "{name}"', *body, *own]


def _tree(r: random.Random, s: float, j: int) -> list[str]:
    """A csg tree of 2-4 leaves: a op b, or (a op b) op c, or (a op b) op (c op d)."""
    c = [r.uniform(-2.5, 2.5), r.uniform(0.5, 2.0), r.uniform(-2.5, 2.0)]
    nleaves = r.choice([2, 2, 3, 4])
    out: list[str] = []
    names = [f"t{j}l{k}" for k in range(nleaves)]
    for nm in names:
        out += _leaf(r, s, c, nm)
    ops = ["union", "intersection", "difference"]
    mat = [_material2(r, s)] if r.random() < 0.5 else []
    if nleaves == 2:
        out += ["[[csg]]", f'op = "{r.choice(ops)}"', f'a = "{names[0]}"', f'b = "{names[1]}"',
                *mat]
        return out
    out += ["[[csg]]", f'name = "t{j}n0"', f'op = "{r.choice(ops)}"', f'a = "{names[0]}"',
            f'b = "{names[1]}"']
    if r.random() < 0.3:
        out.append(_material2(r, s))  # an inner node's material (the outer one may win)
    last = names[2]
    if nleaves == 4:
        out += ["[[csg]]", f'name = "t{j}n1"', f'op = "{r.choice(ops)}"', f'a = "{names[2]}"',
                f'b = "{names[3]}"']
        last = f"t{j}n1"
    first, second = (f"t{j}n0", last) if r.random() < 0.5 else (last, f"t{j}n0")
    out += ["[[csg]]", f'op = "{r.choice(ops)}"', f'a = "{first}"', f'b = "{second}"', *mat]
    return out


def random_solid_scene(seed: int) -> str:
    r = random.Random(seed)
    s = r.choice([0.01, 1.0, 1.0, 7.3, 1000.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 4)}",
           f"shadows = {str(r.random() < 0.8).lower()}",
           f"ambient = {round(r.uniform(0, 0.3), 3)}", f"bias = {0.001 * s * r.choice([1, 10])}",
           f"samples = {r.choice([1, 1, 1, 4])}",
           "[camera]",
           f"position = {_vec(r, s, (-6, 6), (0.5, 5), (5, 9))}",
           f"look_at = {_vec(r, s, (-1, 1), (0, 1.5), (-1, 1))}",
           f"fov = {r.choice([40, 50, 60, 75])}", "[background]"]
    out.append(f"color = {_col(r)}" if r.random() < 0.3
               else f"horizon = {_col(r)}\nzenith = {_col(r)}")
    for _ in range(r.randint(1, 3)):
        out += ["[[light]]",
                f"position = {_vec(r, s, (-6, 6), (2, 8), (-4, 8))}",
                f"color = {_col(r)}", f"intensity = {round(r.uniform(0.4, 1.3), 2)}"]
    if r.random() < 0.8:
        out += ["[[plane]]", f"normal = {r.choice([[0, 1, 0], [0.05, 1, 0.1]])}",
                f"offset = {round(r.uniform(-1, 0), 2) * s}", _material2(r, s, glass=False)]
    for _ in range(r.randint(0, 2)):
        out += ["[[sphere]]", f"center = {_vec(r, s, (-3, 3), (0, 2.5), (-3, 3))}",
                f"radius = {round(r.uniform(0.2, 1.2), 2) * s}", _material2(r, s)]
    for _ in range(r.randint(0, 2)):
        out += ["[[box]]", f"center = {_vec(r, s, (-3, 3), (0, 2), (-3, 3))}",
                f"size = {[round(r.uniform(0.2, 1.8), 2) * s for _ in range(3)]}",
                f"rotate = {[r.randint(-180, 180) for _ in range(3)]}", _material2(r, s)]
    for _ in range(r.randint(0, 2)):
        a = _vec(r, s, (-3, 3), (0, 2.5), (-3, 3))
        b = [v + round(r.uniform(-1.5, 1.5), 2) * s for v in a]
        b[1] += 0.3 * s
        out += ["[[cylinder]]", f"from = {a}", f"to = {b}",
                f"radius = {round(r.uniform(0.1, 0.7), 2) * s}", _material2(r, s)]
    for j in range(r.randint(1, 2)):
        out += _tree(r, s, j)
    if r.random() < 0.4:
        c = [r.uniform(-2, 2), r.uniform(0, 1.5), r.uniform(-1, 2)]
        vs = [[round((c[k] + r.uniform(-1.2, 1.2)) * s, 3) for k in range(3)] for _ in range(3)]
        out += ["[[triangle]]", f"vertices = {vs}",
                f"double_sided = {str(r.random() < 0.7).lower()}", _material2(r, s)]
    return "\n".join(out) + "\n"


def _render(sim: Path, scene: Path, tmp: Path, *extra: str) -> np.ndarray:
    blob, png = tmp / f"{scene.stem}.srb", tmp / f"{scene.stem}{len(extra)}.png"
    if not blob.exists():
        r = subprocess.run([str(SCANRAY), "compile", str(scene), "-o", str(blob)],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{scene.name}: scanray compile: {r.stderr.strip()}"
    r = subprocess.run([str(sim), str(blob), "-o", str(png), "--width", str(SIZE), "--height",
                        str(SIZE), *extra], capture_output=True, text=True)
    assert r.returncode == 0, f"{scene.name}: scanray-sim {' '.join(extra)}: {r.stderr.strip()}"
    return np.asarray(Image.open(png).convert("RGB"))


def _check(seed: int, got: np.ndarray, scene: Path) -> None:
    want = reference_render(scene, SIZE, SIZE).astype(np.float64)
    d = np.abs(got.astype(np.float64) - want)
    mse = float((d ** 2).mean())
    psnr = 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)
    within = float((d.max(axis=2) <= 8).mean()) * 100
    print(f"seed {seed}: PSNR {psnr:.2f} dB, {within:.2f}% within 8/255")
    assert psnr >= 40 and within >= 99, (seed, psnr, within, str(scene))


@pytest.mark.parametrize("seed", SEEDS)
def test_random_scene_matches_reference(tmp_path: Path, sim: Path, seed: int) -> None:
    scene = tmp_path / f"random{seed}.toml"
    scene.write_text(random_scene(seed))
    _check(seed, _render(sim, scene, tmp_path), scene)


@pytest.mark.parametrize("seed", SOLID_SEEDS)
def test_random_solid_glass_csg_scene_matches_reference(tmp_path: Path, sim: Path,
                                                        seed: int) -> None:
    scene = tmp_path / f"solid{seed}.toml"
    scene.write_text(random_solid_scene(seed))
    got = _render(sim, scene, tmp_path)
    _check(seed, got, scene)
    full = _render(sim, scene, tmp_path, "--no-cull")
    diff = np.any(got != full, axis=2)
    assert not diff.any(), (f"seed {seed}: {diff.sum()} pixels differ with --no-cull, e.g. "
                            f"(x, y) = {tuple(np.argwhere(diff)[0][::-1])}")


def test_random_solid_scenes_cover_the_new_kinds() -> None:
    """The generator really makes what the docstring promises (seen by the reference)."""
    from reference import load_scene
    from reference.scene import CsgNode, Leaf

    def walk(n: object) -> list:
        return [n] if isinstance(n, Leaf) else [n, *walk(n.a), *walk(n.b)]

    seen: dict[str, int] = {}
    for seed in SOLID_SEEDS:
        sc = load_scene(tomllib.loads(random_solid_scene(seed)))
        nodes = [x for t in sc.csgs for x in walk(t)]
        mats = ([m for *_, m in sc.spheres + sc.triangles] + [b.material for b in sc.boxes]
                + [c.material for c in sc.cylinders] + [x.material for x in nodes
                                                        if isinstance(x, Leaf)])
        for key, ok in (
            ("box", bool(sc.boxes)), ("cylinder", bool(sc.cylinders)),
            ("glass", any(m.transparency > 0 and m.ior > 1.05 for m in mats)),
            ("half-space", any(isinstance(x, Leaf) and x.kind == "plane" for x in nodes)),
            ("nested", any(isinstance(t.a, CsgNode) or isinstance(t.b, CsgNode)
                           for t in sc.csgs)),
            ("node material", any(isinstance(x, CsgNode) and x.material is not None
                                  for x in nodes)),
            ("samples", sc.samples > 1), ("4 bounces", sc.max_bounces == 4),
        ):
            seen[key] = seen.get(key, 0) + ok
        for op in ("union", "intersection", "difference"):
            seen[op] = seen.get(op, 0) + any(isinstance(x, CsgNode) and x.op == op
                                             for x in nodes)
    missing = [k for k, v in seen.items() if v < 2]
    assert not missing, f"the random solid scenes rarely (< 2 of 24) have: {missing}"
