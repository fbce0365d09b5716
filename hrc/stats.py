"""Statistics of the user study (Section VI-B): one-way repeated-measures ANOVA per measure.

For each measure the paper runs a one-way RM-ANOVA over the four conditions, tests sphericity
with Mauchly's test, applies the Greenhouse–Geisser correction when sphericity is violated,
reports partial eta squared and Bonferroni-adjusted paired t-tests. This module does the same
with pingouin, cross-checks the uncorrected F with statsmodels ``AnovaRM`` and carries a plain
numpy version of every statistic (sums of squares, GG epsilon, Mauchly's W) for the tests.

Input is a tidy table: one row per participant x condition with columns ``participant``,
``condition`` (``"C1"``..``"C4"``) and one column per measure. Everything is validated up
front: a bad table raises ``ValueError`` naming the rule, never a traceback from pingouin.
"""
from __future__ import annotations

import importlib.resources
import itertools
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as _sps

from . import _checks
from .conditions import CONDITIONS  # C1 manual, C2 pHRI, C3 pHRI + trust, C4 + emotion (hrc.conditions)

MEASURES = {
    "workload": "workload_tlx",
    "trust": "trust_jian",
    "usability": "usability_ibm",
    "velocity": "v_avg",
    "assembly_time": "assembly_time_s",
}
"""The five dependent variables of Section V-B: name -> column of the study table."""

SUBJECTIVE = ("workload", "trust", "usability")
"""The questionnaire measures, whose condition means, F and epsilon the response model is fitted to."""
CALIBRATED_DECISIONS = ("omnibus significant", "sphericity violated")
"""Decisions of a questionnaire measure that are targets of the response model's fit: the omnibus
test (means and MS_error through F) and Mauchly's test (epsilon). The questionnaires' post-hoc pairs
are not targets, but whether one *emerges* from the simulation or is *fitted* (given by the targets
and the flags without any lived experience) takes a null model: ``hrc.study.power.decision_classes``.
The objective measures' decisions (physics) are counted apart."""
DECISION_GROUPS = ("calibrated", "questionnaire pair", "physics")
"""The groups of :func:`decision_group`, as the scoreboard counts them."""

ALPHA = 0.05
ASSETS = Path(str(importlib.resources.files("hrc") / "assets"))
"""The data the package ships (``hrc/assets/``, package data of the wheel; the checkout's top-level
``assets`` links to it). Read and written as a plain folder: pip installs packages unzipped."""
SUBJECT, WITHIN = "participant", "condition"


# --------------------------------------------------------------------------- validation
def wide(df: pd.DataFrame, dv: str) -> pd.DataFrame:
    """Validate a tidy table for measure ``dv`` and return it wide (participants x conditions).

    Rules: a DataFrame with columns ``participant``, ``condition`` and ``dv``; conditions among
    C1..C4 (at least 2 of them); ``dv`` numeric and finite; at least 2 participants; every
    participant has every condition exactly once (balanced).
    """
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"df must be a pandas DataFrame, got {type(df).__name__}")
    if not (isinstance(dv, str) and dv):
        raise ValueError(f"dv = {dv!r} is invalid: must be the name of a measure column (a string)")
    missing = [c for c in (SUBJECT, WITHIN, dv) if c not in df.columns]
    if missing:
        raise ValueError(f"df is missing column(s) {missing}; need '{SUBJECT}', '{WITHIN}' and the measure '{dv}'")
    unknown = sorted(set(map(str, df[WITHIN].unique())) - set(CONDITIONS))
    if unknown:
        raise ValueError(f"condition has unknown value(s) {unknown}: must be one of {list(CONDITIONS)}")
    try:
        vals = pd.to_numeric(df[dv], errors="raise").astype(float)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"measure '{dv}' must be numeric: {exc}") from None
    bad = ~np.isfinite(vals.to_numpy())
    if bad.any():
        who = df.loc[bad, [SUBJECT, WITHIN]].astype(str).agg("/".join, axis=1).tolist()
        raise ValueError(f"measure '{dv}' has NaN or infinite values (participant/condition: {who[:5]}"
                         f"{' ...' if len(who) > 5 else ''}); drop or impute them first")
    d = df[[SUBJECT, WITHIN]].copy()
    d["_v"] = vals.to_numpy()
    dup = d.duplicated([SUBJECT, WITHIN])
    if dup.any():
        who = d.loc[dup, [SUBJECT, WITHIN]].astype(str).agg("/".join, axis=1).tolist()
        raise ValueError(f"unbalanced table: participant/condition pair(s) {who[:5]} appear more than once")
    n = d[SUBJECT].nunique()
    if n < 2:
        raise ValueError(f"need at least 2 participants for a repeated-measures ANOVA, got {n}")
    levels = [c for c in CONDITIONS if c in set(d[WITHIN])]
    if len(levels) < 2:
        raise ValueError(f"need at least 2 conditions, got {levels}")
    w = d.pivot(index=SUBJECT, columns=WITHIN, values="_v").reindex(columns=levels)
    if w.isna().any().any():
        gaps = [f"{w.index[int(p)]}/{levels[int(c)]}" for p, c in zip(*np.where(w.isna().to_numpy()))]
        raise ValueError(f"unbalanced table: every participant needs every condition {levels}; "
                         f"missing participant/condition {gaps[:5]}{' ...' if len(gaps) > 5 else ''}")
    check_Y(w.to_numpy(), f"measure '{dv}'")
    return w


