"""Units do not matter: a scene with every length times a power of two
gives the same blob but for scale_log2; times any other factor, the same
records within rounding; and the repository's millimetre and metre twins
agree."""
from __future__ import annotations

import json
from typing import Any

import pytest

from blob_parse import FULL, Q30, Blob, compile_text, parse
from helpers import SCENES_DIR
from scanray.blob import compile_scene
from scanray.scene import load_scene


def scale_scene(text: str, factor: float) -> str:
    """Multiply every length in a scene of FULL's shape by factor."""
    import tomllib

    d = tomllib.loads(text)

    def sv(v: list[float]) -> list[float]:
        return [x * factor for x in v]

    d["render"]["bias"] *= factor
    d["camera"]["position"] = sv(d["camera"]["position"])
    d["camera"]["look_at"] = sv(d["camera"]["look_at"])
    for light in d.get("light", []):
        light["position"] = sv(light["position"])
    for m in d.get("material", []):
        if "checker_size" in m:
            m["checker_size"] *= factor
    for s in d.get("sphere", []):
        s["center"] = sv(s["center"])
        s["radius"] *= factor
    for p in d.get("plane", []):
        if "offset" in p:
            p["offset"] *= factor
        if "point" in p:
            p["point"] = sv(p["point"])
    for t in d.get("triangle", []):
        t["vertices"] = [sv(v) for v in t["vertices"]]
    return json.dumps(d)


def strip_scale(blob: bytes) -> bytes:
    """The blob with scale_log2 and the CRC zeroed (RENDER is the first section)."""
    b = bytearray(blob)
    assert b[16] == 1
    b[12:16] = b"\0\0\0\0"
    b[16 + 8 + 6] = 0
    return bytes(b)


@pytest.mark.parametrize("factor,shift", [(1024, -10), (1 / 8, 3), (2.0 ** 40, -40)])
def test_power_of_two_units_same_blob(factor: float, shift: int) -> None:
    a = compile_text(FULL)
    b = compile_text(scale_scene(FULL, factor), "json")
    pa, pb = parse(a), parse(b)
    assert pb.sections["render"][0]["scale_log2"] == pa.sections["render"][0]["scale_log2"] + shift
    assert strip_scale(a) == strip_scale(b)


def assert_nearly_same(a: Blob, b: Blob, factor: float) -> None:
    """b is a's scene with lengths x factor: same image up to precision."""
    sa, sb = a.sections["render"][0]["scale_log2"], b.sections["render"][0]["scale_log2"]
    # scene-space length in b relative to a
    rel = factor * 2.0 ** (sb - sa)
    assert 0.5 < rel <= 2
    assert sorted(a.sections) == sorted(b.sections)
    length_keys = {"position", "look_at", "center", "radius", "k", "v", "e", "bcenter",
                   "bradius", "bias"}

    def flat(x: Any) -> list[int]:
        if isinstance(x, (list, tuple)):
            return [y for e in x for y in flat(e)]
        return [x]

    # where the compiler moved a scene (ORIGIN), positions are compared where the
    # user put them: each blob's own translation added back
    points = {"position", "look_at", "center", "v", "bcenter", "a"}

    def absolute(blob: Blob, name: str, rec: dict[str, Any], key: str) -> list[float]:
        v = flat(rec[key])
        o = blob.origin
        if key in points and name != "material":
            return [x + o[i % 3] for i, x in enumerate(v)]
        if key == "k":
            return [v[0] + sum(rec["n"][i] * o[i] for i in range(3)) / Q30]
        return [float(x) for x in v]

    for name in a.sections:
        assert len(a.sections[name]) == len(b.sections[name]), name
        for ra, rb in zip(a.sections[name], b.sections[name], strict=True):
            for key in ra:
                if key == "scale_log2":
                    continue
                va, vb = absolute(a, name, ra, key), absolute(b, name, rb, key)
                if key == "checker_inv":
                    va = [x / rel for x in va]
                elif key in length_keys:
                    va = [x * rel for x in va]
                # Triangle n, k and e come from the quantised vertices: their error is
                # the vertices' 1/2 LSB over the triangle's size (~2^-14 relative here).
                if name == "triangle" and key == "n":
                    tol = Q30 * 2.0 ** -14
                elif name == "triangle" and key in ("e", "k"):
                    tol = 4 + 2.0 ** -13 * max(abs(x) for x in vb)
                else:
                    tol = 4 if key == "bradius" else 1.5
                for x, y in zip(va, vb, strict=True):
                    assert abs(x - y) <= tol + 1e-6 * abs(y), (name, key, x, y)


@pytest.mark.parametrize("factor", [1000.0, 0.001, 3.0])
def test_other_units_nearly_same(factor: float) -> None:
    a = parse(compile_text(FULL))
    b = parse(compile_text(scale_scene(FULL, factor), "json"))
    assert_nearly_same(a, b, factor)


def test_repo_units_scenes_nearly_same() -> None:
    mm, m = SCENES_DIR / "units_mm.toml", SCENES_DIR / "units_m.toml"
    a = parse(compile_scene(load_scene(m)).blob)
    b = parse(compile_scene(load_scene(mm)).blob)
    assert_nearly_same(a, b, 1000.0)
