"""Figures of the MPC chapters (04: eq. (15), 07: eq. (23)); plotting code lives here so the
notebooks show only the idea."""
from __future__ import annotations

import numpy as np

from .. import _checks
from . import _args

V_STOP, V_MOVE = 0.05, 0.2
"""Thresholds of :func:`smoothness` (normalised v): a stop is v < V_STOP after v >= V_MOVE."""


def smoothness(log, params=None) -> dict:
    """How smooth the commanded path speed of one trial is (Section IV-A's "stops ... nonsmooth").

    ``log`` is a trial's per-tick log (:attr:`hrc.trial.loop.TrialResult.log`). Counted on the MPC ticks
    (every ``Ts_mpc / Ts_clik``-th row, the ticks where v is decided) on which the robot is on a
    path (``robot_phase == "move"``) and not in a protective stop: picks, places, the robot done and
    safety stops are left out, whatever v says there. A *stop* is v falling below ``V_STOP`` = 0.05
    after v was at least ``V_MOVE`` = 0.2 (hysteresis: dithering around 0.05 counts once; the state
    carries across pauses, so a robot that leaves a pick at v < 0.05 after arriving at speed has
    stopped). Returns ``stops_per_min`` (stops per minute of on-path MPC ticks), ``mid_share`` (share of
    those ticks with V_STOP < v < 0.95 v_bar_R, neither stopped nor flat out), ``low_share``,
    ``high_share`` (v <= V_STOP, v >= 0.95), ``rms_sync`` (products, all rows, as the trial's measure)
    and ``v_avg`` (mean v over rows on a path, as the trial's measure), and ``ticks``."""
    from hrc.params import DEFAULT

    params = DEFAULT if params is None else _checks.params(params)
    _args.table(log, "log", ("robot_phase", "stop", "v", "S_R", "S_H"), "a trial log (hrc.trial.loop.TrialResult.log)")
    if len(log) == 0:
        raise ValueError("log is empty: must hold at least one tick of a trial")
    c = params.control
    every = int(round(c.Ts_mpc / c.Ts_clik))
    ticks = log.iloc[::every]
    on = ticks[ticks["robot_phase"].eq("move") & ~ticks["stop"].astype(bool)]
    v = on["v"].to_numpy(dtype=float)
    stops, moving = 0, False
    for x in v:
        if moving and x < V_STOP:
            stops, moving = stops + 1, False
        elif x >= V_MOVE:
            moving = True
    minutes = len(v) * c.Ts_mpc / 60.0
    vb = params.mpc.v_bar_R
    share = (lambda m: float(np.mean(m))) if len(v) else (lambda m: float("nan"))
    path_rows = log["robot_phase"].eq("move")
    return {"stops_per_min": stops / minutes if minutes else float("nan"), "stops": stops, "ticks": len(v),
            "mid_share": share((v > V_STOP) & (v < 0.95 * vb)), "low_share": share(v <= V_STOP),
            "high_share": share(v >= 0.95 * vb),
            "rms_sync": float(np.sqrt(np.mean((log["S_R"] - log["S_H"]) ** 2))),
            "v_avg": float(log.loc[path_rows, "v"].mean()) if path_rows.any() else 0.0}


def _axes(ax=None, n=1, figsize=(7, 3)):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax.figure, ax
    fig, axs = plt.subplots(n, 1, figsize=figsize, sharex=True, squeeze=True)
    return fig, axs


def fig6(r: int = 2, n_products: int = 1, ax=None):
    """Fig. 6: robot progress S_R of eq. (12) along the paths of one product."""
    from hrc import progress

    x, S, marks = progress.fig6_profile(r=r, n_products=n_products)
    fig, ax = _axes(ax, figsize=(6, 3))
    ax.plot(x, S, lw=2)
    mx, my = zip(*marks)
    ax.plot(mx, my, "o", color="k")
    for i in range(1, len(marks)):
        ax.annotate("bin" if i % 2 else "workspace", marks[i], textcoords="offset points", xytext=(4, -12), fontsize=8)
    ax.set_xlabel("paths travelled")
    ax.set_ylabel("$S_R$")
    ax.set_title(f"Robot progress, eq. (12), r = {r}")
    ax.grid(alpha=0.3)
    return fig


