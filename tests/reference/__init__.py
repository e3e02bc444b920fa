"""Independent double-precision reference renderer for docs/render-spec.md.

`render(path_or_dict, width=None, height=None)` returns a uint8 (H, W, 3) image;
`render_rgb565(...)` the RGB565 output as (r5, g6, b5) (dithered when the scene
says so); `python -m tests.reference SCENE -o out.png [--rgb565]` writes one for
humans. See render.py for the readings of the spec this implementation chose
(R1, R2, ...).
"""
from .render import (
    encode,
    expand565,
    render,
    render_linear,
    render_rgb565,
    rgb565,
    rgb565_dither,
)
from .scene import Scene, SceneError, decode_color, load_scene

__all__ = [
    "Scene",
    "SceneError",
    "decode_color",
    "encode",
    "expand565",
    "load_scene",
    "render",
    "render_linear",
    "render_rgb565",
    "rgb565",
    "rgb565_dither",
]
