"""Lighting and object colours of a set of scenes: the bundled ones, or harder ones that stress vision.

The bundled scenes have mild lighting and objects of saturated colours. A user's table is often
harder: a black pen, a white or grey part, a desaturated plastic; a lamp to one side (a strong
lighting gradient), a cheap lens (strong vignetting), a warm or cold light (a colour cast), a hard
shadow under a direct light. `Conditions` holds the ranges every frame's effects are drawn from and
the colours objects get; `BUNDLED` are the ranges the committed set was made with, and a set made
with them is byte for byte what it was before these options existed. Every draw of the harder
conditions comes from its own stream (`appearance_rng`), so a harder set of a seed keeps the layouts,
cameras and noise of the bundled-conditions set of that seed.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from .layout import Placed, place

STREAM_APPEARANCE = 6
SHADOW_KINDS = ("soft", "hard", "mixed")
COLOUR_KINDS = ("natural", "hard", "mixed")
SOFT_SHADOW_BLUR_PX = (3.0, 6.0)  # the penumbra of a diffuse light
HARD_SHADOW_BLUR_PX = (0.3, 1.0)  # a direct light: the edge is as sharp as the optics

# Colours vision finds hardest on the green sheet: black and near-black (pens, markers), greys and
# whites (no hue to tell them from a darker or brighter sheet), and desaturated colours. Each is at
# least 18 degrees of colour angle away from the sheet's colour: a dark green would be a shadow.
# Black is drawn three times and near-black twice as often as each other colour: black pens are
# the most common pens.
PALETTE_WEIGHTS = {"black": 3.0, "near_black": 2.0}
HARD_PALETTE: dict[str, tuple[int, int, int]] = {
    "black": (20, 20, 20),
    "near_black": (30, 28, 26),
    "charcoal": (48, 48, 52),
    "dark_grey": (80, 80, 84),
    "grey": (128, 128, 128),
    "light_grey": (180, 180, 182),
    "white": (235, 235, 235),
    "off_white": (222, 216, 204),
    "beige": (190, 175, 150),
    "grey_blue": (115, 125, 145),
    "dusty_pink": (170, 140, 145),
    "khaki_grey": (135, 132, 108),
    "sage": (120, 140, 115),
}


@dataclass(frozen=True)
class Conditions:
    """Ranges (inclusive) the per-frame effects are drawn from, uniformly, and the objects' colours."""

    gradient: tuple[float, float] = (0.05, 0.2)  # RenderParams.gradient
    vignetting: tuple[float, float] = (0.1, 0.3)  # RenderParams.vignetting: darkening at the corners
    cast: float = 0.05  # each channel's gain is drawn from 1 +- cast
    shadows: str = "soft"  # soft, hard, or mixed (each frame one or the other)
    shadow_strength: tuple[float, float] = (0.25, 0.45)  # darkening under a full shadow
    colours: str = "natural"  # natural (each shape's own), hard (HARD_PALETTE), mixed (each object 1:1)

    def __post_init__(self) -> None:
        for name in ("gradient", "vignetting", "shadow_strength"):
            lo, hi = getattr(self, name)
            if not 0.0 <= lo <= hi < 1.0:
                raise ValueError(f"{name} range {lo}..{hi} is not within 0 <= low <= high < 1")
        if not 0.0 <= self.cast < 0.5:
            raise ValueError(f"cast {self.cast} is not within 0..0.5")
        if self.shadows not in SHADOW_KINDS:
            raise ValueError(f"shadows {self.shadows!r} is not one of {', '.join(SHADOW_KINDS)}")
        if self.colours not in COLOUR_KINDS:
            raise ValueError(f"colours {self.colours!r} is not one of {', '.join(COLOUR_KINDS)}")

    def to_json(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


BUNDLED = Conditions()
# The stress set of issue 14: a lamp to one side, a cheap lens, a coloured light, hard and soft
# shadows, and only black, white, grey and desaturated objects.
HARD = Conditions(
    gradient=(0.2, 0.35),
    vignetting=(0.25, 0.4),
    cast=0.1,
    shadows="mixed",
    shadow_strength=(0.3, 0.55),
    colours="hard",
)
PRESETS = {"bundled": BUNDLED, "hard": HARD}


def appearance_rng(set_seed: int, stream: int, index: int) -> np.random.Generator:
    """The draws of the harder conditions for the frame of (stream, index): spawn key
    (STREAM_APPEARANCE, stream, index), apart from every stream of generate.py."""
    seq = np.random.SeedSequence(set_seed, spawn_key=(STREAM_APPEARANCE, stream, index))
    return np.random.Generator(np.random.PCG64(seq))


def shadow_blur_range(c: Conditions, extra: np.random.Generator) -> tuple[float, float]:
    """The shadow blur range of one frame; `mixed` draws hard or soft from `extra`."""
    kind = c.shadows
    if kind == "mixed":
        kind = "hard" if extra.uniform() < 0.5 else "soft"
    return HARD_SHADOW_BLUR_PX if kind == "hard" else SOFT_SHADOW_BLUR_PX


def _palette_colour(rng: np.random.Generator) -> tuple[int, int, int]:
    names = list(HARD_PALETTE)
    w = np.array([PALETTE_WEIGHTS.get(n, 1.0) for n in names])
    return HARD_PALETTE[names[int(rng.choice(len(names), p=w / w.sum()))]]


def recolour(
    placed: list[tuple[int, Placed]], c: Conditions, extra: np.random.Generator
) -> list[tuple[int, Placed]]:
    """The objects with the colours of `c`: with hard (or, one object in two, mixed) colours each
    object's body and each of its bands get a colour of HARD_PALETTE. Outlines and poses stay."""
    if c.colours == "natural":
        return placed
    out = []
    for oid, p in placed:
        if c.colours == "mixed" and extra.uniform() < 0.5:
            out.append((oid, p))
            continue
        bands = tuple(replace(b, rgb=_palette_colour(extra)) for b in p.shape.bands)
        shape = replace(p.shape, rgb=_palette_colour(extra), bands=bands)
        out.append((oid, place(shape, p.pose)))
    return out


def object_colours(placed: list[tuple[int, Placed]]) -> dict[str, dict]:
    """What scene.json records of each object's colours: body and bands, sRGB."""
    return {
        str(oid): {"rgb": list(p.shape.rgb), "bands": [list(b.rgb) for b in p.shape.bands]}
        for oid, p in placed
    }
