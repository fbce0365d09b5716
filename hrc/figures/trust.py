"""Figures of the trust chapter (06): v_ref from the experts, identification error, Fig. 11.

``fig11(log)`` takes any DataFrame with columns t, S_R, S_H, T, P_R, P_H (a trial log of
``hrc.trial.loop.run_trial`` or the kinematic :func:`replay_log` below).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import _checks
from ..params import DEFAULT, Params
from ..path_selection import choose_path_bwd, choose_path_fwd
from ..trust import TrustState, check_coeffs, load_v_ref
from . import _args

REGION_TEXT = {
    "A": "robot travels to its bin, the hand fetches the face plate",
    "B": "robot picks the I-drive (S_R held at 1/(2r))",
    "C": "robot carries the part back while far behind the hand",
    "D": "robot places the part (S_R held at 1/r)",
    "E": "robot leaves for the next part, the gap closes",
}


def _lengths(params: Params) -> dict:
    try:
        from ..paths import library

        return {k: float(p.length) for k, p in library(params).items()}
    except Exception:  # the path library is optional here: nominal lengths of a table-top cell
        return {"fwd_efficient": 0.5, "fwd_safe": 0.8, "bwd_efficient": 0.5, "bwd_safe": 0.8}


def replay_log(participant=None, params: Params = DEFAULT, seed: int = 0, lengths: dict | None = None,
               k_sync: float = 5.0, t_max: float = 150.0) -> pd.DataFrame:
    """A kinematic replay of a pHRI + trust trial (no physics): the source of Fig. 11 until a trial log.

    The hand is ``hrc.human.Human`` at 100 Hz; the robot's progress follows eq. (13) on the
    selected path with a pHRI-like rule ``v = clip(v_bar_R - k_sync (S_R - S_H), 0, 1)`` at the
    MPC rate, pauses ``t_pick`` / ``t_place`` at the path ends, where the next path is chosen from
    T_avg (Algorithm 2). Trust runs in :class:`hrc.trust.TrustState` with P_R held while picking or
    placing. One row per MPC tick: t, S_R, S_H, v, v_h_along, T, P_R, P_H, T_avg, path, robot.
    """
    from ..human import Human, HumanContext, mean_participant
    from ..progress import human_progress

    part = mean_participant(params) if participant is None else participant
    L = _lengths(params) if lengths is None else lengths
    dt, Ts = params.control.Ts_clik, params.control.Ts_mpc
    n_sub = int(round(Ts / dt))
    r, h, N_p = params.task.r, params.task.h, params.task.N_p
    v_phys, v_bar = params.control.v_phys, params.mpc.v_bar_R
    hand = Human(part, params, np.random.default_rng(seed))
    trust = TrustState(params, a=part.a, b=part.b, c=part.c)
    c_r, s, placed, pause, robot = 0, 0.0, 0, 0.0, "move"
    path = choose_path_fwd(trust.T_avg, params)
    v, k, t = 1.0, 0, 0.0
    p_prev = hand.position.copy()
    rows = []
    while t < t_max and not (hand.done and robot == "done"):
        if k % n_sub == 0:   # MPC tick: trust update from the tick's quantities, then the new v
            p0, pf = hand.line
            i_h = (pf - p0) / np.linalg.norm(pf - p0)
            p_h = hand.position
            S_H = human_progress(p_h, p0, pf, hand.c_h, h)
            S_R = (c_r + min(s / L[path], 1.0)) / (2 * r) if c_r < 2 * r * N_p else N_p
            v_h = float(i_h @ (p_h - p_prev)) / Ts
            p_prev = p_h.copy()
            v = float(np.clip(v_bar - k_sync * (S_R - S_H), 0.0, v_bar)) if robot == "move" else 0.0
            rows.append({"t": t, "S_R": S_R, "S_H": S_H, "v": v, "v_h_along": v_h, "T": trust.T,
                         "P_R": trust.P_R, "P_H": trust.P_H, "T_avg": trust.T_avg, "path": path,
                         "robot": robot})
            trust.update(S_R, S_H, v, v_h, hold_P_R=(robot != "move"))
        hand.step(dt, HumanContext(t, placed, None, "happy"))
        if robot == "move" and c_r < 2 * r * N_p:
            s += v * v_phys * dt
            if s >= L[path]:
                c_r, s = c_r + 1, 0.0
                robot, pause = ("pick", params.task.t_pick) if c_r % 2 else ("place", params.task.t_place)
        elif robot in ("pick", "place"):
            pause -= dt
            if pause <= 0:
                if robot == "place":
                    placed += 1
                robot = "move" if c_r < 2 * r * N_p else "done"
                if robot == "move":   # a path end: Algorithm 2 picks the next path from T_avg
                    path = (choose_path_bwd if c_r % 2 else choose_path_fwd)(trust.T_avg, params)
        k += 1
        t = k * dt
    return pd.DataFrame(rows)


def regions(log: pd.DataFrame, r: int = DEFAULT.task.r, tol: float = 1e-6) -> dict:
    """Time spans of regions A–E of Section VI-A (first product) from the S_R column.

    A: S_R rises to 1/(2r) (to the robot bin); B: S_R held there (pick); C: rises to 1/r (back);
    D: held at 1/r (place); E: rises to 3/(2r) (off for the next part).
    """
    _args.table(log, "log", ("t", "S_R"), "a trial log")
    if len(log) == 0:
        raise ValueError("log is empty: must hold at least one tick")
    r = _checks.integer(r, "r", 1)
    tol = _checks.nonnegative(tol, "tol")
    t, S = log["t"].to_numpy(), log["S_R"].to_numpy()
    q = 1.0 / (2 * r)

    def first(cond):
        idx = np.flatnonzero(cond)
        return float(t[idx[0]]) if idx.size else float(t[-1])

    tB = first(S >= q - tol)
    tC = first((S > q + tol) & (t > tB))
    tD = first((S >= 2 * q - tol) & (t > tC))
    tE = first((S > 2 * q + tol) & (t > tD))
    tEnd = first((S >= 3 * q - tol) & (t > tE))
    return {"A": (float(t[0]), tB), "B": (tB, tC), "C": (tC, tD), "D": (tD, tE), "E": (tE, tEnd)}


def fig11(log: pd.DataFrame, ax=None, r: int = DEFAULT.task.r, mark_regions: bool = True, t_max=None):
    """Fig. 11: (a) S_R and S_H, (b) T, P_H and P_R against time, regions A–E shaded."""
    import matplotlib.pyplot as plt

    _args.table(log, "log", ("t", "S_R", "S_H", "T", "P_R", "P_H"), "a trial log")
    if len(log) == 0:
        raise ValueError("log is empty: must hold at least one tick")
    r = _checks.integer(r, "r", 1)
    if t_max is not None:
        _checks.number(t_max, "t_max")
    if ax is None:
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    else:
        fig = ax[0].figure
    a, b = ax
    d = log if t_max is None else log[log["t"] <= t_max]
    a.plot(d["t"], d["S_R"], color="tab:blue", label="$S_R$ (robot)")      # robot blue, human orange
    a.plot(d["t"], d["S_H"], color="tab:orange", label="$S_H$ (human)")    # in both panels
    a.set_ylabel("progress (products)")
    a.legend(loc="lower right")
    b.plot(d["t"], d["T"], "k", lw=2, label="$T$")
    b.plot(d["t"], d["P_H"], color="tab:orange", label="$P_H$")
    b.plot(d["t"], d["P_R"], color="tab:blue", label="$P_R$")
    b.set_xlabel("t (s)")
    b.set_ylabel("trust, performance")
    b.legend(loc="lower right")
    if mark_regions:
        colours = ["#f3f3f3", "#e0ecf8"]
        for i, (name, (t0, t1)) in enumerate(regions(log, r).items()):
            for axis in (a, b):
                axis.axvspan(t0, t1, color=colours[i % 2], zorder=0)
            a.text(0.5 * (t0 + t1), 0.98, name, transform=a.get_xaxis_transform(), ha="center", va="top",
                   fontweight="bold")
    a.set_title("(a) human and robot progress")
    b.set_title("(b) trust and performances")
    fig.tight_layout()
    return fig


def fig_v_ref(samples: pd.DataFrame | None = None, ax=None, v_H_bar: float = DEFAULT.trust.v_H_bar):
    """v_ref(S) over one period with the experts' samples (``trust.expert_samples``) behind it."""
    import matplotlib.pyplot as plt

    if samples is not None:
        _args.table(samples, "samples", ("dS", "expert", "S_H", "v_along"), "the experts' samples (hrc.trust.expert_samples)")
    v_H_bar = _checks.positive(v_H_bar, "v_H_bar", "m/s")

    if ax is None:
        _, ax = plt.subplots(figsize=(8, 3.5))
    if samples is not None:
        m = samples.dS.abs() > 1e-5
        for j, g in samples[m].groupby("expert"):
            # small, faint points: the dwell at the start of a reach piles thousands of them up near S = 0
            ax.scatter(g.S_H % 1.0, g.v_along / v_H_bar, s=1, alpha=0.25, lw=0, rasterized=True,
                       label=f"expert {j + 1}")
    S = np.linspace(0, 1, 500)
    ax.plot(S, load_v_ref()(S), "k", lw=2, zorder=3, label=r"$v_{ref}(S)$ (Fourier fit)")
    ax.set_xlabel("progress S mod 1 (products)")
    ax.set_ylabel(r"speed along the line / $\bar v_H$")
    ax.set_xlim(0, 1)
    # above the axes, so that it hides neither the cusp at S = 0.5 nor the ends
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, markerscale=8, frameon=False)
    return ax.figure


