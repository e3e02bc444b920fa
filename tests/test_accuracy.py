"""Accuracy: the fixed-point simulator against the double-precision reference.

Issue 2, "What must hold", and issue 7, Part 5: every scene in scenes/
(glob: new scenes join by existing) rendered at 240×240 by the simulator
agrees with tests/reference (an independent numpy implementation of
docs/render-spec.md) to PSNR ≥ 40 dB on RGB888 with ≥ 99% of pixels within
8/255 on every channel; culling on and off give identical images; a scene in
millimetres and the same scene in metres give the same picture up to
precision. Dithered RGB565 (`scanray render --format rgb565` of a scene with
dither = true, or with --dither) is the spec's ordered dither of the
simulator's own RGB888, exactly, and within one 5/6-bit step of the
reference's dithered RGB565 on ≥ 99% of pixels; `--samples N` matches the
reference's N-sample picture. Figures are printed (see them with `pytest -s`); on a failure a
side-by-side diff image is saved under build/accuracy/.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from blob_parse import parse
from helpers import BUILD, SCANRAY, SCENES_DIR, read_png, require_file
from reference import load_scene, render
from reference.explain import classify, describe
from reference.harness import (
    PSNR_MIN_DB,
    TOL_8BIT,
    WITHIN_MIN,
    compare,
    compare565,
    compile_scene,
    diff_image,
    run_sim,
    scanray_render,
)
from reference.render import primary_rays

pytestmark = [pytest.mark.slow, pytest.mark.accuracy]

SIZE = 240
SCENE_FILES = sorted(SCENES_DIR.glob("*.toml"))
IDS = [p.stem for p in SCENE_FILES]

_ref_cache: dict[str, np.ndarray] = {}
_sim_cache: dict[tuple[str, tuple[str, ...]], np.ndarray] = {}


@pytest.fixture(scope="session")
def scanray() -> Path:
    return require_file(SCANRAY, "run `make venv` first")


@pytest.fixture(scope="session")
def blobs(tmp_path_factory: pytest.TempPathFactory, scanray: Path) -> Path:
    return tmp_path_factory.mktemp("blobs")


def reference_image(scene: Path) -> np.ndarray:
    if scene.stem not in _ref_cache:
        _ref_cache[scene.stem] = render(scene, SIZE, SIZE)
    return _ref_cache[scene.stem]


def simulator_image(scene: Path, sim: Path, scanray: Path, work: Path,
                    *extra: str) -> np.ndarray:
    key = (scene.stem, extra)
    if key not in _sim_cache:
        blob = work / f"{scene.stem}.srb"
        if not blob.exists():
            compile_scene(scene, blob, scanray)
        tag = "_".join(e.strip("-") for e in extra) or "default"
        img = run_sim(blob, work / f"{scene.stem}_{tag}.png", SIZE, SIZE, *extra, sim=sim)
        assert img.shape == (SIZE, SIZE, 3), f"{scene.name}: simulator wrote {img.shape}"
        _sim_cache[key] = img
    return _sim_cache[key]


def save_diff(name: str, a: np.ndarray, b: np.ndarray) -> Path:
    out = BUILD / "accuracy"
    out.mkdir(parents=True, exist_ok=True)
    return diff_image(a, b, out / f"diff_{name}.png")


def test_scene_set_covers_the_features() -> None:
    """Part 6: the example scenes exist and show what they are meant to show."""
    names = set(IDS)
    for need in ("demo", "classic", "mirrors", "lights", "triangles", "raycast", "units_mm"):
        assert need in names, f"scenes/{need}.toml is missing"
    sc = {p.stem: load_scene(p) for p in SCENE_FILES}
    c = sc["classic"]
    assert (len(c.spheres), len(c.planes), len(c.triangles), len(c.lights)) == (3, 1, 0, 1)
    assert c.max_bounces == 1 and c.shadows
    r = sc["raycast"]
    assert r.max_bounces == 0 and not r.shadows
    assert sc["mirrors"].max_bounces >= 3
    assert sum(m.reflect > 0 for *_, m in sc["mirrors"].spheres + sc["mirrors"].planes) >= 3
    assert any(not ds for _, ds, _ in sc["triangles"].triangles)
    assert any(ds for _, ds, _ in sc["triangles"].triangles)
    assert len({tuple(lt.color) for lt in sc["lights"].lights}) >= 3
    assert any(not np.array_equal(s.horizon, s.zenith) for s in sc.values())
    assert any(m.checker for s in sc.values() for *_, m in s.planes)


def _nodes(node: object) -> list:
    """Every csg node and leaf of a tree, root first."""
    from reference.scene import Leaf

    if isinstance(node, Leaf):
        return [node]
    return [node, *_nodes(node.a), *_nodes(node.b)]


def test_new_scenes_show_their_features() -> None:
    """Issue 7, Part 6: glass, csg, solids and aa exist and show what they are for."""
    from reference.scene import CsgNode, Leaf

    for need in ("glass", "csg", "solids", "aa"):
        assert need in IDS, f"scenes/{need}.toml is missing"
    glass = load_scene(SCENES_DIR / "glass.toml")
    assert any(m.transparency > 0 and m.ior > 1 for *_, m in glass.spheres), "a glass ball"
    assert any(m.transparency > 0 for *_, m in glass.triangles), "a thin glass pane"
    lens = [t for t in glass.csgs if t.op == "intersection"
            and all(isinstance(x, Leaf) and x.kind == "sphere" for x in (t.a, t.b))]
    assert lens and lens[0].material is not None and lens[0].material.transparency > 0
    assert any(m.checker for *_, m in glass.planes) and glass.max_bounces <= 4
    csg = load_scene(SCENES_DIR / "csg.toml")
    nodes = [n for t in csg.csgs for n in _nodes(t)]
    ops = {n.op for n in nodes if isinstance(n, CsgNode)}
    assert ops == {"union", "intersection", "difference"}
    assert any(isinstance(t.a, CsgNode) or isinstance(t.b, CsgNode) for t in csg.csgs), "nested"
    assert any(isinstance(n, Leaf) and n.kind == "plane" for n in nodes), "a half-space"
    solids = load_scene(SCENES_DIR / "solids.toml")
    assert sum(np.count_nonzero(b.axes - np.diag(np.diag(b.axes))) > 0 for b in solids.boxes) >= 2
    tilted = [c for c in solids.cylinders
              if np.count_nonzero(np.abs(c.b - c.a) > 1e-9) > 1]
    assert len(tilted) >= 1 and len(solids.cylinders) >= 2
    aa = load_scene(SCENES_DIR / "aa.toml")
    assert aa.samples in (4, 9) and aa.dither
    assert not np.array_equal(aa.horizon, aa.zenith), "a gradient sky"
    for s in (glass, csg, solids, aa):
        assert s.max_bounces <= 4


@pytest.mark.parametrize("scene", SCENE_FILES, ids=IDS)
def test_simulator_matches_reference(scene: Path, sim: Path, scanray: Path, blobs: Path) -> None:
    got = simulator_image(scene, sim, scanray, blobs)
    want = reference_image(scene)
    c = compare(got, want)
    print(f"\naccuracy {scene.stem:10s} {c.line()}")
    if not c.ok:
        path = save_diff(scene.stem, got, want)
        pytest.fail(
            f"{scene.name}: {c.line()} (need PSNR ≥ {PSNR_MIN_DB} dB and ≥ "
            f"{100 * WITHIN_MIN:.0f}% of pixels within {TOL_8BIT}/255); "
            f"sim | reference | diff: {path}; where: "
            f"{describe(classify(load_scene(scene), got, want))}"
        )


@pytest.mark.parametrize("scene", SCENE_FILES, ids=IDS)
def test_culling_does_not_change_the_image(scene: Path, sim: Path, scanray: Path,
                                           blobs: Path) -> None:
    culled = simulator_image(scene, sim, scanray, blobs)
    full = simulator_image(scene, sim, scanray, blobs, "--no-cull")
    if not np.array_equal(culled, full):
        diff = np.any(culled != full, axis=2)
        ys, xs = np.nonzero(diff)
        path = save_diff(f"{scene.stem}_cull", culled, full)
        pytest.fail(f"{scene.name}: {diff.sum()} pixels differ with --no-cull, e.g. "
                    f"(x={xs[0]}, y={ys[0]}); culled | no-cull | diff: {path}")


@pytest.mark.parametrize("width,height", [(320, 200), (160, 128), (240, 320)])
def test_non_square_frames_match_too(width: int, height: int, sim: Path, scanray: Path,
                                     blobs: Path) -> None:
    """The camera's aspect term (W/H) and pixel centres, off the square default."""
    scene = SCENES_DIR / "classic.toml"
    got = _classic_at(width, height, sim, scanray, blobs)
    want = render(scene, width, height)
    assert got.shape == want.shape == (height, width, 3)
    c = compare(got, want)
    print(f"\naccuracy classic {width}x{height} {c.line()}")
    if not c.ok:
        path = save_diff(f"classic_{width}x{height}", got, want)
        pytest.fail(f"classic at {width}x{height}: {c.line()}; sim | reference | diff: {path}")


