"""Baxter's faces of Fig. 7 (happy, worried, bored), drawn with PIL, with eyes that follow the hand.

Images are ``SIZE = (1024, 600)`` pixels, the resolution (and so the aspect ratio) of Baxter's
head screen. Image axes: ``u`` to the right, ``v`` downwards, as seen by a person standing in
front of the robot.

Where the eyes look (Section IV-D: "eye motion ... follows the human hand all the time"):
:func:`pupil_offset` expresses the hand in the frame of the head display, taken from the URDF
(link ``display``, child of ``screen`` on the head; ``head_pan`` at zero) composed with that
link's visual origin, i.e. the drawn panel. In that frame ``+x`` is the viewer's right
(Baxter's left, base ``+y``), ``+y`` is up along the panel and ``+z`` is the panel's outward
normal. The unit direction ``d`` to the hand gives the pupil offset ``(d_x, -d_y)`` as a fraction of
the largest pupil travel: a hand straight ahead centres the pupils, a hand far to the viewer's
right puts them at the right edge of the eyes.
"""
from __future__ import annotations

import functools
import io

import numpy as np
from PIL import Image, ImageDraw

from . import _checks, baxter
from .emotion import EXPRESSIONS

SIZE = (1024, 600)
"""(width, height) in pixels of Baxter's head screen (Rethink Robotics: 1024 x 600)."""

EYES = ((352, 250), (672, 250))
"""Eye centres (u, v) in pixels, left and right as seen by the viewer."""
EYE_RADII = (95, 80)
"""Half-axes (horizontal, vertical) of each eye's white, in pixels."""
PUPIL_RADIUS = 36
PUPIL_TRAVEL = (EYE_RADII[0] - PUPIL_RADIUS - 10, EYE_RADII[1] - PUPIL_RADIUS - 10)
"""Largest pupil displacement (u, v) in pixels, so the pupil stays inside the white."""

BACKGROUND = {"happy": (255, 226, 140), "worried": (255, 178, 160), "bored": (190, 204, 226)}
"""Background colour per face (a tint that makes the switch visible from afar)."""
PUPIL_COLOR = (24, 24, 48)
OUTLINE = (60, 40, 30)
WHITE = (255, 255, 255)
MOUTH = (120, 30, 30)


def _check_expression(expr: str) -> None:
    if expr not in EXPRESSIONS:
        raise ValueError(f"expression = {expr!r} is invalid: must be one of {EXPRESSIONS}")


def _check_look(look) -> np.ndarray:
    arr = _checks.vector(look, 2, "look", "a finite pair (u, v) in [-1, 1]")
    n = float(np.hypot(*arr))
    return arr / n if n > 1.0 else arr


def pupil_centers(look=(0.0, 0.0)) -> list[tuple[float, float]]:
    """Pupil centres (u, v) in pixels for a look direction ``look`` (fractions of the travel)."""
    o = _check_look(look)
    return [(cu + o[0] * PUPIL_TRAVEL[0], cv + o[1] * PUPIL_TRAVEL[1]) for cu, cv in EYES]


def _ellipse(c, r):
    return [c[0] - r[0], c[1] - r[1], c[0] + r[0], c[1] + r[1]]


def _draw(expr: str, look, pupils: bool) -> Image.Image:
    _check_expression(expr)
    W, H = SIZE
    img = Image.new("RGB", SIZE, BACKGROUND[expr])
    d = ImageDraw.Draw(img)
    rx, ry = EYE_RADII
    for c in EYES:
        d.ellipse(_ellipse(c, EYE_RADII), fill=WHITE, outline=OUTLINE, width=6)
    if pupils:
        for p in pupil_centers(look):
            d.ellipse(_ellipse(p, (PUPIL_RADIUS, PUPIL_RADIUS)), fill=PUPIL_COLOR)
    for i, (cu, cv) in enumerate(EYES):
        side = -1 if i == 0 else 1  # -1: viewer's left eye; inner corner is at +side*... toward the middle
        inner, outer = cu - side * rx, cu + side * rx
        if expr == "happy":
            # gently arched brows, high above the eye
            d.arc([cu - rx, cv - ry - 80, cu + rx, cv - ry + 20], 200, 340, fill=OUTLINE, width=14)
        elif expr == "worried":
            # raised brows, inner ends lifted: the sign of concern
            d.line([(inner, cv - ry - 75), (outer, cv - ry - 25)], fill=OUTLINE, width=16)
        else:
            # bored: flat low brows and half-closed lids (the lid hides the upper half of the eye)
            d.chord(_ellipse((cu, cv), (rx + 3, ry + 3)), 180, 360, fill=BACKGROUND[expr])
            d.line([(cu - rx, cv), (cu + rx, cv)], fill=OUTLINE, width=8)
            d.line([(cu - rx, cv - ry - 10), (cu + rx, cv - ry - 10)], fill=OUTLINE, width=14)
    mu, mv = W // 2, 455
    if expr == "happy":
        d.arc([mu - 150, mv - 110, mu + 150, mv + 50], 20, 160, fill=MOUTH, width=16)
    elif expr == "worried":
        d.ellipse([mu - 55, mv - 45, mu + 55, mv + 60], fill=MOUTH, outline=OUTLINE, width=6)
    else:
        d.line([(mu - 110, mv), (mu + 110, mv)], fill=MOUTH, width=16)
    return img