def closed_loop(runs: dict, figsize=(8, 5)):
    """S_H and S_R (top) and v (bottom) of :func:`hrc.nmpc.problems.closed_loop_toy` runs, one per label
    (``runs``: label -> DataFrame with columns t, S_H, S_R, v)."""
    import matplotlib.pyplot as plt

    _args.mapping(runs, "runs", "DataFrame of closed_loop_toy")
    for label, df in runs.items():
        _args.table(df, f"runs[{label!r}]", ("t", "S_H", "S_R", "v"), "a run of hrc.nmpc.problems.closed_loop_toy")

    fig, (a1, a2) = plt.subplots(2, 1, figsize=figsize, sharex=True)
    first = next(iter(runs.values()))
    a1.plot(first.t, first.S_H, "k--", lw=2, label="$S_H$ (human)")
    for label, df in runs.items():
        a1.plot(df.t, df.S_R, label=f"$S_R$, {label}")
        a2.step(df.t, df.v, where="post", label=label)
    a1.set_ylabel("progress")
    a1.legend(fontsize=8, ncol=2)
    a2.set_ylabel("v (first input)")
    a2.set_xlabel("t [s]")
    a2.set_ylim(-0.05, 1.05)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def weighting_trials(results: dict, figsize=None):
    """One row per weighting (``results``: label -> :class:`hrc.trial.loop.TrialResult`, same participant
    and seed): S_H and S_R (left) and the commanded v on the MPC ticks on a path (right, protective
    stops and pauses greyed), titled with :func:`smoothness`'s stops per minute and mid share."""
    import matplotlib.pyplot as plt

    _args.mapping(results, "results", "TrialResult")
    for label, res in results.items():
        _args.has(res, f"results[{label!r}]", ("log",), "an hrc.trial.loop.TrialResult")
    n = len(results)
    fig, axs = plt.subplots(n, 2, figsize=figsize or (10, 1.9 * n + 0.6), sharex=True, squeeze=False)
    for (label, res), (a1, a2) in zip(results.items(), axs):
        lg = res.log
        a1.plot(lg["t"], lg["S_H"], color="tab:red", lw=1.2, label="$S_H$")
        a1.plot(lg["t"], lg["S_R"], color="tab:blue", lw=1.2, label="$S_R$")
        a1.set_ylabel("progress")
        a1.set_title(label, fontsize=9, loc="left")
        on = lg["robot_phase"].eq("move") & ~lg["stop"].astype(bool)
        a2.plot(lg["t"], lg["v"].where(on), color="k", lw=1)
        a2.plot(lg["t"], lg["v"].where(~on), color="0.75", lw=1)
        m = smoothness(lg)
        a2.set_title(f"{m['stops_per_min']:.1f} stops/min, {100 * m['mid_share']:.0f} % at 0.05 < v < 0.95",
                     fontsize=9, loc="left")
        a2.set_ylim(-0.05, 1.05)
        a2.set_ylabel("v")
        for a in (a1, a2):
            a.grid(alpha=0.3)
    axs[0, 0].legend(fontsize=8, loc="upper left")
    axs[-1, 0].set_xlabel("t [s]")
    axs[-1, 1].set_xlabel("t [s] (grey: paused, or a protective stop)")
    fig.tight_layout()
    return fig


