"""Figures of the sensitivity analysis (chapter 10's "How much do our choices decide?"): a tornado of
the elementary effects on the key outputs and a map of which factor flips which decision."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

TITLES = {"F|velocity": "velocity F", "F|assembly_time": "assembly time F", "mean|v_avg|C2": "C2 mean v_avg",
          "mean|assembly_time_s|C3": "C3 mean assembly time (s)",
          "share|workload|Bonferroni C1-C2 significant": "workload C1-C2 pair: agree share",
          "share|trust|omnibus significant": "trust omnibus: agree share"}


def _check(design, outputs) -> None:
    if not (isinstance(design, pd.DataFrame) and isinstance(outputs, pd.DataFrame) and len(design) == len(outputs)
            and len(design) > 0):
        raise ValueError("design and outputs must be DataFrames with one row per point (hrc.study.sensitivity.run_sensitivity "
                         "or load_shipped)")


def tornado(design: pd.DataFrame, outputs: pd.DataFrame, columns=None, ncols: int = 3):
    """One panel per output of ``columns`` (default ``hrc.sensitivity.key_outputs()``): per factor a bar
    from the smallest to the largest elementary effect over the trajectories (the output's change when
    the factor moves over its whole range, in the output's unit), a dot at their mean (Morris' mu);
    factors sorted by mu* (largest on top). A factor whose effects are all equal has a bar of no width,
    drawn as a tick. Every panel shows zero (a vertical line) and a margin around the data, so a panel
    whose effects are all alike is not drawn on its frame. Returns the figure."""
    from hrc.study import sensitivity as sens

    _check(design, outputs)
    columns = sens.key_outputs() if columns is None else list(columns)
    columns = [c for c in columns if c in outputs.columns]
    if not columns:
        raise ValueError("columns name no output of the run")
    nrows = -(-len(columns) // ncols)
    fig, axes = plt.subplots(nrows, min(ncols, len(columns)), figsize=(4.3 * min(ncols, len(columns)), 2.9 * nrows),
                             squeeze=False)
    for ax, col in zip(axes.ravel(), columns):
        ee = sens.elementary_effects(design, outputs[col].to_numpy(float))
        order = sorted(ee, key=lambda n: np.mean(np.abs(ee[n])) if len(ee[n]) else 0.0)
        y = np.arange(len(order))
        lo = np.array([ee[n].min() if len(ee[n]) else 0.0 for n in order])
        hi = np.array([ee[n].max() if len(ee[n]) else 0.0 for n in order])
        mu = np.array([ee[n].mean() if len(ee[n]) else 0.0 for n in order])
        ax.axvline(0.0, color="k", lw=0.8, zorder=1)
        ax.barh(y, hi - lo, left=lo, color="#8fb3d9", edgecolor="k", height=0.6, zorder=2)
        flat = np.isclose(hi, lo, rtol=1e-12, atol=0.0)
        if flat.any():                                    # no width: all of the factor's effects are equal
            ax.plot(lo[flat], y[flat], "|", color="#1f4e79", ms=11, mew=2, zorder=3)
        ax.plot(mu, y, "k.", ms=6, zorder=4)
        left, right = min(0.0, float(lo.min())), max(0.0, float(hi.max()))
        span = right - left
        if not np.isfinite(span) or span == 0.0:
            span = max(abs(left), abs(right), 1.0)
        ax.set_xlim(left - 0.1 * span, right + 0.1 * span)
        ax.set_ylim(-0.7, len(order) - 0.3)
        ax.set_yticks(y, order, fontsize=8)
        ax.set_title(TITLES.get(col, col), fontsize=9)
        ax.tick_params(axis="x", labelsize=8)
        ax.xaxis.set_major_locator(plt.MaxNLocator(5))
    for ax in axes.ravel()[len(columns):]:
        ax.set_visible(False)
    fig.supxlabel("change over the factor's whole range (elementary effects: bar min to max, tick = all equal, "
                  "dot = mean; line at 0)", fontsize=9)
    fig.tight_layout()
    return fig


def flip_map(design: pd.DataFrame, outputs: pd.DataFrame, ax=None):
    """Decisions (rows) x factors (columns): the share of the factor's Morris steps that flip the
    decision against the paper (white: never; the colour bar gives the scale), with ``k/m`` (k of the
    factor's m steps) written in every cell that flips; the share of the design's points where the
    decision holds is in the decision's label. Only decisions that flip at least once are drawn."""
    from hrc.study import sensitivity as sens

    _check(design, outputs)
    fl = sens.flips(design, outputs)
    steps = pd.Series([n for _, _, n in sens.steps(design)]).value_counts()
    holds = sens.holds_share(outputs)
    dec = [(r.measure, r.decision) for r in holds.itertuples()
           if ((fl["measure"] == r.measure) & (fl["decision"] == r.decision)).any()]
    factors = list(design.columns)
    K = np.zeros((max(1, len(dec)), len(factors)), dtype=int)
    m = np.array([max(1, int(steps.get(n, 0))) for n in factors])
    for i, (meas, d) in enumerate(dec):
        g = fl[(fl["measure"] == meas) & (fl["decision"] == d)]["factor"].value_counts()
        for j, n in enumerate(factors):
            K[i, j] = int(g.get(n, 0))
    M = K / m
    if ax is None:
        _, ax = plt.subplots(figsize=(2.2 + 0.7 * len(factors), 0.9 + 0.32 * max(1, len(dec))))
    im = ax.imshow(M, cmap="Reds", vmin=0, vmax=1, aspect="auto")
    for i in range(len(dec)):
        for j in range(len(factors)):
            if K[i, j]:
                ax.text(j, i, f"{K[i, j]}/{m[j]}", ha="center", va="center", fontsize=7,
                        color="white" if M[i, j] > 0.6 else "black")
    ax.set_xticks(range(len(factors)), factors, rotation=40, ha="right", fontsize=8)
    share = {(meas, d): holds[(holds["measure"] == meas) & (holds["decision"] == d)]["holds_share"].iloc[0]
             for meas, d in dec}
    labels = [f"{meas}: {d.replace(' significant', '')} (holds at {share[meas, d]:.0%} of points)" for meas, d in dec] \
        or ["no decision flips"]
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    cb = ax.figure.colorbar(im, ax=ax, fraction=0.04, pad=0.03)
    cb.set_label("share of the factor's steps that flip it", fontsize=8)
    cb.ax.tick_params(labelsize=7)
    ax.set_title("which factor's Morris steps flip which decision (k of the factor's m steps)", fontsize=9)
    return ax
