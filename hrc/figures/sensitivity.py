"""Figures of the sensitivity analysis (issue 33, chapter 10's "How much do our choices decide?"):
a tornado of the elementary effects on the key outputs and a map of which factor flips which decision."""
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
    factors sorted by mu* (largest on top). Returns the figure."""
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
        lo = [ee[n].min() if len(ee[n]) else 0.0 for n in order]
        hi = [ee[n].max() if len(ee[n]) else 0.0 for n in order]
        ax.barh(y, np.subtract(hi, lo), left=lo, color="#8fb3d9", edgecolor="k", height=0.6)
        ax.plot([ee[n].mean() if len(ee[n]) else 0.0 for n in order], y, "k.", ms=6)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_yticks(y, order, fontsize=8)
        ax.set_title(TITLES.get(col, col), fontsize=9)
        ax.tick_params(axis="x", labelsize=8)
    for ax in axes.ravel()[len(columns):]:
        ax.set_visible(False)
    fig.supxlabel("change over the factor's whole range (elementary effects: min to max, dot = mean)", fontsize=9)
    fig.tight_layout()
    return fig


def flip_map(design: pd.DataFrame, outputs: pd.DataFrame, ax=None):
    """Decisions (rows) x factors (columns): the share of the factor's Morris steps that flip the
    decision against the paper (0 white: never); the share of the design's points where the decision
    holds is written at the right. Only decisions that flip at least once are drawn."""
    from hrc.study import sensitivity as sens

    _check(design, outputs)
    fl = sens.flips(design, outputs)
    steps = pd.Series([n for _, _, n in sens.steps(design)]).value_counts()
    holds = sens.holds_share(outputs)
    dec = [(r.measure, r.decision) for r in holds.itertuples()
           if ((fl["measure"] == r.measure) & (fl["decision"] == r.decision)).any()]
    factors = list(design.columns)
    M = np.zeros((max(1, len(dec)), len(factors)))
    for i, (m, d) in enumerate(dec):
        g = fl[(fl["measure"] == m) & (fl["decision"] == d)]["factor"].value_counts()
        for j, n in enumerate(factors):
            M[i, j] = g.get(n, 0) / max(1, int(steps.get(n, 0)))
    if ax is None:
        _, ax = plt.subplots(figsize=(1.0 + 0.7 * len(factors), 0.8 + 0.32 * max(1, len(dec))))
    ax.imshow(M, cmap="Reds", vmin=0, vmax=1, aspect="auto")
    ax.set_xticks(range(len(factors)), factors, rotation=40, ha="right", fontsize=8)
    labels = [f"{m}: {d.replace(' significant', '')}" for m, d in dec] or ["no decision flips"]
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    for i, (m, d) in enumerate(dec):
        h = holds[(holds["measure"] == m) & (holds["decision"] == d)]["holds_share"].iloc[0]
        ax.text(len(factors) - 0.4, i, f"holds {h:.0%}", va="center", fontsize=7)
    ax.set_title("share of each factor's Morris steps that flip the decision", fontsize=9)
    return ax
