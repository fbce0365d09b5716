"""Figures of the overview chapter: the control framework of Fig. 8 as a block diagram.

Every arrow is one piece of data that one block hands to another in ``hrc.trial.loop.run_trial``; the
figure follows the code, not the other way round. In particular the MPC box receives everything
eq. (15) and eq. (23) need, as the paper says of its NMPC node (Section IV-E): the robot progress
``S_R``, the forecast of the human progress ``Ŝ_H`` (and, for eq. (23), of the hand velocity),
the trust state ``T, P_R, P_H`` and the per-step progress gains ``g`` of the current path.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch
from matplotlib.path import Path

from . import _args

W, H = 2.2, 0.9
"""Width and height of a block (data units)."""
_COL = (0.0, 3.2, 6.4, 9.6, 12.8)
_ROW = {"top": 3.4, "mid": 1.7, "bottom": 0.0}

# name: (label, column, row, module, colour). Human side red, robot side blue, social layer green.
BLOCKS = {
    "mocap": ("Motion capture", 0, "top", "human.Mocap", "#f4cccc"),
    "hk": ("Human kinematics\n(filter + RLS)", 1, "top", "rls", "#f4cccc"),
    "hp": ("Human progress\n$S_H$, forecast $\\hat S_H$", 2, "top", "progress", "#f4cccc"),
    "path": ("Path selection", 3, "top", "path_selection", "#d9ead3"),
    "face": ("Facial expressions\n$I_S$, $I_E$", 1, "mid", "emotion, faces", "#ead1dc"),
    "trust": ("Trust simulator\n$P_R, P_H, T$", 2, "mid", "trust", "#d9ead3"),
    "mpc": ("MPC solver\neq. (15) / (23)", 3, "mid", "nmpc", "#fff2cc"),
    "clik": ("Robot controller\n(CLIK)", 4, "mid", "kinematics", "#cfe2f3"),
    "rp": ("Robot progress $S_R$\n$x = f_t(q)$", 2, "bottom", "progress, baxter", "#cfe2f3"),
    "baxter": ("Baxter in the cell", 3, "bottom", "cell", "#cfe2f3"),
}


def _box(name):
    _, c, r, *_ = BLOCKS[name]
    return _COL[c], _ROW[r]


def _side(name, side, frac=0.5):
    """A point on one side of a block: ``side`` in l, r, t, b; ``frac`` along it (0 = left/bottom)."""
    x, y = _box(name)
    return {"l": (x, y + frac * H), "r": (x + W, y + frac * H),
            "b": (x + frac * W, y), "t": (x + frac * W, y + H)}[side]


# (source, target, label, points, label position (fraction along the polyline), label offset).
# Points are explicit so that no arrow runs through a block or a label (tests/test_figures_overview.py).
# Where two arrows cross (hp -> mpc and trust -> path), each label sits by its own arrow's head, so that
# T_avg reads as going into path selection and the forecasts as going into the MPC.
EDGES = [
    ("mocap", "hk", "$p_h$", [_side("mocap", "r"), _side("hk", "l")], 0.5, (0, 0.14)),
    ("hk", "hp", "$\\hat p_h$", [_side("hk", "r"), _side("hp", "l")], 0.5, (0, 0.14)),
    ("hk", "face", "$\\hat p_h$", [_side("hk", "b"), _side("face", "t")], 0.5, (0.16, 0)),
    ("hp", "face", "$S_H$", [_side("hp", "b", 0.12), _side("face", "t", 0.88)], 0.45, (-0.1, 0.2)),
    ("hp", "trust", "$S_H$", [_side("hp", "b", 0.55), _side("trust", "t", 0.55)], 0.5, (0.18, 0)),
    ("hk", "trust", "$v_h$", [_side("hk", "r", 0.15), (_COL[2] - 0.3, _ROW["top"] + 0.15 * H),
                              (_COL[2] - 0.3, _ROW["mid"] + 0.5 * H), _side("trust", "l", 0.5)], 0.62, (0.17, 0)),
    ("hp", "mpc", "$\\hat S_H,\\ \\hat v_h$", [_side("hp", "b", 0.9), _side("mpc", "t", 0.3)], 0.8, (0.55, 0.02)),
    ("rp", "face", "$x,\\ S_R$", [_side("rp", "t", 0.12), _side("face", "b", 0.88)], 0.5, (-0.16, -0.26)),
    ("rp", "trust", "$S_R$", [_side("rp", "t", 0.55), _side("trust", "b", 0.55)], 0.5, (0.18, 0)),
    ("rp", "mpc", "$S_R$", [_side("rp", "t", 0.9), _side("mpc", "b", 0.3)], 0.75, (0.22, -0.08)),
    ("trust", "mpc", "$T, P_R, P_H$", [_side("trust", "r", 0.72), _side("mpc", "l", 0.72)], 0.5, (0, 0.13)),
    ("mpc", "trust", "$v$", [_side("mpc", "l", 0.28), _side("trust", "r", 0.28)], 0.5, (0, -0.16)),
    ("trust", "path", "$T_{avg}$", [_side("trust", "t", 0.9), _side("path", "b", 0.3)], 0.8, (0.42, -0.06)),
    ("path", "clik", "$p(s)$", [_side("path", "r"), (_COL[4] + W / 2, _ROW["top"] + H / 2),
                                _side("clik", "t")], 0.3, (0, 0.13)),
    ("mpc", "clik", "$v$", [_side("mpc", "r", 0.72), _side("clik", "l", 0.72)], 0.5, (0, 0.13)),
    ("clik", "mpc", "$g$", [_side("clik", "l", 0.28), _side("mpc", "r", 0.28)], 0.5, (0, -0.16)),
    ("clik", "baxter", "$\\dot q$", [_side("clik", "b", 0.25), (_COL[4] + 0.25 * W, _ROW["bottom"] + H / 2),
                                     _side("baxter", "r")], 0.25, (0.16, 0)),
    ("baxter", "rp", "$q$", [_side("baxter", "l"), _side("rp", "r")], 0.5, (0, 0.13)),
    ("face", "clik", "stop", [_side("face", "b", 0.5), (_COL[1] + W / 2, -0.6), (_COL[4] + 0.75 * W, -0.6),
                              _side("clik", "b", 0.75)], 0.5, (0, 0.13)),
]


def control_framework(ax=None):
    """Fig. 8 redrawn: the blocks of one control tick, labelled with the hrc module that owns each.

    Returns the axes; ``ax.hrc_edges`` holds ``(arrow path in data coordinates, label Text)`` per
    arrow and ``ax.hrc_blocks`` the block rectangles, for the layout test. ``ax``: a matplotlib
    Axes to draw in, or None for a new figure."""
    _args.axes(ax, "ax")
    if ax is None:
        _, ax = plt.subplots(figsize=(13, 5.4))
    blocks = {}
    for name, (label, c, r, module, colour) in BLOCKS.items():
        x, y = _COL[c], _ROW[r]
        ax.add_patch(FancyBboxPatch((x, y), W, H, boxstyle="round,pad=0.03", fc=colour, ec="0.3"))
        ax.text(x + W / 2, y + H / 2 + 0.1, label, ha="center", va="center", fontsize=9)
        ax.text(x + W / 2, y + 0.1, f"hrc.{module}", ha="center", va="center", fontsize=7,
                family="monospace", color="0.35")
        blocks[name] = (x, y, x + W, y + H)
    edges = []
    for src, dst, label, pts, at, (dx, dy) in EDGES:
        pts = np.asarray(pts, dtype=float)
        path = Path(pts, [Path.MOVETO] + [Path.LINETO] * (len(pts) - 1))
        ax.add_patch(FancyArrowPatch(path=path, arrowstyle="-|>", mutation_scale=11, color="0.25", lw=1.0,
                                     shrinkA=0, shrinkB=0))
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        d = at * seg.sum()
        i = min(int(np.searchsorted(np.cumsum(seg), d)), len(seg) - 1)
        f = (d - np.r_[0, np.cumsum(seg)][i]) / seg[i]
        mx, my = pts[i] + f * (pts[i + 1] - pts[i])
        txt = ax.text(mx + dx, my + dy, label, fontsize=8, ha="center", va="center", color="0.1",
                      bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.9))
        edges.append((src, dst, path, txt))
    ax.set_xlim(-0.3, _COL[4] + W + 0.3)
    ax.set_ylim(-0.9, _ROW["top"] + H + 0.3)
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title("One control tick (Fig. 8): who computes what, and which module owns it")
    ax.hrc_edges, ax.hrc_blocks = edges, blocks
    return ax


def rates_table():
    """The loop's rates as a small DataFrame (from hrc.params)."""
    import pandas as pd

    from hrc.params import DEFAULT

    c = DEFAULT.control
    return pd.DataFrame([
        {"loop": "physics (MuJoCo)", "period_s": c.dt_physics, "rate_Hz": 1 / c.dt_physics},
        {"loop": "motion capture, hand filter + RLS, emotion (stop rule), CLIK", "period_s": c.Ts_clik,
         "rate_Hz": 1 / c.Ts_clik},
        {"loop": "trust, MPC", "period_s": c.Ts_mpc, "rate_Hz": 1 / c.Ts_mpc},
    ])