def plan(res, S_R0: float, S_H, g, ax=None):
    """One MPC plan: the planned v(k) and the predicted S_R(k) against the forecast S_H(k).
    ``res``: an :class:`hrc.nmpc.fallback.MPCResult` (its N inputs ``plan``); ``S_H``, ``g``: N values."""
    import matplotlib.pyplot as plt

    _args.has(res, "res", ("plan",), "an MPC result (hrc.nmpc.fallback.MPCResult)")
    n = len(_args.array(res.plan, "res.plan", 1))
    _checks.number(S_R0, "S_R0")
    _args.array(S_H, "S_H", 1, rows=n, what=f"{n} forecast values, one per planned input")
    _args.array(g, "g", 1, rows=n, what=f"{n} gains, one per planned input")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3))
    k = np.arange(len(res.plan))
    a1.step(k, res.plan, where="post")
    a1.set_xlabel("k")
    a1.set_ylabel("v(k)")
    a1.set_ylim(-0.05, 1.05)
    S_R = S_R0 + np.cumsum(np.asarray(g) * res.plan)
    a2.plot(k + 1, S_R, "o-", label="$S_R$ predicted")
    a2.plot(k + 1, S_H, "k--", label="$S_H$ forecast")
    a2.set_xlabel("k")
    a2.legend()
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def comparison(df):
    """Convexified SCP solve vs the SLSQP reference (:func:`hrc.nmpc.problems.compare_with_nonlinear`):
    the two costs, and the distribution of the relative gap."""
    import matplotlib.pyplot as plt

    _args.table(df, "df", ("J_nlp", "J_cvx", "rel_gap"), "the table of hrc.nmpc.reference.compare_with_nonlinear")
    if len(df) == 0:
        raise ValueError("df is empty: must hold at least one state")

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.5))
    a1.loglog(df.J_nlp, df.J_cvx, ".", alpha=0.7)
    lo, hi = df[["J_nlp", "J_cvx"]].min().min(), df[["J_nlp", "J_cvx"]].max().max()
    a1.plot([lo, hi], [lo, hi], "k--", lw=1)
    a1.set_xlabel("cost, SLSQP (nonlinear eq. 23)")
    a1.set_ylabel("cost, convexified SCP")
    gap = df.rel_gap.to_numpy()
    a2.hist(np.sign(gap) * np.log10(1.0 + np.abs(gap) / 1e-12), bins=30)   # signed, log-like
    ticks = np.array([-1e-4, -1e-6, -1e-8, 0.0, 1e-8, 1e-6, 1e-4])
    a2.set_xticks(np.sign(ticks) * np.log10(1.0 + np.abs(ticks) / 1e-12), [f"{x:.0e}" if x else "0" for x in ticks],
                  fontsize=7)
    a2.set_xlabel("relative gap (J_cvx - J_nlp) / J_nlp")
    a2.set_title(f"< 0: SCP found the lower cost ({int((gap < 0).sum())} of {len(gap)} states)", fontsize=9)
    a2.set_ylabel("states")
    for a in (a1, a2):
        a.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def trust_plan(res, T_min: float, ax=None):
    """Predicted trust T(k) of a trust-MPC plan against T_min (and the slack, if active); ``res``:
    an :class:`hrc.nmpc.fallback.MPCResult` of eq. (23) (``predicted["T"]``, ``slack``)."""
    _args.has(res, "res", ("predicted", "slack"), "an MPC result of eq. (23) (hrc.nmpc.fallback.MPCResult)")
    if not isinstance(res.predicted, dict) or "T" not in res.predicted:
        raise ValueError("res.predicted has no 'T': must be the result of a trust MPC (eq. 23), which predicts T(k)")
    _args.array(res.predicted["T"], 'res.predicted["T"]', 1)
    _checks.number(T_min, "T_min")
    fig, ax = _axes(ax, figsize=(6, 3))
    T = res.predicted["T"]
    ax.plot(np.arange(len(T)), T, "o-", label="T(k) predicted")
    ax.axhline(T_min, color="r", ls="--", label="$T_{min}$")
    if res.slack > 0:
        ax.axhline(T_min - res.slack, color="orange", ls=":", label=f"$T_{{min}} - \\sigma$, σ = {res.slack:.3f}")
    ax.set_xlabel("k")
    ax.set_ylabel("trust")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return fig