def check_Y(Y, what: str = "Y") -> np.ndarray:
    """``Y`` as a finite participants x conditions array (n >= 2, k >= 2) whose error term is not
    zero: if every participant's scores differ from the others' by the same amount in every
    condition, the F test is undefined (0/0 or x/0), so it is refused rather than reported."""
    raw = np.asarray(Y)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"{what} is invalid: must be a participants x conditions array of real numbers, not "
                         f"{raw.dtype.kind == 'b' and 'bools' or 'text or objects'}")
    Y = np.asarray(raw, float)
    if Y.ndim != 2 or Y.shape[0] < 2 or Y.shape[1] < 2:
        raise ValueError(f"{what} must be a participants x conditions array with at least 2 of each, "
                         f"got shape {Y.shape}")
    if not np.isfinite(Y).all():
        raise ValueError(f"{what} has NaN or infinite values")
    resid = Y - Y.mean(axis=1, keepdims=True) - Y.mean(axis=0, keepdims=True) + Y.mean()
    scale = max(float(((Y - Y.mean()) ** 2).sum()), float(np.abs(Y).max()) ** 2 * Y.size, 1e-300)
    if not (resid ** 2).sum() > 1e-24 * scale:          # relative to the data's size: round-off is not variance
        raise ValueError(f"{what} has no error variance (participants x conditions is additive, or "
                         "constant): the repeated-measures F test is undefined")
    return Y


# --------------------------------------------------------------------------- numpy reference
def rm_anova_numpy(Y: np.ndarray) -> dict:
    """One-way RM-ANOVA from sums of squares; ``Y`` is participants x conditions.

    SS_total = SS_condition + SS_subject + SS_error; F = (SS_cond / (k-1)) / (SS_err / ((n-1)(k-1)));
    partial eta squared = SS_cond / (SS_cond + SS_err).
    """
    return _rm_anova(check_Y(Y))


def _rm_anova(Y: np.ndarray) -> dict:
    n, k = Y.shape
    g = Y.mean()
    ss_cond = n * ((Y.mean(axis=0) - g) ** 2).sum()
    ss_subj = k * ((Y.mean(axis=1) - g) ** 2).sum()
    ss_tot = ((Y - g) ** 2).sum()
    ss_err = ss_tot - ss_cond - ss_subj
    df1, df2 = k - 1, (n - 1) * (k - 1)
    F = (ss_cond / df1) / (ss_err / df2)
    return {"SS_condition": ss_cond, "SS_subject": ss_subj, "SS_error": ss_err, "df1": df1, "df2": df2,
            "F": F, "p_unc": float(_sps.f.sf(F, df1, df2)), "eta2p": ss_cond / (ss_cond + ss_err)}


def gg_epsilon_numpy(Y: np.ndarray) -> float:
    """Greenhouse–Geisser epsilon from the double-centred covariance matrix S_c = C S C:
    eps = tr(S_c)^2 / ((k-1) tr(S_c^2)), between 1/(k-1) and 1."""
    return _gg_epsilon(check_Y(Y))


def _gg_epsilon(Y: np.ndarray) -> float:
    k = Y.shape[1]
    S = np.cov(Y, rowvar=False)
    C = np.eye(k) - np.full((k, k), 1.0 / k)
    Sc = C @ S @ C
    return float(np.trace(Sc) ** 2 / ((k - 1) * np.trace(Sc @ Sc)))


