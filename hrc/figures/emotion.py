"""Figures of the emotion chapter (Section IV-D, Figs. 7 and 9b); notebooks show only the idea."""
from __future__ import annotations

import numpy as np

from .. import _checks
from . import _args

FACE_COLORS = {"happy": "#fdd049", "worried": "#e34a33", "bored": "#6baed6"}


def fig7(look=(0.0, 0.0)):
    """The three faces of Fig. 7 side by side (happy, worried, bored)."""
    import matplotlib.pyplot as plt

    from .. import faces
    from ..emotion import EXPRESSIONS

    fig, axes = plt.subplots(1, 3, figsize=(11, 2.6))
    for ax, e, tag in zip(axes, EXPRESSIONS, "abc"):
        ax.imshow(faces.face_image(e, look))
        ax.set_title(f"({tag}) {e}")
        ax.set_axis_off()
    fig.tight_layout()
    return fig


def rules_map(L_S: float, L_E: float = 0.5, I_S_max: float = 0.6):
    """The (I_S, I_E) plane coloured by the face of Section IV-D, thresholds drawn."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from ..emotion import EXPRESSIONS, expression

    s = np.linspace(0.0, I_S_max, 241)
    e = np.linspace(-1.0, 1.0, 201)
    codes = np.array([[EXPRESSIONS.index(expression(si, ei, L_S, L_E)) for si in s] for ei in e])
    fig, ax = plt.subplots(figsize=(6, 3.6))
    cmap = ListedColormap([FACE_COLORS[x] for x in EXPRESSIONS])
    ax.pcolormesh(s, e, codes, cmap=cmap, vmin=-0.5, vmax=2.5, shading="auto")
    ax.axvline(L_S, color="k", lw=1)
    ax.axhline(L_E, color="k", lw=1, ls="--")
    ax.text(L_S / 2, 0.0, "worried\n(stop)", ha="center", va="center")
    ax.text((L_S + I_S_max) / 2, -0.4, "happy", ha="center")
    ax.text((L_S + I_S_max) / 2, 0.75, "bored", ha="center")
    ax.set_xlabel("safety index $I_S$ (m)")
    ax.set_ylabel("efficiency index $I_E = S_R - S_H$")
    ax.set_title(f"$L_S$ = {L_S} m, $L_E$ = {L_E}")
    fig.tight_layout()
    return fig


def eyes_follow(hands: dict, expression: str = "happy"):
    """One face per named hand position (base frame, m): the pupils turn toward each.
    ``hands``: a dict {name: 3-D point or None (hand lost)}."""
    import matplotlib.pyplot as plt

    from .. import faces
    from ..emotion import EXPRESSIONS

    _args.mapping(hands, "hands", "hand position")
    _checks.choice(expression, "expression", EXPRESSIONS)

    fig, axes = plt.subplots(1, len(hands), figsize=(3.6 * len(hands), 2.4))
    for ax, (name, p) in zip(np.atleast_1d(axes), hands.items()):
        off = faces.pupil_offset(p)
        ax.imshow(faces.face_image(expression, off))
        ax.set_title(f"{name}\noffset ({off[0]:+.2f}, {off[1]:+.2f})", fontsize=9)
        ax.set_axis_off()
    fig.tight_layout()
    return fig


def timeline(log, L_S: float, L_E: float = 0.5):
    """I_S and I_E of a trial log over time, with the face shown as coloured bands. Ticks without a
    tracked hand (``tracking`` False, where the log holds I_S = 0) are gaps in I_S, marked below it."""
    import matplotlib.pyplot as plt

    from ..emotion import EXPRESSIONS, check_thresholds

    _args.table(log, "log", ("t", "I_S", "I_E", "emotion"), "a trial log")
    if len(log) == 0:
        raise ValueError("log is empty: must hold at least one tick")
    check_thresholds(L_S, L_E)                          # the rules of hrc.emotion: L_S > 0, L_E finite
    t = log["t"].to_numpy(float)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 4), sharex=True)
    I_S = log["I_S"].to_numpy(float).copy()
    lost = ~log["tracking"].to_numpy(bool) if "tracking" in log else np.zeros(len(t), bool)
    I_S[lost] = np.nan                                   # the hand is unknown there, not touching
    a1.plot(t, I_S, color="k", lw=1)
    if lost.any():
        a1.plot(t[lost], np.zeros(lost.sum()), "|", color="#e34a33", ms=8, label="hand lost")
    a1.axhline(L_S, color="k", ls=":")
    a1.set_ylabel("$I_S$ (m)")
    a2.plot(t, log["I_E"], color="k", lw=1)
    a2.axhline(L_E, color="k", ls=":")
    a2.set_ylabel("$I_E$")
    a2.set_xlabel("t (s)")
    em = log["emotion"].to_numpy()
    dt = np.median(np.diff(t)) if len(t) > 1 else 0.1
    for ax in (a1, a2):
        for e in EXPRESSIONS:
            m = em == e
            ax.fill_between(t, 0, 1, where=m, color=FACE_COLORS[e], alpha=0.35, step="mid",
                            transform=ax.get_xaxis_transform(), label=e if ax is a1 else None, lw=0)
    a1.legend(loc="upper right", ncol=3, fontsize=8)
    a1.set_xlim(t[0], t[-1] + dt)
    fig.tight_layout()
    return fig
