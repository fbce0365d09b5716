"""Figures of the human chapter(s); plotting code lives here so notebooks show only the idea."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import _checks
from . import _args


def _ax(ax, figsize=(7, 3.2)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def hand_trace(t, P, S_H=None, phases=None, ax=None):
    """Hand coordinates over time (and S_H on a twin axis), phases shaded. ``t``: (K,) times (s),
    ``P``: (K, 3) hand positions (m), ``S_H`` and ``phases``: (K,) or None."""
    t = _args.array(t, "t", 1, what="a 1-D array of times (s)")
    P = _args.array(P, "P", 2, rows=len(t), min_cols=3, what="a (K, 3) array of hand positions (m)")
    if S_H is not None:
        _args.array(S_H, "S_H", 1, rows=len(t))
    if phases is not None and np.shape(phases) != t.shape:
        raise ValueError(f"phases has shape {np.shape(phases)}: must have one phase name per time step {t.shape}")
    ax = _ax(ax, (8, 3.2))
    for d, name in enumerate("xyz"):
        ax.plot(t, P[:, d], lw=1, label=name)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("hand position [m]")
    if phases is not None:
        colors = {"grasp": "C2", "assemble": "C7", "intrude": "C3", "withdraw": "C4", "wait": "C8"}
        ph = np.asarray(phases)
        for name, c in colors.items():
            on = ph == name
            if on.any():
                ax.fill_between(t, 0, 1, where=on, color=c, alpha=0.15, transform=ax.get_xaxis_transform(),
                                label=name)
    if S_H is not None:
        ax2 = ax.twinx()
        ax2.plot(t, S_H, "k--", lw=1.2, label="$S_H$")
        ax2.set_ylabel("$S_H$ (eq. 14)")
    ax.legend(loc="upper left", fontsize=7, ncol=4)
    return ax


def rls_convergence(t, theta, dtheta, eps=None, axes=None):
    """θ̂(k) over time and the termination quantity ‖θ̂(k) − θ̂(k−1)‖ (log scale). ``t``: (K,),
    ``theta``: (K, m), ``dtheta``: (K,); ``eps`` (> 0) or None."""
    t = _args.array(t, "t", 1, what="a 1-D array of times (s)")
    theta = _args.array(theta, "theta", 2, rows=len(t), what="a (K, m) array of estimates")
    dtheta = _args.array(dtheta, "dtheta", 1, rows=len(t))
    if eps is not None:
        _checks.positive(eps, "eps")
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 3.2))
    a, b = axes
    for m in range(theta.shape[1]):
        a.plot(t, theta[:, m], lw=1, label=f"$\\hat\\theta_{m + 1}$")
    a.set_xlabel("t [s]")
    a.set_title("$\\hat\\theta(k)$")
    a.legend(fontsize=7)
    b.semilogy(t, np.where(dtheta > 0, dtheta, np.nan), lw=0.8)
    if eps is not None:
        b.axhline(eps, color="r", ls="--", label="$\\epsilon$")
        b.legend()
    b.set_xlabel("t [s]")
    b.set_title("$\\|\\hat\\theta(k)-\\hat\\theta(k-1)\\|$")
    return axes


def forecast_errors(horizon_s, errors: dict, ax=None, ylabel="position error [m]"):
    """Median and 80 % band (10th to 90th percentile) of forecast error against look-ahead, one
    curve per entry of ``errors`` (name -> (K, N) errors)."""
    horizon_s = _args.array(horizon_s, "horizon_s", 1, what="a 1-D array of look-ahead times (s)")
    _args.mapping(errors, "errors", "(K, N) array of errors")
    for name, err in errors.items():
        err = _args.array(err, f"errors[{name!r}]", 2, what="a (K, N) array of errors")
        if err.shape[1] != len(horizon_s):
            raise ValueError(f"errors[{name!r}] has shape {err.shape}: must have one column per look-ahead "
                             f"({len(horizon_s)})")
    ax = _ax(ax)
    for j, (name, err) in enumerate(errors.items()):
        err = np.abs(np.asarray(err))
        ax.plot(horizon_s, np.median(err, axis=0), color=f"C{j}", lw=2, label=name)
        ax.fill_between(horizon_s, np.percentile(err, 10, axis=0), np.percentile(err, 90, axis=0),
                        color=f"C{j}", alpha=0.15)
    ax.set_xlabel("look-ahead [s]")
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def velocity_estimates(t, v_true, estimates: dict, window=None, ax=None):
    """The true hand velocity along one axis against estimates of it (name -> (K,) array); ``t``
    and ``v_true``: (K,); ``window``: (lo, hi) tick indices or None."""
    t = _args.array(t, "t", 1, what="a 1-D array of times (s)")
    _args.mapping(estimates, "estimates", "(K,) array of velocities")
    for name, v in estimates.items():
        _args.array(v, f"estimates[{name!r}]", 1, rows=len(t))
    _args.array(v_true, "v_true", 1, rows=len(t))
    if window is not None:
        if np.shape(window) != (2,):
            raise ValueError(f"window = {window!r} is invalid: must be (lo, hi) tick indices")
        lo, hi = (_checks.integer(w, "window", 0) for w in window)
        if lo >= hi:
            raise ValueError(f"window = {window!r} is invalid: must have lo < hi")
    ax = _ax(ax, (9, 3.2))
    lo, hi = (0, len(t)) if window is None else window
    for j, (name, v) in enumerate(estimates.items()):
        ax.plot(t[lo:hi], np.asarray(v)[lo:hi], color=f"C{j}", lw=0.9, alpha=0.8, label=name)
    ax.plot(t[lo:hi], np.asarray(v_true)[lo:hi], "k", lw=1.6, label="true")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("velocity [m/s]")
    ax.legend(fontsize=8, ncol=3)
    ax.grid(alpha=0.3)
    return ax


def forecast_snapshot(t, P, frames, k, fc, fc_cv, every, Ts, axis=1, ax=None):
    """One forecast from frame k on one axis: true hand, mocap frames, RLS and the
    constant-velocity baseline. ``t``: (K,), ``P``: (K, 3), ``frames``: K mocap frames (3-D or None),
    ``k``: the frame index, ``fc`` and ``fc_cv``: (n, 3) forecasts every ``every`` ticks of ``Ts`` s."""
    t = _args.array(t, "t", 1, what="a 1-D array of times (s)")
    P = _args.array(P, "P", 2, rows=len(t), min_cols=3, what="a (K, 3) array of hand positions (m)")
    k = _checks.integer(k, "k", 0)
    if k >= len(P):
        raise ValueError(f"k = {k} is invalid: must be a frame index < {len(P)}")
    if not hasattr(frames, "__len__") or len(frames) <= k:
        raise ValueError(f"frames has {len(frames) if hasattr(frames, '__len__') else 'no'} entries: "
                         f"must hold the frames up to k = {k}")
    fc = _args.array(fc, "fc", 2, min_cols=3, what="an (n, 3) array of forecast positions")
    fc_cv = _args.array(fc_cv, "fc_cv", 2, min_cols=3, what="an (n, 3) array of forecast positions")
    every = _checks.integer(every, "every", 1)
    Ts = _checks.positive(Ts, "Ts", "s")
    axis = _checks.choice(axis, "axis", (0, 1, 2))
    ax = _ax(ax)
    lo, hi = max(0, k - 60), min(len(P), k + len(fc) * every + 20)
    ax.plot(t[lo:hi], P[lo:hi, axis], "k", lw=1.5, label="true hand")
    meas = [(t[m], frames[m][axis]) for m in range(lo, k + 1) if frames[m] is not None]
    if meas:
        ax.plot(*zip(*meas), ".", color="0.5", ms=3, label="mocap")
    tf = t[k] + Ts * every * np.arange(1, len(fc) + 1)
    ax.plot(tf, fc[:, axis], "o-", color="C0", label="RLS forecast")
    ax.plot(tf, fc_cv[:, axis], "s--", color="C1", label="constant velocity")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("xyz"[axis] + " [m]")
    ax.legend(fontsize=8)
    return ax