def mauchly_numpy(Y: np.ndarray) -> dict:
    """Mauchly's sphericity test with orthonormal contrasts M: W = det(M'SM) / (tr(M'SM)/p)^p,
    chi2 = -(n-1) (1 - (2p^2+p+2)/(6p(n-1))) ln W with p = k-1 and p(p+1)/2 - 1 degrees of freedom."""
    return _mauchly(check_Y(Y))


def _mauchly(Y: np.ndarray) -> dict:
    n, k = Y.shape
    p = k - 1
    Q, _ = np.linalg.qr(np.eye(k) - np.full((k, k), 1.0 / k))
    M = Q[:, :p]                          # orthonormal basis of the contrasts (columns sum to 0)
    T = M.T @ np.cov(Y, rowvar=False) @ M
    W = float(np.linalg.det(T) / (np.trace(T) / p) ** p)
    f = 1 - (2 * p * p + p + 2) / (6 * p * (n - 1))
    chi2 = float(-(n - 1) * f * math.log(W)) if W > 0 else math.inf
    dof = p * (p + 1) // 2 - 1
    p1 = float(_sps.chi2.sf(chi2, dof))
    # second-order (Anderson) correction as in R's mauchly.test and pingouin (R puts k in the 3k term)
    w2 = (p + 2) * (p - 1) * (p - 2) * (2 * p**3 + 6 * p**2 + 3 * k + 2) / (288 * ((n - 1) * p * f) ** 2)
    p2 = p1 + w2 * (float(_sps.chi2.sf(chi2, dof + 4)) - p1)
    return {"W": W, "chi2": chi2, "dof": dof, "p": p1, "p_second_order": p2}


def _alpha(alpha) -> float:
    """A significance level: a real number in (0, 1) (numpy floats accepted; bools, strings refused)."""
    return _checks.number(alpha, "alpha", "a significance level must lie in (0, 1)", lambda x: 0 < x < 1)


def decisions_numpy(Y: np.ndarray, alpha: float = ALPHA, conditions=CONDITIONS) -> dict:
    """The paper's decisions from a participants x conditions array, in numpy (tested equal to
    :func:`rm_anova` / :func:`posthoc`): ``sphericity_violated`` (Mauchly p, second order, < alpha),
    ``significant`` (GG-corrected p when violated or untestable, else uncorrected, < alpha) and ``pairs``:
    {(A, B): Bonferroni-adjusted paired t-test p < alpha} in :func:`all_pairs` order."""
    alpha = _alpha(alpha)
    Y = check_Y(Y)                                 # once; the pieces below take it as checked
    n, k = Y.shape
    if isinstance(conditions, (str, bytes)) or not hasattr(conditions, "__len__") or len(conditions) != k:
        raise ValueError(f"conditions = {conditions!r} is invalid: must name the {k} columns of Y, one each")
    r = _rm_anova(Y)
    testable = n > k - 1
    violated = bool(k > 2 and testable and _mauchly(Y)["p_second_order"] < alpha)
    p = r["p_unc"]
    if violated or (k > 2 and not testable):    # untestable sphericity: corrected, as in rm_anova
        eps = _gg_epsilon(Y)
        p = float(_sps.f.sf(r["F"], r["df1"] * eps, r["df2"] * eps))
    pairs, m = {}, k * (k - 1) // 2
    for i, j in itertools.combinations(range(k), 2):
        d = Y[:, i] - Y[:, j]
        if np.ptp(d) <= 1e-12 * max(1.0, float(np.abs(d).max())):   # zero variance: undefined, not significant
            pairs[(conditions[i], conditions[j])] = False            # (as posthoc decides it)
            continue
        t = d.mean() / (d.std(ddof=1) / math.sqrt(n))
        pairs[(conditions[i], conditions[j])] = bool(min(1.0, m * 2 * _sps.t.sf(abs(t), n - 1)) < alpha)
    return {"sphericity_violated": violated, "significant": bool(p < alpha), "pairs": pairs}


