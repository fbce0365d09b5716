"""Chapter 10's checker: the repeated-measures F and the Greenhouse-Geisser epsilon.

The cases, hints and diagnoses of this checker; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import numpy as np

from .core import Case, Result, compare_parts, run_cases

__all__ = ["check_rm_anova"]


def check_rm_anova(fn) -> Result:
    """Chapter 10: ``fn(Y)`` returns (F, epsilon) for a participants x conditions array Y: the
    one-way repeated-measures F from sums of squares and the Greenhouse-Geisser epsilon.
    Reference: :func:`hrc.stats.rm_anova_numpy` and :func:`hrc.stats.gg_epsilon_numpy`."""
    from ... import stats

    rng = np.random.default_rng(2010)
    cases = []

    def add(name, Y, hint=""):
        Y = np.asarray(Y, dtype=float)
        cases.append(Case(name, (Y,), (stats.rm_anova_numpy(Y)["F"], stats.gg_epsilon_numpy(Y)), hint))

    def table(n, k, effect, subject_sd, noise_sd):
        return (np.asarray(effect, float)[None, :] + rng.normal(0, subject_sd, (n, 1))
                + rng.normal(0, noise_sd, (n, k)))

    eps_hint = ("epsilon = tr(S_c)^2 / ((k - 1) tr(S_c^2)), S_c = C S C the double-centred covariance of the "
                "columns (np.cov(Y, rowvar=False)), C = I - 1/k.")
    add("20 participants x 4 conditions", table(20, 4, [3.0, 3.4, 3.1, 3.9], 0.8, 0.5),
        {"F": "F = (SS_cond / (k - 1)) / (SS_error / ((n - 1)(k - 1))), "
              "SS_error = SS_total - SS_cond - SS_subject.", "epsilon": eps_hint})
    add("2 conditions (epsilon = 1)", table(12, 2, [1.0, 1.5], 0.5, 0.4),
        {"epsilon": "with k = 2 there is one contrast, so epsilon is exactly 1.", None: ""})
    Y_het = table(20, 4, [0.0, 0.2, 0.4, 0.6], 0.3, 0.2)
    Y_het[:, 3] += rng.normal(0, 1.5, 20)                    # one condition far noisier: sphericity fails
    add("unequal variances (epsilon < 1)", Y_het, {"epsilon": eps_hint, None: ""})
    add("5 participants x 4 conditions", table(5, 4, [2.0, 2.5, 2.2, 3.0], 1.0, 0.6),
        {"F": "the error degrees of freedom are (n - 1)(k - 1), not n (k - 1).", "epsilon": eps_hint})
    add("large subject effects", table(15, 3, [10.0, 10.5, 11.0], 5.0, 0.5),
        {"F": "the subject sum of squares k sum_i (mean_i - grand mean)^2 is removed from the error.",
         "epsilon": eps_hint})
    return run_cases("RM-ANOVA F and Greenhouse-Geisser epsilon (chapter 10)", "hrc.stats", fn, cases,
                     compare_parts(("F", "epsilon"), rtol=1e-8, atol=1e-12))