def _classic_at(width: int, height: int, sim: Path, scanray: Path, blobs: Path) -> np.ndarray:
    blob = blobs / "classic_aspect.srb"
    if not blob.exists():
        compile_scene(SCENES_DIR / "classic.toml", blob, scanray)
    return run_sim(blob, blobs / f"classic_{width}x{height}.png", width, height, sim=sim)


def test_128x160_misses_only_the_row_past_the_cores_range(sim: Path, scanray: Path,
                                                          blobs: Path) -> None:
    """A known precision limit, held to exactly what it is: at 128x160
    classic's first floor row below the horizon looks down by only ~1e-4, so
    its floor hit lies far past the core's range (t >= 4096 scene units; the
    core places such a hit at t = 24000: docs/render-spec.md, "Far plane
    hits") and its checker phase is not the spec's (aliased at that
    distance anyway). That row alone misses the bar (it costs ~15 dB of PSNR); the
    rest of the frame meets it. Should the core's range grow, the last
    assert fails: then add 128x160 to the frames above."""
    width, height = 128, 160
    scene = SCENES_DIR / "classic.toml"
    got = _classic_at(width, height, sim, scanray, blobs)
    want = render(scene, width, height)
    sc = load_scene(scene)
    _, d = primary_rays(sc, width, height)
    dy = d[:, 1].reshape(height, width)[:, width // 2]
    row = int(np.argmax(np.where(dy < 0, dy, -np.inf)))  # the first row below the horizon
    scale = 2.0 ** parse((blobs / "classic_aspect.srb").read_bytes()).sections["render"][0][
        "scale_log2"]
    assert sc.cam_pos[1] / -dy[row] * scale > 4096, "the row's floor hit is within range"
    bad = np.abs(got.astype(int) - want.astype(int)).max(axis=2) > TOL_8BIT
    wide = [int(y) for y in np.nonzero(bad.sum(axis=1) > width // 10)[0]]
    assert wide == [row], f"rows with many bad pixels: {wide}, want only row {row}"
    rest = compare(np.delete(got, row, axis=0), np.delete(want, row, axis=0))
    print(f"\naccuracy classic {width}x{height} without row {row}: {rest.line()}")
    assert rest.ok, f"classic at {width}x{height} without row {row}: {rest.line()}"
    assert not compare(got, want).ok, "the whole frame meets the bar now: fold 128x160 back in"


def test_units_do_not_change_the_picture(sim: Path, scanray: Path, blobs: Path) -> None:
    mm, m = SCENES_DIR / "units_mm.toml", SCENES_DIR / "units_m.toml"
    require_file(m, "the metre twin of units_mm.toml")
    # The pair really is one scene: the reference (units-agnostic by construction)
    # must see the same picture, and every length must differ by the factor 1000.
    a, b = load_scene(mm), load_scene(m)
    assert a.cam_pos == pytest.approx(1000 * b.cam_pos)
    assert [r for _, r, _ in a.spheres] == pytest.approx([1000 * r for _, r, _ in b.spheres])
    assert a.bias == pytest.approx(1000 * b.bias)
    assert np.array_equal(reference_image(mm), reference_image(m))
    img_mm = simulator_image(mm, sim, scanray, blobs)
    img_m = simulator_image(m, sim, scanray, blobs)
    c = compare(img_mm, img_m)
    print(f"\nunits mm vs m {c.line()}")
    if not c.ok:
        path = save_diff("units_mm_vs_m", img_mm, img_m)
        pytest.fail(f"units_mm vs units_m: {c.line()}; mm | m | diff: {path}")


@pytest.mark.parametrize("name", ["demo", "lights"])
def test_rgb565_output_follows_the_spec_formula(name: str, sim: Path, scanray: Path,
                                                blobs: Path) -> None:
    """--format rgb565 is the RGB888 image put through r5 = (r8·31 + 127)/255 etc.

    The PNG holds each 565 pixel expanded back to 8 bits; the spec's formula maps
    any round-to-nearest expansion back to the same 5/6-bit value, so comparing
    rgb565() of both images checks the core's conversion without depending on
    the expansion the simulator chose.
    """
    from reference import rgb565

    scene = SCENES_DIR / f"{name}.toml"
    full = simulator_image(scene, sim, scanray, blobs)
    panel = simulator_image(scene, sim, scanray, blobs, "--format", "rgb565")
    want, got = rgb565(full), rgb565(panel)
    bad = np.any(want != got, axis=2)
    assert not bad.any(), (f"{name}: {bad.sum()} pixels' RGB565 differ from the spec formula, "
                           f"e.g. at {tuple(np.argwhere(bad)[0][::-1])}")


def test_dithered_rgb565_follows_the_spec(sim: Path, scanray: Path, blobs: Path) -> None:
    """aa.toml has dither = true: `scanray render --format rgb565` is ordered-dithered.

    Exactly: dither is a function of the 8-bit pixel and its position, so the
    simulator's dithered RGB565 must be rgb565_dither() of its own RGB888 image, bit
    for bit. Against the reference's own dithered RGB565 (which also carries the
    renderers' precision difference), >= 99% of pixels within one 5/6-bit step on
    every channel.
    """
    from reference import render_rgb565, rgb565, rgb565_dither

    scene = SCENES_DIR / "aa.toml"
    full = scanray_render(scene, blobs / "aa_888.png", SIZE, SIZE, scanray=scanray)
    panel = rgb565(scanray_render(scene, blobs / "aa_565.png", SIZE, SIZE, "--format",
                                  "rgb565", scanray=scanray))
    want_exact = rgb565_dither(full)
    bad = np.any(panel != want_exact, axis=2)
    assert not bad.any(), (f"aa: {bad.sum()} pixels' RGB565 differ from the ordered dither of "
                           f"the RGB888 image, e.g. at (x, y) = {tuple(np.argwhere(bad)[0][::-1])}")
    assert np.any(want_exact != rgb565(full)), "the dither changed nothing: no test"
    c = compare565(panel, render_rgb565(scene, SIZE, SIZE))
    print(f"\naccuracy aa dithered {c.line()}")
    assert c.ok, f"aa dithered RGB565 vs the reference's: {c.line()} (need >= 99% within 1 step)"


def test_dither_option_overrides_the_scene(sim: Path, scanray: Path, blobs: Path) -> None:
    """--dither dithers a scene that does not ask for it (Part 7); RGB888 never dithers."""
    from reference import rgb565, rgb565_dither

    scene = SCENES_DIR / "sky.toml"
    full = scanray_render(scene, blobs / "sky_888.png", SIZE, SIZE, scanray=scanray)
    plain = rgb565(scanray_render(scene, blobs / "sky_565.png", SIZE, SIZE, "--format", "rgb565",
                                  scanray=scanray))
    dith = rgb565(scanray_render(scene, blobs / "sky_565d.png", SIZE, SIZE, "--format", "rgb565",
                                 "--dither", scanray=scanray))
    dith888 = scanray_render(scene, blobs / "sky_888d.png", SIZE, SIZE, "--dither",
                             scanray=scanray)
    assert np.array_equal(plain, rgb565(full)), "without dither: the plain rounding"
    assert np.array_equal(dith, rgb565_dither(full)), "--dither: the ordered dither of RGB888"
    assert np.array_equal(dith888, full), "RGB888 output is never dithered"


@pytest.mark.parametrize("samples", [4, 9])
def test_samples_option_matches_the_reference(samples: int, sim: Path, scanray: Path,
                                              blobs: Path) -> None:
    """--samples N on classic.toml (which has samples = 1) against the reference at N."""
    scene = SCENES_DIR / "classic.toml"
    got = scanray_render(scene, blobs / f"classic_s{samples}.png", SIZE, SIZE, "--samples",
                         str(samples), scanray=scanray)
    want = render(scene, SIZE, SIZE, samples=samples)
    c = compare(got, want)
    print(f"\naccuracy classic samples={samples} {c.line()}")
    if not c.ok:
        path = save_diff(f"classic_s{samples}", got, want)
        pytest.fail(f"classic --samples {samples}: {c.line()}; sim | reference | diff: {path}")
    one = simulator_image(scene, sim, scanray, blobs)
    assert not np.array_equal(got, one), "--samples changed nothing"


def test_builtin_scene_is_demo_toml(sim: Path, scanray: Path, blobs: Path,
                                    tmp_path: Path) -> None:
    """`scanray-sim --demo` shows scenes/demo.toml (compiled in at build time)."""
    out = tmp_path / "builtin.png"
    r = subprocess.run([str(sim), "--demo", "-o", str(out), "--width", str(SIZE),
                        "--height", str(SIZE)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    builtin = read_png(out)
    from_file = simulator_image(SCENES_DIR / "demo.toml", sim, scanray, blobs)
    assert np.array_equal(builtin, from_file), "--demo differs from scenes/demo.toml: rebuild?"


# ---- adaptive sampling (issue 23) ----------------------------------------

#: the scenes whose Cortex-M3 cost adaptive sampling must at least halve
#: (make bench-boards measures that); here their ray counts, a proxy
ADAPTIVE_FAST = ("classic", "demo", "lights", "sky", "mesh")


def _sim_rays(scene: Path, sim: Path, scanray: Path, work: Path, *extra: str) -> int:
    blob = work / f"{scene.stem}.srb"
    if not blob.exists():
        compile_scene(scene, blob, scanray)
    r = subprocess.run([str(sim), str(blob), "-o", str(work / f"{scene.stem}_rays.png"),
                        "--width", str(SIZE), "--height", str(SIZE), "--stats", *extra],
                       capture_output=True, text=True, timeout=300, check=True)
    return int(next(ln.split()[1] for ln in r.stderr.splitlines() if ln.startswith("rays:")))


@pytest.mark.parametrize("scene", SCENE_FILES, ids=IDS)
def test_adaptive_sampling_matches_reference(scene: Path, sim: Path, scanray: Path,
                                             blobs: Path) -> None:
    """With --adaptive (render.adaptive) every scene still meets the bar
    against the reference, which traces every pixel; the samples on the
    4-pixel grid are the full render's own pixels."""
    got = simulator_image(scene, sim, scanray, blobs, "--adaptive")
    full = simulator_image(scene, sim, scanray, blobs)
    c = compare(got, reference_image(scene))
    print(f"\nadaptive {scene.stem:10s} {c.line()}")
    if not c.ok:
        path = save_diff(f"{scene.stem}_adaptive", got, reference_image(scene))
        pytest.fail(f"{scene.name} --adaptive: {c.line()}; sim | reference | diff: {path}")
    assert np.array_equal(got[::4, ::4], full[::4, ::4]), \
        f"{scene.name}: a sample on the 4-pixel grid differs from the full render"
    assert not np.array_equal(got, full), f"{scene.name}: --adaptive changed nothing"


@pytest.mark.parametrize("scene", SCENE_FILES, ids=IDS)
def test_adaptive_sampling_casts_fewer_rays(scene: Path, sim: Path, scanray: Path,
                                            blobs: Path) -> None:
    full = _sim_rays(scene, sim, scanray, blobs, "--no-adaptive")
    adaptive = _sim_rays(scene, sim, scanray, blobs, "--adaptive")
    ratio = adaptive / full
    print(f"\nadaptive {scene.stem:10s} rays {adaptive} of {full} = {ratio:.3f}")
    assert ratio < 0.8, f"{scene.name}: adaptive cast {adaptive} rays of the full {full}"
    if scene.stem in ADAPTIVE_FAST:
        assert ratio <= 0.5, f"{scene.name}: adaptive cast {ratio:.3f} of the full render's rays"


def test_adaptive_sampling_composes_with_samples(sim: Path, scanray: Path, blobs: Path) -> None:
    """A traced pixel takes its n x n samples: --samples 4 --adaptive against
    the reference's 4-sample picture."""
    scene = SCENES_DIR / "classic.toml"
    got = simulator_image(scene, sim, scanray, blobs, "--adaptive", "--samples", "4")
    want = render(scene, SIZE, SIZE, samples=4)
    c = compare(got, want)
    print(f"\nadaptive classic samples 4 {c.line()}")
    assert c.ok, f"classic --adaptive --samples 4: {c.line()}"
    assert not np.array_equal(got, simulator_image(scene, sim, scanray, blobs, "--adaptive")), \
        "--samples 4 changed nothing under --adaptive"