def decisions_batch(Ys, alpha: float = ALPHA) -> dict:
    """:func:`decisions_numpy` for a stack of tables at once: ``Ys`` is draws x participants x
    conditions (n >= 2, k >= 2). Returns arrays over the draws:
    ``F``, ``eta2p``, ``ms_error``, ``epsilon`` (GG), ``sphericity_violated``, ``significant`` and
    ``pairs`` (draws x pairs, :func:`all_pairs` order), decided exactly as ``decisions_numpy``
    decides one table (tested equal). Vectorised for the null-model scoreboard's hundreds of draws."""
    alpha = _alpha(alpha)
    try:
        Y = np.asarray(Ys, float)
    except (TypeError, ValueError):
        raise ValueError(f"Ys = {_checks.short(Ys)} is invalid: must be a draws x participants x conditions "
                         "array of numbers") from None
    if Y.ndim != 3 or Y.shape[0] < 1 or Y.shape[1] < 2 or Y.shape[2] < 2 or not np.isfinite(Y).all():
        raise ValueError(f"Ys is invalid: must be a finite draws x participants x conditions array with at least "
                         f"2 participants and 2 conditions, got shape {Y.shape}")
    D, n, k = Y.shape
    g = Y.mean(axis=(1, 2), keepdims=True)
    ss_cond = n * ((Y.mean(axis=1, keepdims=True) - g) ** 2).sum(axis=(1, 2))
    ss_subj = k * ((Y.mean(axis=2, keepdims=True) - g) ** 2).sum(axis=(1, 2))
    ss_err = ((Y - g) ** 2).sum(axis=(1, 2)) - ss_cond - ss_subj
    if not (ss_err > 0).all():
        raise ValueError("Ys is invalid: a table has no error variance (the F test is undefined)")
    df1, df2 = k - 1, (n - 1) * (k - 1)
    F = (ss_cond / df1) / (ss_err / df2)
    Yc = Y - Y.mean(axis=1, keepdims=True)
    S = np.einsum("dni,dnj->dij", Yc, Yc) / (n - 1)
    C = np.eye(k) - np.full((k, k), 1.0 / k)
    Sc = C @ S @ C
    tr = np.trace(Sc, axis1=1, axis2=2)
    eps = tr ** 2 / ((k - 1) * np.einsum("dij,dji->d", Sc, Sc))
    testable = n > k - 1
    if k > 2 and testable:
        p = k - 1
        Q, _ = np.linalg.qr(C)
        M = Q[:, :p]
        T = M.T @ S @ M
        W = np.linalg.det(T) / (np.trace(T, axis1=1, axis2=2) / p) ** p
        f = 1 - (2 * p * p + p + 2) / (6 * p * (n - 1))
        with np.errstate(divide="ignore"):
            chi2 = np.where(W > 0, -(n - 1) * f * np.log(np.where(W > 0, W, 1.0)), np.inf)
        dof = p * (p + 1) // 2 - 1
        p1 = _sps.chi2.sf(chi2, dof)
        w2 = (p + 2) * (p - 1) * (p - 2) * (2 * p**3 + 6 * p**2 + 3 * k + 2) / (288 * ((n - 1) * p * f) ** 2)
        violated = (p1 + w2 * (_sps.chi2.sf(chi2, dof + 4) - p1)) < alpha
    else:                                   # k = 2: spherical; n <= k - 1: untestable, corrected (as rm_anova)
        violated = np.zeros(D, bool)
    correct = violated | (k > 2 and not testable)
    p_f = np.where(correct, _sps.f.sf(F, df1 * eps, df2 * eps), _sps.f.sf(F, df1, df2))
    pairs = []
    m = k * (k - 1) // 2
    for i, j in itertools.combinations(range(k), 2):
        d = Y[:, :, i] - Y[:, :, j]
        sd, mu = d.std(axis=1, ddof=1), d.mean(axis=1)
        flat = np.ptp(d, axis=1) <= 1e-12 * np.maximum(1.0, np.abs(d).max(axis=1))   # undefined: not significant
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(flat, 0.0, mu / (sd / math.sqrt(n)))
        pairs.append(np.minimum(1.0, m * 2 * _sps.t.sf(np.abs(t), n - 1)) < alpha)
    return {"F": F, "eta2p": ss_cond / (ss_cond + ss_err), "ms_error": ss_err / df2, "epsilon": eps,
            "sphericity_violated": violated, "significant": p_f < alpha, "pairs": np.column_stack(pairs)}