def fig_identification(err: pd.DataFrame, ax=None):
    """Mean absolute error of a, b, c against the number of training trials (log-log)."""
    import matplotlib.pyplot as plt

    _args.table(err, "err", ("n_trials", "err_a", "err_b", "err_c"), "an identification error table")
    if len(err) == 0:
        raise ValueError("err is empty: must hold at least one row")

    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.5))
    for k in ("a", "b", "c"):
        ax.loglog(err.n_trials, err[f"err_{k}"], "o-", label=f"|{k} error|")
    n = err.n_trials.to_numpy(dtype=float)
    ax.loglog(n, err.err_a.iloc[-1] * math.sqrt(n[-1]) / np.sqrt(n), "k:", label=r"$\propto 1/\sqrt{n}$")
    ax.set_xlabel("training trials (products)")
    ax.set_ylabel("mean absolute error")
    ax.legend()
    return ax.figure


def fig_training(reports: pd.DataFrame, abc_hat, T_min: float | None = None, T0: float = DEFAULT.trust.T0):
    """A training block in the cell (``hrc.study.design.training_block``'s ``reports``): each product's mean
    P_R and P_H with the speed bounds the robot ran under (top), and the trust reports beside the
    participant's latent trust and the identified model run from ``T0`` on the same performances
    (bottom), with the participant's ``T_min``."""
    import matplotlib.pyplot as plt

    _args.table(reports, "reports", ("product", "P_R", "P_H", "T_true", "T_report", "v_lo", "v_hi"),
                "a training block's reports (hrc.study.design.training_block)")
    a, b, c = check_coeffs(abc_hat, "abc_hat")
    T0 = _checks.in_range(T0, "T0", 0, 1, "trust")
    j = reports["product"].to_numpy()
    fig, ax = plt.subplots(2, 1, figsize=(8, 5.2), sharex=True)
    for k, (lo, hi) in enumerate(zip(reports["v_lo"], reports["v_hi"])):
        if hi < 1.0 or lo > 0.0:
            ax[0].axvspan(j[k] - 0.5, j[k] + 0.5, color="tab:orange" if hi < 1.0 else "tab:purple", alpha=0.15, lw=0)
    ax[0].plot(j, reports["P_R"], "o-", label=r"$\bar P_R$ of the product")
    ax[0].plot(j, reports["P_H"], "s-", label=r"$\bar P_H$ of the product")
    ax[0].set_ylabel("mean performance")
    ax[0].set_title("orange: robot slowed (v <= 0.2); purple: hurried (v = 1)", fontsize=9)
    ax[0].legend(fontsize=8, loc="lower left")
    model, T = [], T0
    for pr, ph in zip(reports["P_R"], reports["P_H"]):
        T = a * T + b * pr + c * ph
        model.append(T)
    ax[1].plot(j, reports["T_report"], "o", color="k", label="report (0-100 slider, /100)")
    ax[1].plot(j, reports["T_true"], "-", color="tab:green", label="latent trust (true eq. 20)")
    ax[1].plot(j, model, "--", color="tab:red", label=f"identified model ({a:.2f}, {b:.2f}, {c:.2f})")
    if T_min is not None:
        ax[1].axhline(_checks.in_range(T_min, "T_min", 0, 1, "trust"), color="grey", ls=":", label=r"$T_{min}$")
    ax[1].set_xlabel("training product")
    ax[1].set_ylabel("trust")
    ax[1].legend(fontsize=8, loc="lower left", ncol=2)
    fig.tight_layout()
    return fig
