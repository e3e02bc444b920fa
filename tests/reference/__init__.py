"""Independent double-precision reference renderer for scanray's Render spec.

`render(path_or_dict, width=None, height=None)` returns a uint8 (H, W, 3) image;
`python -m tests.reference SCENE -o out.png` writes one for humans. See
render.py for the readings of the spec this implementation chose.
"""
from .render import encode, render, render_linear, rgb565
from .scene import Scene, SceneError, decode_color, load_scene

__all__ = [
    "Scene",
    "SceneError",
    "decode_color",
    "encode",
    "load_scene",
    "render",
    "render_linear",
    "rgb565",
]