# --------------------------------------------------------------------------- the pipeline
def rm_anova(df: pd.DataFrame, dv: str, alpha: float = ALPHA) -> dict:
    """One-way RM-ANOVA of measure ``dv`` over condition (pingouin), Section VI-B.

    Returns F, df1, df2, p_unc, eta2p (partial), Mauchly's W, chi2, its df and p (pingouin's, with
    R's second-order term; ``mauchly_p_first_order`` is the plain chi2 tail SPSS prints), the GG epsilon,
    the GG-corrected df and p, ``sphericity_violated`` (Mauchly p < alpha), ``sphericity_testable``
    (False with n <= k - 1 participants, when Mauchly's test is undefined), ``correction`` (the one
    that applies: ``"greenhouse-geisser"`` when violated or untestable, the cautious choice, else
    ``"none"``), ``p`` (the p that applies) and ``significant`` (p < alpha).
    """
    import pingouin as pg

    alpha = _alpha(alpha)

    w = wide(df, dv)
    n, k = w.shape
    long = w.reset_index().melt(id_vars=SUBJECT, var_name=WITHIN, value_name=dv)
    aov = pg.rm_anova(data=long, dv=dv, within=WITHIN, subject=SUBJECT, correction=True,
                      detailed=False, effsize="np2").iloc[0]
    F, df1, df2 = float(aov["F"]), float(aov["ddof1"]), float(aov["ddof2"])
    eps = float(pg.epsilon(long, dv=dv, within=WITHIN, subject=SUBJECT, correction="gg"))
    testable = k > 2 and n > k - 1       # Mauchly needs a non-singular contrast covariance
    if testable:
        sph = pg.sphericity(long, dv=dv, within=WITHIN, subject=SUBJECT)
        W, chi2, dof, p_sph = float(sph.W), float(sph.chi2), int(sph.dof), float(sph.pval)
        violated = bool(p_sph < alpha)
    else:                                # k = 2: sphericity holds trivially; n <= k-1: untestable
        W, chi2, dof, p_sph, violated = None, None, None, None, False
    p_unc = float(aov["p_unc"])
    p_gg = float(_sps.f.sf(F, df1 * eps, df2 * eps))
    correct = violated or (k > 2 and not testable)
    p = p_gg if correct else p_unc
    return {"measure": dv, "n": n, "k": k, "F": F, "df1": df1, "df2": df2, "p_unc": p_unc,
            "eta2p": float(aov["np2"]), "mauchly_W": W, "mauchly_chi2": chi2, "mauchly_df": dof,
            "mauchly_p": p_sph, "mauchly_p_first_order": None if chi2 is None else float(_sps.chi2.sf(chi2, dof)),
            "sphericity_violated": violated, "sphericity_testable": testable or k == 2, "gg_epsilon": eps,
            "df1_gg": df1 * eps, "df2_gg": df2 * eps, "p_gg": p_gg,
            "correction": "greenhouse-geisser" if correct else "none", "p": p,
            "df1_applied": df1 * eps if correct else df1, "df2_applied": df2 * eps if correct else df2,
            "significant": bool(p < alpha)}


def eta2p_from_F(F: float, df1: float, df2: float) -> float:
    """Partial eta squared from a reported F: eta2p = F df1 / (F df1 + df2) (any df, corrected or not)."""
    F = _checks.number(F, "F", "must be a finite number >= 0", lambda x: x >= 0)
    df1 = _checks.positive(df1, "df1")
    df2 = _checks.positive(df2, "df2")
    return F * df1 / (F * df1 + df2)


def implied_mean_correlation(means, ses, F: float, n: int) -> float:
    """How much one participant's results go together across conditions, read off a printed table.

    An RM-ANOVA's error mean square is the mean variance minus the mean covariance between
    conditions (MS_error = tr(C S C) / (k - 1)), and MS_error = MS_condition / F. So the condition
    means, their standard errors (SD^2 = n SE^2) and F give the mean covariance; divided by the mean
    variance it is the mean correlation across conditions (1: a person's rank is the same in every
    condition; 0: each condition reshuffles them).
    """
    mu, se = _checks.vector(means, np.size(means), "means"), _checks.vector(ses, np.size(ses), "ses")
    if mu.ndim != 1 or mu.shape != se.shape or len(mu) < 2:
        raise ValueError(f"means and ses have lengths {mu.size} and {se.size}: they must be 1-D of the same "
                         "length >= 2 (one per condition)")
    if not (np.isfinite(mu).all() and np.isfinite(se).all() and (se > 0).all()):
        raise ValueError("means and ses must be finite, ses > 0 (a missing condition must be filled in)")
    _checks.integer(n, "n", 2)
    F = _checks.positive(F, "F")
    k = len(mu)
    ms_error = n * ((mu - mu.mean()) ** 2).sum() / (k - 1) / F
    var = float(np.mean(n * se ** 2))
    return float((var - ms_error) / var)


