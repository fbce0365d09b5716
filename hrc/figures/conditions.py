"""Figures of chapters 07 and 09: what eq. (23)'s trust constraint does in a trial (07), and one
participant through the four conditions, side by side (09)."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from . import _args
from .emotion import FACE_COLORS  # one palette for the faces in every figure

_RESULT = "a trial result (hrc.trial.loop.TrialResult)"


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


_STATE_COLOURS = {"binding": "tab:orange", "relaxed": "tab:purple"}


def constraint_timeline(res, ticks, T_min: float, split: float | None = None, axes=None):
    """A trust-MPC trial (``res``, a TrialResult) with its per-solve table ``ticks``
    (:func:`hrc.study.constraint_effect.trial_with_shadow`): progress (top), trust T and T_avg against
    ``T_min`` and the path ``split`` (middle), and the applied v against the v of the same solve at
    T_min = 0 (bottom); the ticks where the constraint binds or is relaxed are marked."""
    _args.has(res, "res", ("log",), _RESULT)
    _args.table(ticks, "ticks", ("t", "state", "v", "v_free"), "the per-solve table of trial_with_shadow")
    from .. import _checks

    T_min = _checks.number(T_min, "T_min", "must be a trust threshold")
    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(10, 6.5), sharex=True)
    lg = res.log
    a0, a1, a2 = axes
    a0.plot(lg["t"], lg["S_H"], color="tab:red", label="$S_H$")
    a0.plot(lg["t"], lg["S_R"], color="tab:blue", label="$S_R$")
    a0.set_ylabel("progress")
    a0.legend(fontsize=8, loc="upper left")
    a1.plot(lg["t"], lg["T"], lw=1, label="$T$")
    a1.plot(lg["t"], lg["T_avg"], lw=1, label="$T_{avg}$")
    a1.axhline(T_min, ls=":", color="k", label="$T_{min}$")
    if split is not None:
        a1.axhline(split, ls="--", color="tab:green", label="path split")
    a1.set_ylabel("trust")
    a1.legend(fontsize=8, ncol=4, loc="lower right")
    a2.plot(ticks["t"], ticks["v_free"], color="0.6", lw=1, label="v at $T_{min}$ = 0 (same solve)")
    a2.plot(ticks["t"], ticks["v"], color="k", lw=1, label="v applied")
    for state, colour in _STATE_COLOURS.items():
        on = ticks["state"].eq(state).to_numpy()
        for ax in (a1, a2):
            lo, hi = ax.get_ylim()
            ax.fill_between(ticks["t"], lo, hi, where=on, color=colour, alpha=0.2, step="mid", linewidth=0,
                            label=state if ax is a2 else None)
            ax.set_ylim(lo, hi)
    a2.set_ylabel("v")
    a2.set_xlabel("t [s]")
    a2.legend(fontsize=8, ncol=4, loc="lower right")
    return axes


def constraint_moment(res_T, res_free, T_min: float, t: float | None = None):
    """One solve with its trust constraint (``res_T``) and the same solve at T_min = 0 (``res_free``),
    both :class:`hrc.nmpc.fallback.MPCResult` of eq. (23): the two plans v(k) (left) and the two
    predicted trusts T(k) against ``T_min`` (right)."""
    from .. import _checks

    for name, r in (("res_T", res_T), ("res_free", res_free)):
        _args.has(r, name, ("plan", "predicted"), "an MPC result of eq. (23) (hrc.nmpc.fallback.MPCResult)")
    T_min = _checks.number(T_min, "T_min", "must be a trust threshold")
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3))
    k = np.arange(len(res_T.plan))
    a1.step(k, res_free.plan, where="post", color="0.6", label="$T_{min}$ = 0")
    a1.step(k, res_T.plan, where="post", color="k", label=f"$T_{{min}}$ = {T_min:.3f}")
    a1.set_xlabel("k")
    a1.set_ylabel("planned v(k)")
    a1.set_ylim(-0.05, 1.05)
    a1.legend(fontsize=8)
    kk = np.arange(len(res_T.predicted["T"]))
    a2.plot(kk, res_free.predicted["T"], "o-", color="0.6", ms=3, label="$T_{min}$ = 0")
    a2.plot(kk, res_T.predicted["T"], "o-", color="k", ms=3, label="with the constraint")
    a2.axhline(T_min, ls=":", color="k")
    a2.set_xlabel("k")
    a2.set_ylabel("predicted T(k)")
    a2.legend(fontsize=8)
    if t is not None:
        fig.suptitle(f"the solve at t = {t:.1f} s", fontsize=10)
    fig.tight_layout()
    return fig

