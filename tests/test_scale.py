"""Issue 20: the same picture at every scale. One scene (tests/scale_family.py:
glass, a box, a cylinder, a csg, triangles, a checker floor, two lights,
three bounces, the default bias) written in metres, millimetres,
kilometres, at micrometre size and moved 1 km from the origin (in metres and
in millimetres): each rendered by the simulator agrees with the double
reference (tests/reference) to >= 45 dB with >= 99.5 % of pixels within
8/255, and the millimetre and metre renders agree with each other to
>= 45 dB. A bias the renderer cannot honour (far below its floor) is raised
to the floor and still shows no acne: the render agrees with the
reference's at the floor's bias. Figures print with `pytest -s`; a failure
saves a diff image under build/accuracy/."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import BUILD
from reference import render
from reference.harness import TOL_8BIT, compare, diff_image, sim_image
from scale_family import SCALES, family_scene
from scanray.blob import compile_scene
from scanray.scene import load_text

pytestmark = [pytest.mark.slow, pytest.mark.accuracy]

SIZE = 200
PSNR_DB = 45.0
WITHIN = 0.995

_sim: dict[str, np.ndarray] = {}


def _scene(tmp: Path, name: str, text: str) -> Path:
    f = tmp / f"{name}.toml"
    f.write_text(text)
    return f


def _check(name: str, sim: np.ndarray, ref: np.ndarray) -> None:
    c = compare(sim, ref)
    print(f"\n  {name:16s} {c.line()}")
    if c.psnr < PSNR_DB or c.within < WITHIN:
        (BUILD / "accuracy").mkdir(parents=True, exist_ok=True)
        out = diff_image(sim, ref, BUILD / "accuracy" / f"scale_{name.replace(' ', '_')}.png")
        pytest.fail(f"{name}: {c.line()} (need >= {PSNR_DB} dB, >= {100 * WITHIN}% within "
                    f"{TOL_8BIT}/255); diff: {out}")


@pytest.mark.parametrize("name", list(SCALES))
def test_family_matches_the_reference(name: str, tmp_path: Path) -> None:
    unit, offset = SCALES[name]
    f = _scene(tmp_path, name, family_scene(unit, offset))
    sim = sim_image(f, SIZE, SIZE)
    _sim[name] = sim
    _check(name, sim, render(f, SIZE, SIZE))


def test_millimetres_and_metres_agree(tmp_path: Path) -> None:
    imgs = {}
    for name in ("m", "mm"):
        imgs[name] = _sim.get(name)
        if imgs[name] is None:
            unit, offset = SCALES[name]
            imgs[name] = sim_image(_scene(tmp_path, name, family_scene(unit, offset)), SIZE, SIZE)
    c = compare(imgs["mm"], imgs["m"])
    print(f"\n  mm vs m          {c.line()}")
    assert c.psnr >= PSNR_DB, f"mm vs m: {c.line()}"


def test_a_bias_below_the_floor_shows_no_acne(tmp_path: Path) -> None:
    text = family_scene(1.0, 0.0).replace("[render]\n", "[render]\nbias = 1e-9\n", 1)
    c = compile_scene(load_text(text, "tiny.toml"))
    assert c.warnings, "a bias of 1e-9 is below the floor: the compiler must say so"
    f = _scene(tmp_path, "tiny_bias", text)
    ref_text = text.replace("bias = 1e-9", f"bias = {c.bias!r}")
    ref = render(_scene(tmp_path, "tiny_bias_ref", ref_text), SIZE, SIZE)
    _check("bias below floor", sim_image(f, SIZE, SIZE), ref)