def posthoc(df: pd.DataFrame, dv: str, alpha: float = ALPHA) -> pd.DataFrame:
    """Bonferroni-adjusted paired t-tests between every pair of conditions (pingouin ``pairwise_tests``).

    Columns A, B, mean_A, mean_B, T, dof, p_unc, p_bonf, significant (p_bonf < alpha).
    A pair whose paired differences are the same for every participant (zero variance, where the t
    formula gives T = +-inf and p = 0) is reported as undefined: T, p_unc and p_bonf NaN, not
    significant (no spread, so no test; ``hrc analyze`` reports it the same way).
    """
    alpha = _alpha(alpha)
    import warnings

    import pingouin as pg

    w = wide(df, dv)
    long = w.reset_index().melt(id_vars=SUBJECT, var_name=WITHIN, value_name=dv)
    with warnings.catch_warnings():        # pingouin's "x and y are equals" and the t formula's division by 0
        warnings.filterwarnings("ignore", "x and y are equals", UserWarning)
        warnings.filterwarnings("ignore", category=RuntimeWarning)
        pt = pg.pairwise_tests(data=long, dv=dv, within=WITHIN, subject=SUBJECT, padjust="bonf")
    means = w.mean()
    out = pd.DataFrame({"A": pt["A"].astype(str), "B": pt["B"].astype(str)})
    out["mean_A"] = out["A"].map(means).astype(float)
    out["mean_B"] = out["B"].map(means).astype(float)
    out["T"] = pt["T"].astype(float).to_numpy()
    out["dof"] = pt["dof"].astype(float).to_numpy()
    out["p_unc"] = pt["p_unc"].astype(float).to_numpy()
    out["p_bonf"] = pt["p_corr"].astype(float).to_numpy()
    for i, (a, b) in enumerate(zip(out["A"], out["B"])):
        d = (w[a] - w[b]).to_numpy(float)
        if np.ptp(d) <= 1e-12 * max(1.0, float(np.abs(d).max())):
            out.loc[i, ["T", "p_unc", "p_bonf"]] = np.nan
    out["significant"] = out["p_bonf"] < alpha           # NaN < alpha is False
    return out.reset_index(drop=True)


def condition_summary(df: pd.DataFrame, dv: str) -> pd.DataFrame:
    """Per condition: n, mean, SD, SE = SD / sqrt(n), and the t-based 95 % CI of the mean (Fig. 12)."""
    w = wide(df, dv)
    n = w.shape[0]
    m, sd = w.mean(), w.std(ddof=1)
    se = sd / math.sqrt(n)
    t = _sps.t.ppf(0.975, n - 1)
    return pd.DataFrame({"n": n, "mean": m, "sd": sd, "se": se, "ci95_low": m - t * se,
                         "ci95_high": m + t * se}).rename_axis("condition")


def anova_rm_statsmodels(df: pd.DataFrame, dv: str) -> dict:
    """Cross-check: statsmodels ``AnovaRM`` (uncorrected F, df and p)."""
    from statsmodels.stats.anova import AnovaRM

    w = wide(df, dv)
    long = w.reset_index().melt(id_vars=SUBJECT, var_name=WITHIN, value_name=dv)
    t = AnovaRM(long, depvar=dv, subject=SUBJECT, within=[WITHIN]).fit().anova_table.iloc[0]
    return {"F": float(t["F Value"]), "df1": float(t["Num DF"]), "df2": float(t["Den DF"]),
            "p_unc": float(t["Pr > F"])}


def anova_table(study_df: pd.DataFrame, measures: dict | None = None, alpha: float = ALPHA) -> pd.DataFrame:
    """``rm_anova`` for every measure, one row each (written as ``anova.csv``)."""
    alpha = _alpha(alpha)
    measures = MEASURES if measures is None else measures
    if not isinstance(measures, dict) or not measures:
        raise ValueError(f"measures = {measures!r:.80} is invalid: must be a non-empty dict {{name: column}}")
    rows = []
    for name, col in measures.items():
        r = rm_anova(study_df, col, alpha=alpha)
        rows.append({"name": name, **r})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- against the paper
