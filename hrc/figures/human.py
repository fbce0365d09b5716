"""Figures of the human chapter(s); plotting code lives here so notebooks show only the idea."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np


def _ax(ax, figsize=(7, 3.2)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def hand_trace(t, P, S_H=None, phases=None, ax=None):
    """Hand coordinates over time (and S_H on a twin axis), phases shaded."""
    ax = _ax(ax, (8, 3.2))
    P = np.asarray(P)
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
    """θ̂(k) over time and the termination quantity ‖θ̂(k) − θ̂(k−1)‖ (log scale)."""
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
    """The true hand velocity along one axis against estimates of it (name -> (K,) array)."""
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
    constant-velocity baseline."""
    ax = _ax(ax)
    P = np.asarray(P)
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
