"""One scene written at many scales, for tests/test_scale.py.

A table-top scene about 6 m across: a glass ball, a rotated mirror-ish box,
a cylinder, a csg (a ball with a box bitten out of it), two triangles, a
checker floor, two lights and three bounces, with the default bias (no
render.bias). `family_scene(unit, offset)` writes it with every length
multiplied by `unit` (1000: the scene in millimetres; 1e-3: in kilometres;
1e-6: a scene a few micrometres across) and every position moved by
`offset` (in the scene's own units) along x and z. Directions, colours and
ior do not change.
"""
from __future__ import annotations

#: name -> (unit, offset): the same picture at every one of these
SCALES: dict[str, tuple[float, float]] = {
    "m": (1.0, 0.0),
    "mm": (1e3, 0.0),
    "km": (1e-3, 0.0),
    "um_scale": (1e-6, 0.0),
    "offset_1km": (1.0, 1000.0),
    "offset_1km_mm": (1e3, 1e6),
}


def family_scene(unit: float, offset: float) -> str:
    """The scene's TOML text at length unit `unit`, moved by `offset`."""

    def p(x: float, y: float, z: float) -> str:
        return f"[{x * unit + offset!r}, {y * unit!r}, {z * unit + offset!r}]"

    def s(v: float) -> str:
        return repr(v * unit)

    return f"""# tests/scale_family.py: unit {unit!r}, offset {offset!r}
[render]
max_bounces = 3
shadows = true
ambient = 0.08

[camera]
position = {p(0.0, 1.7, 5.2)}
look_at = {p(0.0, 0.6, 0.0)}
fov = 50

[background]
horizon = "#c8d4e0"
zenith = "#4a78b0"

[[light]]
position = {p(3.0, 5.0, 4.0)}
color = "#fff4e0"
intensity = 0.85

[[light]]
position = {p(-4.0, 3.0, 2.0)}
color = "#b0c4ff"
intensity = 0.4

[[material]]
name = "glass"
color = "#f4f8ff"
specular = 0.8
shininess = 120
reflect = 0.1
transparency = 0.8
ior = 1.5

[[plane]]
normal = [0.0, 1.0, 0.0]
point = {p(0.0, 0.0, 0.0)}
checker = ["#e0dcd4", "#505868"]
checker_size = {s(0.5)}

[[sphere]]
center = {p(-0.7, 0.6, 0.6)}
radius = {s(0.6)}
material = "glass"

[[box]]
center = {p(1.2, 0.4, -0.2)}
size = [{s(0.8)}, {s(0.8)}, {s(0.8)}]
rotate = [0.0, 30.0, 0.0]
color = "#c0a070"
specular = 0.4
shininess = 40
reflect = 0.3

[[cylinder]]
from = {p(-1.8, 0.0, -0.9)}
to = {p(-1.8, 1.2, -0.9)}
radius = {s(0.3)}
color = "#3cb050"
specular = 0.3
shininess = 16

[[sphere]]
name = "ball"
center = {p(0.3, 0.5, -1.2)}
radius = {s(0.5)}

[[box]]
name = "bite"
center = {p(0.3, 0.9, -0.8)}
size = [{s(0.6)}, {s(0.6)}, {s(0.6)}]

[[csg]]
op = "difference"
a = "ball"
b = "bite"
color = "#c83c3c"
specular = 0.5
shininess = 32

[[triangle]]
vertices = [{p(-1.2, 0.0, -2.2)}, {p(1.4, 0.0, -2.5)}, {p(0.1, 1.9, -2.7)}]
color = "#8060c0"
reflect = 0.5

[[triangle]]
vertices = [{p(2.0, 0.0, -1.6)}, {p(2.6, 0.0, -0.4)}, {p(2.3, 1.0, -1.0)}]
color = "#e0b030"
specular = 0.6
shininess = 48
"""