def load_paper(path: str | Path | None = None) -> dict:
    """The paper's Section VI-B numbers (``hrc/assets/paper_results.json``)."""
    path = ASSETS / "paper_results.json" if path is None else Path(path)
    if not path.is_file():
        raise ValueError(f"path = {str(path)!r} is invalid: no such file (the paper's numbers, JSON)")
    with open(path) as fh:
        try:
            return json.load(fh)
        except ValueError as err:
            raise ValueError(f"path = {str(path)!r} is invalid: not JSON ({err})") from None


load_paper_results = load_paper


def _pair(a: str, b: str) -> tuple:
    return tuple(sorted((a, b)))


def reproduction_table(study_df: pd.DataFrame, paper: dict | None = None, alpha: float = ALPHA) -> pd.DataFrame:
    """Paper beside package for every number of Section VI-B, with a verdict per test.

    Columns: measure, quantity, paper, package, test (True for a decision: omnibus significance,
    sphericity, each Bonferroni pair, and for v_avg the 'mean within paper mean +- 2 spread' check),
    agree (same decision; None for plain numbers), group ('calibrated', 'questionnaire pair' or
    'physics' for a decision, see :func:`decision_group`). The paper's 'SD' is set beside the package's SE
    (see the notes in the JSON); the paper's Mauchly df is the printed 2, the package's is 5.
    """
    alpha = _alpha(alpha)
    if not isinstance(study_df, pd.DataFrame):
        raise ValueError(f"study_df must be a pandas DataFrame, got {type(study_df).__name__}")
    paper = load_paper() if paper is None else paper
    if not (isinstance(paper, dict) and isinstance(paper.get("measures"), dict)):
        raise ValueError(f"paper = {paper!r:.80} is invalid: must be a dict with 'measures' (hrc.stats.load_paper())")
    rows: list[dict] = []

    def add(measure, quantity, pv, kv, test=False, agree=None):
        group = decision_group(measure, quantity) if test else ""
        rows.append({"measure": measure, "quantity": quantity, "paper": pv, "package": kv,
                     "test": test, "agree": agree, "group": group})

    for name, spec in paper["measures"].items():
        col = spec["column"]
        if col not in study_df.columns:
            raise ValueError(f"study_df has no column '{col}' for measure '{name}'")
        a = rm_anova(study_df, col, alpha=alpha)
        s = condition_summary(study_df, col)
        ph = posthoc(study_df, col, alpha=alpha)
        for c in s.index:
            pm, psd = spec["mean"].get(c), spec["spread_printed_as_SD"].get(c)
            add(name, f"mean {c}", pm, float(s.loc[c, "mean"]))
            add(name, f"spread {c} (paper 'SD' vs package SE)", psd, float(s.loc[c, "se"]))
            if name == "velocity" and pm is not None and psd is not None:
                ok = abs(float(s.loc[c, "mean"]) - pm) <= 2 * psd
                add(name, f"mean {c} within paper mean +- 2 spread", f"[{pm - 2 * psd:.3f}, {pm + 2 * psd:.3f}]",
                    float(s.loc[c, "mean"]), True, bool(ok))
        add(name, "F", spec["F"], a["F"])
        add(name, "df1 (applied)", spec["df1"], a["df1_applied"])
        add(name, "df2 (applied)", spec["df2"], a["df2_applied"])
        add(name, "p (applied)", spec["p"], a["p"])
        add(name, "eta2p", spec["eta2p"], a["eta2p"])
        add(name, "Mauchly chi2", spec["mauchly_chi2"], a["mauchly_chi2"])
        add(name, "Mauchly df (paper prints 2; 4 levels give 5)", spec["mauchly_df_printed"], a["mauchly_df"])
        add(name, "Mauchly p", spec["mauchly_p"], a["mauchly_p"])
        add(name, "GG epsilon", spec["gg_epsilon"], a["gg_epsilon"])
        add(name, "omnibus significant", spec["significant"], a["significant"], True,
            bool(spec["significant"]) == a["significant"])
        add(name, "sphericity violated", spec["sphericity_violated"], a["sphericity_violated"], True,
            bool(spec["sphericity_violated"]) == a["sphericity_violated"])
        sig_paper = {_pair(*p) for p in spec["bonferroni_pairs"]}
        for _, r in ph.iterrows():
            pr = _pair(r["A"], r["B"])
            ps = pr in sig_paper
            add(name, f"Bonferroni {pr[0]}-{pr[1]} significant", ps, bool(r["significant"]), True,
                ps == bool(r["significant"]))
    return pd.DataFrame(rows)


