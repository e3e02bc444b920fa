"""The host's one table of drawable object kinds.

firmware/core/sr_kinds.h holds the same rows in C (SR_OBJECT_KINDS);
tests/test_kinds_table.py parses that header and holds the shared columns
equal (name, plural, tag, record size, limit knob, solid, leaf). Every
per-kind list on the host is derived from KINDS: the scene format's
sections, keys and limits and the Scene's object tuples (scene.py), the
blob's sections and `check`'s counts (blob.py, cli.py).

For each row `name` the host has, found by that name (a missing one fails
at import):

- scene.py: a frozen dataclass of the object, with `path`, `name` and its
  resolved `material`, and `_Validator.<name>(raw, path, named)`, which
  checks one table of the scene file and returns that object;
- blob.py: `_Writer.<name>(obj)`, the object's record; `_coords_<name>(obj)`,
  the coordinates the scale must fit; and for a csg leaf kind
  `_bound_<name>(obj, k)`, its bounding sphere in scene space.

Rows are in the order of the C table: the order in which objects are
validated, compiled and tested for hits.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Kind:
    """One object kind: its blob section and its scene-file table."""

    name: str  # the [[name]] table of a scene file and the blob section's name
    plural: str  # the Scene attribute holding its objects
    tag: int  # the blob section's tag
    size: int  # bytes of one record
    solid: bool  # a closed solid (else a surface without thickness)
    leaf: bool  # can be a csg operand's leaf
    keys: tuple[str, ...]  # its own keys; every kind also takes name, material and its keys
    required: tuple[str, ...]
    limit: int  # the most one scene holds: the simulator's (sim/sim_config.h)
    board: int  # the most a board built with firmware/core/sr_config.h's defaults takes
    words: tuple[str, str] | None = None  # how `check` counts it; else (name, plural)

    @property
    def noun(self) -> str:
        return self.words[0] if self.words else self.name

    @property
    def nouns(self) -> str:
        return self.words[1] if self.words else self.plural

    @property
    def limit_key(self) -> str:
        """The key of its limit in scene.BOARD_MAX and scene.KNOB ("csg_nodes")."""
        return self.nouns.replace(" ", "_")

    @property
    def knob(self) -> str:
        """The sr_config.h knob of its limit (SR_MAX_SPHERES)."""
        return "SR_MAX_" + self.limit_key.upper()


#: name, plural, tag, record bytes, solid, leaf, keys, required keys, limit, board limit
KINDS: tuple[Kind, ...] = (
    Kind("sphere", "spheres", 6, 20, True, True, ("center", "radius"), ("center", "radius"),
         1024, 64),
    Kind("plane", "planes", 7, 20, False, True, ("normal", "offset", "point"), ("normal",),
         64, 16),
    Kind("triangle", "triangles", 8, 108, False, False, ("vertices", "double_sided"),
         ("vertices",), 4096, 128),
    Kind("box", "boxes", 9, 68, True, True, ("center", "size", "rotate"), ("center", "size"),
         1024, 16),
    Kind("cylinder", "cylinders", 10, 52, True, True, ("from", "to", "radius"),
         ("from", "to", "radius"), 1024, 16),
    Kind("csg", "csgs", 11, 24, True, False, ("op", "a", "b"), ("op", "a", "b"), 256, 16,
         ("csg node", "csg nodes")),
    Kind("mesh", "meshes", 12, 48, False, False,
         ("file", "position", "scale", "rotate", "smooth", "double_sided"), ("file",), 64, 4),
)
KIND = {k.name: k for k in KINDS}
BY_PLURAL = {k.plural: k for k in KINDS}
#: the inner node of csg trees: an operand, though not a leaf
CSG = KIND["csg"]


def is_operand(kind: Kind) -> bool:
    """Whether objects of `kind` can be a csg node's operand."""
    return kind.leaf or kind is CSG


def article(word: str) -> str:
    """`word` after "a" or "an"."""
    return ("an " if word[0] in "aeiou" else "a ") + word


def operand_text() -> str:
    """What a csg operand can be, for messages: "a solid (sphere, box), a
    plane or a csg node"."""
    solids = ", ".join(k.name for k in KINDS if k.leaf and k.solid)
    parts = [f"a solid ({solids})", *(article(k.name) for k in KINDS if k.leaf and not k.solid),
             article(CSG.noun)]
    return ", ".join(parts[:-1]) + " or " + parts[-1]
