"""Scene texts the tests share: a few hand-written edge cases that must be
valid, and seeded random scenes (TOML) for the tests that hold the
simulator to the reference or to a variant of itself on scenes nobody wrote
by hand. The same seed gives the same scene on every machine."""
from __future__ import annotations

import random

#: valid scenes at the edges of the format, by file name (the suffix is the format)
EDGE_SCENES = {
    # ambient only: a scene without lights is valid
    "no_lights.toml": """
[camera]
position = [0, 0, -5]
look_at = [0, 0, 0]
[[sphere]]
center = [0, 0, 0]
radius = 1
""",
    # every range at its inclusive bound
    "bounds.toml": """
[render]
width = 4096
height = 1
max_bounces = 8
ambient = 16
bias = 4
[camera]
position = [0, 0, -1]
look_at = [0, 0, 0]
fov = 165
up = [0, 0.002, 1]
[[light]]
position = [0, 16, 0]
color = "#FFFFFF"
intensity = 64
[[material]]
name = "m"
diffuse = 16
specular = 16
shininess = 1024
reflect = 1
checker = [[0, 0, 0], [1, 1, 1]]
checker_size = 1e-4
[[sphere]]
center = [0, 0, 0]
radius = 0.001
material = "m"
shininess = 0
""",
    # kilometres far from the origin, the same picture as any unit
    "km.json": """
{"render": {"bias": 0.01},
 "camera": {"position": [1200.5, 0.002, -3000.0], "look_at": [1200.5, 0.0, -2999.99]},
 "plane": [{"normal": [0, 5, 0], "point": [0, 0, 0], "checker": ["#ffffff", "#000000"],
            "checker_size": 0.05}],
 "triangle": [{"vertices": [[1200.5, 0, -2999], [1200.6, 0, -2999], [1200.5, 0.1, -2999]],
               "double_sided": false}]}
""",
}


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


def vec(r: random.Random, s: float, *ranges: tuple[float, float]) -> list[float]:
    return [round(r.uniform(lo, hi), 2) * s for lo, hi in ranges]


def random_scene(seed: int) -> str:
    """Spheres, planes with non-unit normals, one- and double-sided
    triangles, checkers, coloured lights, mirrors, 0-3 bounces, shadows on
    or off, at a scale from centimetres to kilometres."""
    r = random.Random(seed)
    s = r.choice([0.01, 1.0, 1.0, 7.3, 1000.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 3)}",
           f"shadows = {str(r.random() < 0.8).lower()}",
           f"ambient = {round(r.uniform(0, 0.3), 3)}", f"bias = {0.001 * s * r.choice([1, 10])}",
           "[camera]",
           f"position = {vec(r, s, (-6, 6), (0.3, 5), (4, 9))}",
           f"look_at = {vec(r, s, (-1, 1), (0, 1.5), (-1, 1))}",
           f"fov = {r.choice([30, 45, 60, 75, 90])}", "[background]"]
    out.append(f"color = {_col(r)}" if r.random() < 0.5
               else f"horizon = {_col(r)}\nzenith = {_col(r)}")
    for _ in range(r.randint(0, 3)):
        out += ["[[light]]",
                f"position = {vec(r, s, (-6, 6), (1, 8), (-4, 8))}",
                f"color = {_col(r)}", f"intensity = {round(r.uniform(0.3, 1.5), 2)}"]
    for _ in range(r.randint(1, 6)):
        out += ["[[sphere]]",
                f"center = {vec(r, s, (-3, 3), (0, 2.5), (-3, 3))}",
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
    """Rotated boxes, tilted cylinders, csg trees of two to four leaves
    (every operation, nested, half-spaces, node materials over leaf
    materials), glass on solids and thin panes, up to four bounces and
    4-sample anti-aliasing, at a scale from centimetres to kilometres."""
    r = random.Random(seed)
    s = r.choice([0.01, 1.0, 1.0, 7.3, 1000.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 4)}",
           f"shadows = {str(r.random() < 0.8).lower()}",
           f"ambient = {round(r.uniform(0, 0.3), 3)}", f"bias = {0.001 * s * r.choice([1, 10])}",
           f"samples = {r.choice([1, 1, 1, 4])}",
           "[camera]",
           f"position = {vec(r, s, (-6, 6), (0.5, 5), (5, 9))}",
           f"look_at = {vec(r, s, (-1, 1), (0, 1.5), (-1, 1))}",
           f"fov = {r.choice([40, 50, 60, 75])}", "[background]"]
    out.append(f"color = {_col(r)}" if r.random() < 0.3
               else f"horizon = {_col(r)}\nzenith = {_col(r)}")
    for _ in range(r.randint(1, 3)):
        out += ["[[light]]",
                f"position = {vec(r, s, (-6, 6), (2, 8), (-4, 8))}",
                f"color = {_col(r)}", f"intensity = {round(r.uniform(0.4, 1.3), 2)}"]
    if r.random() < 0.8:
        out += ["[[plane]]", f"normal = {r.choice([[0, 1, 0], [0.05, 1, 0.1]])}",
                f"offset = {round(r.uniform(-1, 0), 2) * s}", _material2(r, s, glass=False)]
    for _ in range(r.randint(0, 2)):
        out += ["[[sphere]]", f"center = {vec(r, s, (-3, 3), (0, 2.5), (-3, 3))}",
                f"radius = {round(r.uniform(0.2, 1.2), 2) * s}", _material2(r, s)]
    for _ in range(r.randint(0, 2)):
        out += ["[[box]]", f"center = {vec(r, s, (-3, 3), (0, 2), (-3, 3))}",
                f"size = {[round(r.uniform(0.2, 1.8), 2) * s for _ in range(3)]}",
                f"rotate = {[r.randint(-180, 180) for _ in range(3)]}", _material2(r, s)]
    for _ in range(r.randint(0, 2)):
        a = vec(r, s, (-3, 3), (0, 2.5), (-3, 3))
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