def decision_group(measure: str, quantity: str) -> str:
    """'calibrated' for a questionnaire's omnibus and sphericity decisions (targets of the response
    model's fit), 'questionnaire pair' for its Bonferroni pairs (fitted or emergent: the null model
    of ``hrc.study.power.decision_classes`` says which), 'physics' for every decision about an objective
    measure (velocity, assembly time), which comes from the simulation."""
    if not (isinstance(measure, str) and isinstance(quantity, str)):
        raise ValueError(f"measure = {measure!r}, quantity = {quantity!r} are invalid: must be strings")
    if measure not in SUBJECTIVE:
        return "physics"
    return "calibrated" if quantity in CALIBRATED_DECISIONS else "questionnaire pair"


def scoreboard(table: pd.DataFrame) -> pd.DataFrame:
    """Decisions agreeing with the paper, per group of :func:`decision_group` and in all (which of
    the questionnaire pairs are emergent: ``hrc.study.power.class_counts``)."""
    t = _decisions(table, ("test", "group", "agree"))
    rows = []
    for g in DECISION_GROUPS:
        sub = t[t["group"] == g]
        rows.append({"group": g, "decisions": len(sub), "agree": int(sub["agree"].sum())})
    rows.append({"group": "all", "decisions": len(t), "agree": int(t["agree"].sum())})
    return pd.DataFrame(rows).set_index("group")


def verdicts(table: pd.DataFrame) -> pd.DataFrame:
    """Per measure: number of tests, how many agree with the paper, and the ones that do not."""
    t = _decisions(table, ("test", "measure", "quantity", "agree"))
    out = []
    for m, g in t.groupby("measure", sort=False):
        out.append({"measure": m, "tests": len(g), "agree": int(g["agree"].sum()),
                    "disagree": "; ".join(g.loc[~g["agree"].astype(bool), "quantity"]) or "-"})
    return pd.DataFrame(out).set_index("measure")


def _decisions(table, columns) -> pd.DataFrame:
    """The decision rows of a :func:`reproduction_table` (checked: a DataFrame with ``columns``)."""
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"table must be a pandas DataFrame (hrc.stats.reproduction_table), got {type(table).__name__}")
    missing = [c for c in columns if c not in table.columns]
    if missing:
        raise ValueError(f"table is missing column(s) {missing} of a reproduction table")
    return table[table["test"].astype(bool)]


def _fmt(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return f"{v:.3g}" if abs(v) < 1e-3 and v != 0 else f"{v:.3f}"
    return str(v)


def to_markdown(table: pd.DataFrame) -> str:
    """A reproduction (or any) table as GitHub markdown; verdicts shown as 'same' / 'DIFFERENT'."""
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"table must be a pandas DataFrame, got {type(table).__name__}")
    t = table.copy()
    if "agree" in t.columns:
        t["agree"] = [("" if not te else ("same" if a else "DIFFERENT"))
                      for te, a in zip(t.get("test", [True] * len(t)), t["agree"])]
        t = t.rename(columns={"agree": "verdict"}).drop(columns=[c for c in ("test",) if c in t.columns])
    cols = list(t.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(["---"] * len(cols)) + "|"]
    for _, r in t.iterrows():
        lines.append("| " + " | ".join(_fmt(r[c]) for c in cols) + " |")
    return "\n".join(lines) + "\n"


def all_pairs(conditions=CONDITIONS) -> list[tuple]:
    """The k(k-1)/2 unordered condition pairs, in pingouin's order (at least 2 distinct conditions)."""
    if isinstance(conditions, (str, bytes)) or not hasattr(conditions, "__iter__"):
        raise ValueError(f"conditions = {conditions!r} is invalid: must be a sequence of condition names")
    conditions = tuple(conditions)
    if len(conditions) < 2 or len(set(conditions)) != len(conditions):
        raise ValueError(f"conditions = {conditions!r} is invalid: need at least 2 distinct conditions")
    return list(itertools.combinations(conditions, 2))
