"""Figures of chapter 09: one participant through the four conditions, side by side."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from . import _args
from .emotion import FACE_COLORS  # one palette for the faces in every figure

_RESULT = "a trial result (hrc.trial.TrialResult)"


def _results(results) -> dict:
    _args.mapping(results, "results", "TrialResult")
    for cond, res in results.items():
        _args.has(res, f"results[{cond!r}]", ("log", "measures"), _RESULT)
    return results


def progress_panels(results: dict, axes=None):
    """S_R and S_H against time, one panel per condition (``results``: condition -> TrialResult)."""
    _results(results)
    if axes is None:
        _, axes = plt.subplots(1, len(results), figsize=(4 * len(results), 3.2), sharey=True)
    for ax, (cond, res) in zip(np.atleast_1d(axes), results.items()):
        lg = res.log
        ax.plot(lg["t"], lg["S_H"], color="tab:red", label="$S_H$ (human)")
        ax.plot(lg["t"], lg["S_R"], color="tab:blue", label="$S_R$ (robot)")
        stops = lg["stop"].to_numpy(bool)
        if stops.any():
            ax.fill_between(lg["t"], 0, lg["S_R"].max(), where=stops, color="0.8", step="mid", label="safety stop")
        ax.set_title(f"{cond}: assembly {res.measures['assembly_time_s']:.0f} s")
        ax.set_xlabel("t [s]")
    np.atleast_1d(axes)[0].set_ylabel("progress")
    np.atleast_1d(axes)[0].legend(loc="upper left", fontsize=8)
    return axes


def velocity_and_trust(results: dict, axes=None):
    """Commanded path velocity v (top) and computed trust T (bottom) for every condition
    (``results``: condition -> TrialResult)."""
    _results(results)
    if axes is None:
        _, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    for cond, res in results.items():
        lg = res.log
        axes[0].plot(lg["t"], lg["v"], lw=1, label=f"{cond} (v_avg {res.measures['v_avg']:.2f})")
        axes[1].plot(lg["t"], lg["T"], lw=1, label=cond)
    axes[0].set_ylabel("v")
    axes[1].set_ylabel("trust T")
    axes[1].set_xlabel("t [s]")
    axes[0].legend(fontsize=8, ncol=4)
    return axes


def face_timeline(res, ax=None):
    """The face shown on Baxter's screen over a C4 trial (``res``: a TrialResult), as coloured bands."""
    _args.has(res, "res", ("log",), _RESULT)
    _args.table(res.log, "res.log", ("t", "emotion"), "a trial log")
    if len(res.log) == 0:
        raise ValueError("res.log is empty: must hold at least one tick")
    if ax is None:
        _, ax = plt.subplots(figsize=(10, 1.2))
    lg = res.log
    t = lg["t"].to_numpy()
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.01
    for face, colour in FACE_COLORS.items():
        on = lg["emotion"].eq(face).to_numpy()
        ax.fill_between(t, 0, 1, where=on, color=colour, step="mid", label=face, linewidth=0)
    ax.set_yticks([])
    ax.set_xlim(t[0], t[-1] + dt)
    ax.set_xlabel("t [s]")
    ax.legend(ncol=3, fontsize=8, loc="upper right")
    ax.set_title("C4: the face on the head screen")
    return ax