def near_light_scene(i: int) -> str:
    """A light close to (sometimes inside) a sphere's or box's bound, and
    close to (sometimes on) a wall plane and a triangle's plane: where the
    cone is widest or absent and a plane's side of the light is unsure."""
    d = [0.3, 0.9, 1.05, 1.6, 3.0, 40.0][i % 6]
    lx = round(d * 0.6, 4)
    wall = lx + [0.0, 0.0005, -0.0005, 0.002, -0.004, 0.01, -0.03, 0.2][i % 8]
    ty = round(1 + d * 0.8 + [0.0, 0.0005, -0.0005, 0.003, -0.006, 0.02, -0.2][i % 7], 5)
    tri = [f"[{lx + 0.4}, {ty}, -1], [{lx - 2}, {ty}, 1.5]",   # normal -y
           f"[{lx - 2}, {ty}, 1.5], [{lx + 0.4}, {ty}, -1]"]   # normal +y
    kind = ["[[sphere]]\ncenter = [0, 1, 0]\nradius = 1",
            "[[box]]\ncenter = [0, 1, 0]\nsize = [1.2, 1.2, 1.2]\nrotate = [10, 30, 0]"][i % 2]
    return "\n".join([
        "[render]", "max_bounces = 1", "shadows = true", f"bias = {0.001 * (1 + i % 3)}",
        "[camera]", "position = [0, 2.5, 6]", "look_at = [0, 1, 0]", "fov = 60",
        "[[light]]", f"position = [{lx}, {1 + d * 0.8}, 0.0]", "color = [1, 1, 1]",
        "[[light]]", "position = [-3, 5, 2]", "color = [0.5, 0.5, 0.5]",
        kind, "color = [0.8, 0.3, 0.3]",
        "[[sphere]]", f"center = [{-1.5 + 0.1 * i}, 0.4, 1]", "radius = 0.4",
        "[[plane]]", "normal = [0, 1, 0]", "offset = 0", "checker = [[1, 1, 1], [0.2, 0.2, 0.2]]",
        "[[plane]]", f"normal = [{[1, -1][i % 2]}, 0, 0]", f"offset = {wall * [1, -1][i % 2]}",
        "color = [0.3, 0.6, 0.9]",
        # a horizontal triangle just above, on or just below the light
        "[[triangle]]", f"vertices = [[{lx - 2}, {ty}, -1], {tri[i % 2]}]",
        f"double_sided = {str(i % 3 == 0).lower()}", "color = [0.9, 0.9, 0.2]",
    ]) + "\n"


def mesh_scene(seed: int) -> str:
    """Many triangles (strips and fans of 12-40, sometimes far from the
    origin, some mirrors and some glass) and 1-3 lights: the loader puts
    them in clusters, which primary, reflected and shadow rays skip when
    they miss a cluster's ball or cone."""
    r = random.Random(seed)
    s = r.choice([0.05, 1.0, 1.0, 20.0])
    out = ["[render]", f"max_bounces = {r.randint(0, 2)}", "shadows = true",
           f"bias = {0.001 * s}", "[camera]", f"position = {[0, 3 * s, 7 * s]}",
           f"look_at = {[0, 0.5 * s, 0]}", "fov = 60"]
    for _ in range(r.randint(1, 3)):
        out += ["[[light]]", f"position = {vec(r, s, (-5, 5), (2, 7), (-3, 6))}",
                "color = [0.7, 0.7, 0.7]"]
    out += ["[[plane]]", "normal = [0, 1, 0]", "offset = 0", "color = [0.6, 0.6, 0.6]"]
    for _ in range(r.randint(0, 3)):
        out += ["[[sphere]]", f"center = {vec(r, s, (-2, 2), (0.3, 2), (-2, 2))}",
                f"radius = {round(r.uniform(0.1, 0.6), 2) * s}", "color = [0.9, 0.4, 0.3]",
                f"reflect = {r.choice([0, 0, 0.6])}"]
    n = r.randint(12, 40)
    c = [r.uniform(-2, 2), r.uniform(0.2, 1.5), r.uniform(-2, 1)]
    for k in range(n):
        if r.random() < 0.2:
            c = [r.uniform(-3, 3), r.uniform(0.2, 2.0), r.uniform(-3, 2)]
        vu = [[c[j] + r.uniform(-0.6, 0.6) for j in range(3)] for _ in range(3)]
        c = vu[2] if k % 2 else c  # strips wander
        vs = [[round(v * s, 3) for v in p] for p in vu]
        look = r.random()
        out += ["[[triangle]]", f"vertices = {vs}",
                f"double_sided = {str(r.random() < 0.7).lower()}",
                f"color = {[round(r.random(), 2) for _ in range(3)]}"]
        if look < 0.15:
            out += ["reflect = 0.7"]
        elif look < 0.25:
            out += ["transparency = 0.6"]
    return "\n".join(out) + "\n"