def face_image(expression: str, look=(0.0, 0.0), pupils: bool = True) -> Image.Image:
    """The face of Fig. 7 for ``expression`` as a PIL RGB image of size :data:`SIZE`.

    ``look`` is the pupil offset from :func:`pupil_offset` (image axes, fractions of the travel);
    ``pupils=False`` draws empty eyes (the 3D scene draws the pupils as separate objects).
    """
    return _draw(expression, look, pupils)


@functools.lru_cache(maxsize=32)
def _png_cached(expression: str, look: tuple, pupils: bool) -> bytes:
    buf = io.BytesIO()
    _draw(expression, look, pupils).save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def face_png(expression: str, look=(0.0, 0.0), pupils: bool = True) -> bytes:
    """:func:`face_image` encoded as PNG bytes."""
    look = tuple(float(v) for v in _check_look(look))
    return _png_cached(expression, look, bool(pupils))


@functools.cache
def display_pose() -> np.ndarray:
    """4x4 pose in Baxter's ``base`` frame of the head display panel (``head_pan`` = 0).

    The URDF's ``display`` link pose (via ``screen`` on the head) composed with the origin of the
    link's own visual (the drawn panel, tilted 15 degrees further down).
    """
    T = baxter.fk(baxter.NEUTRAL, "display")
    vis = [v for v in baxter.visuals() if v.link == "display"]
    out = T @ vis[0].origin if vis else T
    out.setflags(write=False)
    return out


def pupil_offset(hand_pos_base, display_pose_4x4=None) -> np.ndarray:
    """Pupil offset ``(u, v)`` in [-1, 1] (image axes) that makes the eyes look at the hand.

    ``hand_pos_base``: hand position (m) in Baxter's ``base`` frame, or ``None``/NaN when the
    motion capture lost it (the eyes then look straight ahead). ``display_pose_4x4``: pose of the
    display in ``base`` (default :func:`display_pose`). The hand's unit direction ``d`` in the
    display frame gives ``(d_x, -d_y)``.
    """
    if hand_pos_base is None:
        return np.zeros(2)
    p = np.asarray(hand_pos_base, dtype=float)
    if p.shape != (3,):
        raise ValueError(f"hand_pos_base has shape {p.shape}: expected a 3-vector in the base frame")
    if not np.isfinite(p).all():
        return np.zeros(2)
    T = display_pose() if display_pose_4x4 is None else np.asarray(display_pose_4x4, dtype=float)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ValueError("display_pose_4x4 must be a finite 4x4 homogeneous transform")
    R, o = T[:3, :3], T[:3, 3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-6):
        raise ValueError("display_pose_4x4 has a rotation block that is not orthonormal")
    d = R.T @ (p - o)
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        return np.zeros(2)
    d = d / n
    return np.array([d[0], -d[1]])


def pixel_to_panel(u: float, v: float, width_m: float) -> tuple[float, float]:
    """Pixel ``(u, v)`` of a face image to ``(x, y)`` metres on a panel ``width_m`` wide, centred."""
    W, H = SIZE
    s = _checks.positive(width_m, "width_m", "m") / W
    return ((u - W / 2) * s, (H / 2 - v) * s)


def all_faces(look=(0.0, 0.0)) -> dict[str, Image.Image]:
    """The three faces of Fig. 7, same look direction."""
    return {e: face_image(e, look) for e in EXPRESSIONS}


def aspect_ratio() -> float:
    """Width over height of the head screen (1024/600)."""
    return SIZE[0] / SIZE[1]


__all__ = ["SIZE", "EYES", "face_image", "face_png", "pupil_offset", "display_pose", "pupil_centers",
           "pixel_to_panel", "all_faces", "aspect_ratio"]
