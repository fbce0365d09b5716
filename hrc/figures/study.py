"""Figures of the study chapter (Fig. 12 and the power curve); plotting code lives here so notebooks show only the idea."""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .. import stats
from . import _args

PANELS = (("workload", "workload (raw NASA-TLX)"), ("trust", "trust (Jian et al., 1-7)"),
          ("usability", "usability (IBM CSUQ, 1-7)"), ("velocity", "robot average velocity v_avg"),
          ("assembly_time", "assembly time (s)"))


def fig12(study_df: pd.DataFrame, paper: dict | None = None, show_paper: bool = True):
    """Fig. 12 reproduced: five panels, condition means with 95 % CIs (t, per condition), a bar with an
    asterisk over every pair Bonferroni-significant in the package's analysis; the paper's means
    (hollow diamonds, +- 1.96 x its printed spread read as SE) beside them where printed."""
    paper = stats.load_paper() if paper is None and show_paper else paper
    items = [(stats.MEASURES[name], title, name) for name, title in PANELS]
    return condition_panels(study_df, items, paper if show_paper else None, label="package")


def condition_panels(df: pd.DataFrame, items, paper: dict | None = None, label: str = "package"):
    """One panel per ``(column, title, paper measure or None)`` of ``items``, in the style of Fig. 12:
    condition means (bars labelled ``label``) with t-based 95 % CIs, a bar and an asterisk over every
    Bonferroni-significant pair, and the paper's means where ``paper`` prints them."""
    fig, axes = plt.subplots(1, len(items), figsize=(3.2 * len(items), 3.6), squeeze=False)
    x = np.arange(len(stats.CONDITIONS))
    for ax, (col, title, pname) in zip(axes[0], items):
        s = stats.condition_summary(df, col)
        ax.bar(x, s["mean"], color="#8fb3d9", edgecolor="k", width=0.6, label=label)
        ax.errorbar(x, s["mean"], yerr=[s["mean"] - s["ci95_low"], s["ci95_high"] - s["mean"]],
                    fmt="none", ecolor="k", capsize=4)
        paper_top = None
        if paper is not None and pname is not None:
            paper_top = _paper_means(ax, paper["measures"][pname])
        _significance_bars(ax, s, stats.posthoc(df, col))
        if paper_top is not None:                          # the paper's bars are not clipped either
            lo, hi = ax.get_ylim()
            ax.set_ylim(top=max(hi, paper_top + 0.03 * (paper_top - lo)))
        ax.set_xticks(x, stats.CONDITIONS)
        ax.set_title(title, fontsize=10)
    axes[0][0].legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    return fig


def _paper_means(ax, pm: dict) -> float | None:
    """Draw the paper's means with +- 1.96 x their spread; return the highest point drawn."""
    top = None
    for j, c in enumerate(stats.CONDITIONS):
        m, se = pm["mean"].get(c), pm["spread_printed_as_SD"].get(c)
        if m is not None:
            ax.errorbar(j + 0.22, m, yerr=1.96 * se, fmt="D", mfc="white", mec="C3", ecolor="C3",
                        capsize=3, ms=5, label="paper" if j == 0 else None)
            top = m + 1.96 * se if top is None else max(top, m + 1.96 * se)
    return top


def _significance_bars(ax, s: pd.DataFrame, ph: pd.DataFrame) -> None:
    top = float(s["ci95_high"].max())
    span = max(top - min(0.0, float(s["ci95_low"].min())), 1e-9)
    h = top + 0.06 * span
    for r in ph[ph["significant"]].itertuples():
        i, j = stats.CONDITIONS.index(r.A), stats.CONDITIONS.index(r.B)
        ax.plot([i, i, j, j], [h, h + 0.02 * span, h + 0.02 * span, h], "k", lw=1)
        ax.text((i + j) / 2, h + 0.02 * span, "*", ha="center", va="bottom", fontsize=12)
        h += 0.09 * span
    ax.set_ylim(top=max(h, top) + 0.05 * span)


def power_plot(pc: pd.DataFrame, ax=None):
    """Power curves: chance that each omnibus test is significant against n participants
    (``pc``: the DataFrame of :func:`hrc.study.power.power_curve`, a column ``n`` and one per measure)."""
    _args.table(pc, "pc", ("n",), "a power curve (hrc.study.power.power_curve)")
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 3.8))
    for name, _ in PANELS:
        if name in pc.columns:
            ax.plot(pc["n"], pc[name], "o-", label=name)
    ax.axhline(0.8, ls="--", c="gray", lw=1)
    ax.axvline(20, ls=":", c="gray", lw=1)
    ax.set(xlabel="participants n", ylabel="P(significant at 0.05)", ylim=(-0.02, 1.02))
    ax.legend(fontsize=8)
    return ax
