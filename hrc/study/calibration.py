"""Fitting the questionnaire response model (``hrc.study.response``) to the paper's Section VI-B numbers.

``calibrate`` fits the shipped pooled model: flags for what was shown to the condition means, the
variances to MS_error = MS_condition / F, the Greenhouse-Geisser epsilon and the four spreads, as
the *scored* answers give them (``realised_moments``: rounding and clipping move them).
``calibrate_within`` keeps the earlier "by construction" model; ``effect_decomposition`` splits each
condition's effect into lived experience and flags. The covariance algebra (``latent_covariance``,
``ms_error_of``, ``gg_epsilon_of``) says what a model implies before any answer is drawn.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .. import _checks
from ..conditions import CONDITIONS
from ..stats import load_paper
from .questionnaires import QUESTIONNAIRES
from .response import (
    EXPERIENCE,
    FLAG_CONDITIONS,
    FLAGS,
    ITEM_NOISE,
    POOLED_FLAGS,
    REFIT_COMMAND,
    SHARE_EXPERIENCE,
    SLOPE_FLAG,
    TLX_OFFSETS,
    InstrumentSpec,
    ResponseModel,
    _answer_scores,
    _check_model,
    _design,
    _pooled_raw,
    _raw_index,
    _table,
    draw_scores,
    experience_index,
    feature_scaling,
    features,
    pooled_scaling,
)


def _wide(values: np.ndarray, participant, condition) -> np.ndarray:
    w = pd.DataFrame({"p": np.asarray(participant), "c": np.asarray(condition).astype(str), "v": values})
    return w.pivot(index="p", columns="c", values="v")[list(CONDITIONS)].to_numpy(float)


_CENTER = np.eye(len(CONDITIONS)) - 1.0 / len(CONDITIONS)


def _square(S, name: str = "S") -> np.ndarray:
    """``S`` as a finite k x k float array, k the number of conditions."""
    k = len(CONDITIONS)
    try:
        arr = np.asarray(S, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} = {S!r:.60} is invalid: must be a {k} x {k} matrix of numbers") from None
    if arr.shape != (k, k) or not np.isfinite(arr).all():
        raise ValueError(f"{name} is invalid: must be a finite {k} x {k} matrix (one row and column per "
                         f"condition), got shape {arr.shape}" + ("" if np.isfinite(arr).all() else " with NaN or inf"))
    return arr


def _targets(t) -> dict:
    if not (isinstance(t, dict) and {"mean", "var", "ms_error", "epsilon"} <= set(t)):
        raise ValueError(f"t = {t!r:.60} is invalid: must be paper_targets(...)'s dict (mean, var, ms_error, epsilon)")
    return t


def ms_error_of(S: np.ndarray) -> float:
    """Expected error mean square of a one-way RM-ANOVA whose participants have covariance ``S``."""
    S = _square(S)
    return float(np.trace(_CENTER @ S @ _CENTER) / (len(S) - 1))


def gg_epsilon_of(S: np.ndarray) -> float:
    """Greenhouse-Geisser epsilon of a covariance matrix (double-centred; Box 1954)."""
    S = _square(S)
    D = _CENTER @ S @ _CENTER
    return float(np.trace(D) ** 2 / ((len(S) - 1) * np.trace(D @ D)))


def _slope_column() -> np.ndarray:
    """g: 1 in the conditions where the ``SLOPE_FLAG`` is on, in ``CONDITIONS`` order."""
    return np.array([float(c in FLAG_CONDITIONS[SLOPE_FLAG]) for c in CONDITIONS])


def latent_covariance(gamma: float, R_z: np.ndarray, sigma_u: float, sigma_v: float, tau: np.ndarray,
                      item_var: float) -> np.ndarray:
    """Covariance over conditions of one participant's scores (before rounding and clipping):
    gamma^2 R_z + sd(u)^2 J + sd(v)^2 g g^T + diag(tau^2) + item_var I, g the ``SLOPE_FLAG`` column."""
    for name, value in (("gamma", gamma), ("sigma_u", sigma_u), ("sigma_v", sigma_v), ("item_var", item_var)):
        _checks.nonnegative(value, name)
    R_z, tau = _square(R_z, "R_z"), _checks.vector(tau, len(CONDITIONS), "tau", nonneg=True)
    g, k = _slope_column(), len(CONDITIONS)
    return (gamma ** 2 * R_z + sigma_u ** 2 * np.ones((k, k)) + sigma_v ** 2 * np.outer(g, g)
            + np.diag(np.asarray(tau, float) ** 2) + item_var * np.eye(k))


def paper_targets(paper: dict, name: str) -> dict:
    """Targets of one instrument from the paper: condition means; within-condition variances from the
    printed spread read as SE (SD^2 = n SE^2); MS_error = MS_condition / F; the GG epsilon."""
    name = _checks.choice(name, "name", tuple(QUESTIONNAIRES))
    if not (isinstance(paper, dict) and name in paper.get("measures", {}) and "n_participants" in paper):
        raise ValueError(f"paper is invalid: must be hrc.stats.load_paper()'s dict, with measures[{name!r}]")
    m = paper["measures"][name]
    n, k = paper["n_participants"], len(CONDITIONS)
    mu = np.array([m["mean"][c] for c in CONDITIONS], float)
    se = np.array([m["spread_printed_as_SD"][c] for c in CONDITIONS], float)
    ms_cond = n * ((mu - mu.mean()) ** 2).sum() / (k - 1)
    return {"mean": mu, "var": n * se ** 2, "ms_error": ms_cond / m["F"], "epsilon": float(m["gg_epsilon"])}


def fit_variances(t: dict, gamma: float, R_z: np.ndarray, item_var: float) -> dict:
    """sd(u), sd(v) and the per-condition tau of ``latent_covariance`` from the paper's second moments.

    tau_c^2 = var_c - (everything else on the diagonal), clipped at 0; (sd(u), sd(v)) solve
    MS_error(S) = target and epsilon(S) = target in least squares (relative residuals; scipy
    ``least_squares`` on log-variances). So the per-condition variances match wherever tau_c > 0;
    where tau_c = 0 the model varies more than the paper in that condition, because F and epsilon
    come first (and where both cannot be met, the fit is a compromise between them). ``fit`` holds
    the moments reached (``var``: the model's variance per condition).
    """
    from scipy.optimize import least_squares

    t, R_z = _targets(t), _square(R_z, "R_z")
    g = _slope_column()

    def build(x):
        su2, sv2 = np.exp(x)
        tau2 = np.maximum(t["var"] - gamma ** 2 * np.diag(R_z) - su2 - sv2 * g - item_var, 0.0)
        return latent_covariance(gamma, R_z, math.sqrt(su2), math.sqrt(sv2), np.sqrt(tau2), item_var), tau2

    def resid(x):
        S, _ = build(x)
        return [ms_error_of(S) / t["ms_error"] - 1.0, gg_epsilon_of(S) / t["epsilon"] - 1.0]

    v0 = float(t["var"].mean())
    r = least_squares(resid, np.log([0.2 * v0, 0.2 * v0]), bounds=(np.log(1e-12 * v0), np.log(10 * v0)),
                      xtol=1e-14, ftol=1e-14, gtol=1e-14)
    S, tau2 = build(r.x)
    return {"sigma_u": float(math.exp(r.x[0] / 2)), "sigma_v": float(math.exp(r.x[1] / 2)),
            "tau": dict(zip(CONDITIONS, map(float, np.sqrt(tau2)))),
            "fit": {"ms_error": ms_error_of(S), "epsilon": gg_epsilon_of(S),
                    "var": dict(zip(CONDITIONS, map(float, np.diag(S))))}}


def _calibration_table(study_features: pd.DataFrame, share: float):
    """(features, participant, condition) of a balanced study table, for either calibration."""
    _checks.number(share, "share", "must lie in [0, 1)", lambda x: 0 <= x < 1)
    feat = features(_table(study_features, "study_features", ("participant", "condition")))
    part = study_features["participant"].to_numpy()
    cond = study_features["condition"].astype(str).to_numpy()
    counts = pd.crosstab(part, cond)
    if list(counts.columns) != list(CONDITIONS) or not (counts.to_numpy() == 1).all():
        raise ValueError("calibrate needs a balanced table: every participant once in each of C1..C4")
    return feat, part, cond


def calibrate_within(study_features: pd.DataFrame, paper: dict | None = None, share: float = SHARE_EXPERIENCE,
                     refine: int = 6, seed: int = 12345) -> ResponseModel:
    """The "by construction" response model (kept for comparison with :func:`calibrate`).

    Experience is standardised *within* each condition, so nothing a controller does can move a
    condition mean: the flags autonomy (C2-C4), display (C3, C4) and faces (C4) carry every
    condition effect, and four coefficients meet the paper's four means exactly.

    ``study_features`` holds ``participant``, ``condition`` and the trial measures (a balanced study
    table). Per instrument the latent score of participant i in condition c is
        eta = b0 + b_A autonomy + b_D display + b_F faces + gamma z_ic + u_i + v_i g_c + tau_c e_ic,
    z the experience index (sd 1 within each condition), u a participant effect, v a participant
    slope on the ``SLOPE_FLAG`` column g. gamma^2 = ``share`` x the paper's mean within-condition
    variance; the variances (``fit_variances``) match the paper's MS_error = MS_condition / F and
    its Greenhouse-Geisser epsilon, and its per-condition spreads as far as those leave room;
    (b0, b_A, b_D, b_F) solve the four condition-mean equations (exact). ``refine`` passes of simulated answers correct the means
    for rounding and clipping at the scale ends.
    """
    paper = load_paper() if paper is None else paper
    feat, part, cond = _calibration_table(study_features, share)
    scaling = feature_scaling(feat, cond)
    X = _design(feat)
    ci = np.array([CONDITIONS.index(c) for c in cond])
    model = {"kind": "within", "command": REFIT_COMMAND, "share_experience": share, "slope_flag": SLOPE_FLAG,
             "flags": list(FLAGS), "scaling": scaling,
             "experience_weights": EXPERIENCE, "item_noise": ITEM_NOISE, "tlx_offsets": list(TLX_OFFSETS),
             "instruments": {}}
    for name, ins in QUESTIONNAIRES.items():
        t = paper_targets(paper, name)
        raw = _raw_index(feat, name, cond, scaling)
        z_sd = {c: float(raw[cond == c].std(ddof=0)) for c in CONDITIONS}
        z = experience_index(feat, name, cond, scaling, z_sd)
        Zw = _wide(z, part, cond)
        R_z = np.cov(Zw, rowvar=False, ddof=0)
        gamma = math.sqrt(share * t["var"].mean())
        item_var = (ITEM_NOISE[name] ** 2 + ins.step ** 2 / 12) / ins.n_items
        spec = {"gamma": gamma, "z_sd": z_sd, **fit_variances(t, gamma, R_z, item_var)}
        Xbar = np.array([X[ci == j].mean(0) for j in range(len(CONDITIONS))])
        target = t["mean"].copy()
        for it in range(refine + 1):
            beta = np.linalg.lstsq(Xbar, target, rcond=None)[0]      # z has mean 0 in every condition
            spec["beta"] = dict(zip(("intercept",) + FLAGS, map(float, beta)))
            if it == refine:
                break
            # simulated means (many fresh draws on the same features) vs the paper: shift the targets
            trial_model = ResponseModel(**{**model, "instruments": {name: InstrumentSpec(**spec)}})
            sims = np.stack([_answer_scores(name, trial_model, feat, part, cond, np.random.default_rng([seed, it, r]))[0]
                             for r in range(40)])
            got = np.array([sims[:, ci == j].mean() for j in range(len(CONDITIONS))])
            target = target + (t["mean"] - got)
        model["instruments"][name] = spec
    return ResponseModel.from_dict(model)


def fit_pooled_variances(t: dict, gamma: float, R_z: np.ndarray, item_var: float, start: dict | None = None) -> dict:
    """sd(u), sd(v) and the per-condition tau of ``latent_covariance`` from six of the paper's second
    moments: MS_error (through F), the Greenhouse-Geisser epsilon and the four within-condition
    variances (scipy ``least_squares`` on log-variances, relative residuals, those of MS_error and
    epsilon weighted by ``PRIORITY``; six coefficients for six targets, met exactly where the bounds
    allow, a compromise where they do not). ``start`` (a previous result) warm-starts the search.
    ``fit`` holds the moments reached on the latent scale (``var``: the model's variance per condition)."""
    from scipy.optimize import least_squares

    t, R_z = _targets(t), _square(R_z, "R_z")
    _checks.nonnegative(gamma, "gamma")
    _checks.nonnegative(item_var, "item_var")
    k, g = len(CONDITIONS), _slope_column()
    base, J, G = gamma ** 2 * R_z + item_var * np.eye(k), np.ones((k, k)), np.outer(g, g)
    var_t = np.asarray(t["var"], float)

    def cov(x):
        e = np.exp(x)
        return base + e[0] * J + e[1] * G + np.diag(e[2:])

    def resid(x):
        D = _CENTER @ cov(x) @ _CENTER
        tr = np.trace(D)
        return np.concatenate([[PRIORITY * (tr / (k - 1) / t["ms_error"] - 1.0),
                                PRIORITY * (tr ** 2 / ((k - 1) * np.sum(D * D)) / t["epsilon"] - 1.0)],
                               np.diag(cov(x)) / var_t - 1.0])

    v0 = float(np.mean(var_t))
    lo, hi = np.log(1e-6 * v0), np.log(10 * v0)        # sd 0.001 of the spread counts as none
    if start is None:
        x0 = np.log([0.3 * v0, 0.2 * v0] + [0.3 * v0] * k)
    else:
        x0 = np.log(np.maximum([start["sigma_u"] ** 2, start["sigma_v"] ** 2]
                               + [start["tau"][c] ** 2 for c in CONDITIONS], 1e-6 * v0))
        x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    r = least_squares(resid, x0, bounds=(lo, hi), xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200)
    S = cov(r.x)
    su2, sv2 = np.exp(r.x[:2])
    return {"sigma_u": float(math.sqrt(su2)), "sigma_v": float(math.sqrt(sv2)),
            "tau": dict(zip(CONDITIONS, map(float, np.sqrt(np.exp(r.x[2:]))))),
            "fit": {"ms_error": ms_error_of(S), "epsilon": gg_epsilon_of(S),
                    "var": dict(zip(CONDITIONS, map(float, np.diag(S))))}}


PRIORITY = 10.0
"""Weight of the MS_error (F) and epsilon residuals against each variance's in
:func:`fit_pooled_variances` (chosen: the paper's tests are decided by F and epsilon, so where the
model cannot meet all six moments the spreads give way first; with 3 the shipped study's median
epsilons missed the paper's by up to 0.04, with 10 by under 0.01, the spreads still in the paper's order)."""
REFINE_DRAWS = 100
"""Answer draws per refinement pass of :func:`calibrate` (chosen: the mean MS_error of 100 draws has
a relative Monte Carlo error near 2 %, below the 5-10 % the rounding and clipping move it)."""


def realised_moments(name: str, model: ResponseModel, feat: pd.DataFrame, part, cond, rng: np.random.Generator,
                     n_draws: int = REFINE_DRAWS) -> dict:
    """What a model's *scored* answers do (rounded, clipped, scored like the instrument), over
    ``n_draws`` fresh draws on the same trials: the condition means and within-condition variances
    (mean over draws), MS_error (mean), and the F and Greenhouse-Geisser epsilon (medians), the
    quantities the paper prints. The latent moments of ``fit`` are what the model aims at before
    rounding and clipping; these are what its answers give."""
    from ..stats import decisions_batch

    sc = draw_scores(name, model, feat, part, cond, rng, n_draws)
    order = np.lexsort((np.asarray(cond).astype(str), np.asarray(part).astype(str)))
    n = len(np.unique(np.asarray(part).astype(str)))
    Y = sc[:, order].reshape(n_draws, n, len(CONDITIONS))
    dec = decisions_batch(Y)
    return {"mean": Y.mean(axis=(0, 1)), "var": Y.var(axis=1, ddof=1).mean(axis=0),
            "ms_error": float(dec["ms_error"].mean()), "F": float(np.median(dec["F"])),
            "epsilon": float(np.median(dec["epsilon"]))}


def calibrate(study_features: pd.DataFrame, paper: dict | None = None, share: float = SHARE_EXPERIENCE,
              refine: int = 8, seed: int = 12345, feat: pd.DataFrame | None = None) -> ResponseModel:
    """Fit the pooled response model to the paper's Section VI-B numbers (the shipped model).

    Per instrument the latent score of participant i in condition c is
        eta = b0 + b_D display + b_F faces + gamma z_ic + u_i + v_i g_c + tau_c e_ic,
    z the experience index standardised on the *pooled* table (one set of fixed feature weights,
    ``EXPERIENCE``, across all conditions), so what a controller does to the trials moves the
    condition means. gamma^2 = ``share`` x the paper's mean within-condition variance (chosen, not
    fitted). Fitted: (b0, b_D, b_F) to the four condition means by least squares (three
    coefficients for four means, so C1 against C2 is a test of the lived experience), and
    (sd u, sd v, tau_C1..C4) to MS_error = MS_condition / F, epsilon and the four within-condition
    variances (``fit_pooled_variances``): nine coefficients for ten targets.

    The targets are the paper's numbers, which are numbers of *scored* answers; rounding to the
    scale's grid and clipping at its ends shrink the variances of the latent scale (most where a
    mean is near a scale end, as trust and usability in C4). So ``refine`` passes draw
    ``REFINE_DRAWS`` answer sets of the model (``realised_moments``) and move the latent targets by
    what the answers miss: the means by the difference, the variances and MS_error by the ratio of
    the latent fit to the realised value, epsilon by the difference of the latent and the median
    realised epsilon. ``refine=0`` fits the latent scale only. Each instrument's ``mean_fit`` holds
    the model's condition means beside the paper's, and ``fit["realised"]`` what its answers give
    (means, variances, mean MS_error, median F and epsilon over fresh draws) beside the latent fit.

    ``feat`` (optional) replaces ``features(study_features)``: the null models of
    ``hrc.study.power.decision_classes`` fit on the features with the lived experience removed.
    """
    paper = load_paper() if paper is None else paper
    feat0, part, cond = _calibration_table(study_features, share)
    if feat is not None:
        feat = _table(feat, "feat", tuple(feat0.columns))
        if len(feat) != len(feat0):
            raise ValueError(f"feat is invalid: must hold one row per row of study_features ({len(feat0)})")
    feat = feat0 if feat is None else feat
    scaling = pooled_scaling(feat)
    flags = np.array([[float(c in FLAG_CONDITIONS[f]) for f in POOLED_FLAGS] for c in CONDITIONS])
    Xbar = np.column_stack([np.ones(len(CONDITIONS)), flags])
    model = {"kind": "pooled", "command": REFIT_COMMAND, "share_experience": share, "slope_flag": SLOPE_FLAG,
             "flags": list(POOLED_FLAGS), "scaling": scaling, "experience_weights": EXPERIENCE,
             "item_noise": ITEM_NOISE, "tlx_offsets": list(TLX_OFFSETS), "instruments": {}}
    for name, ins in QUESTIONNAIRES.items():
        t = paper_targets(paper, name)
        raw = _pooled_raw(feat, name, scaling)
        z_sd = float(raw.std(ddof=0))
        Zw = _wide(raw / z_sd if z_sd > 0 else np.zeros(len(feat)), part, cond)
        R_z, zbar = np.cov(Zw, rowvar=False, ddof=0), Zw.mean(axis=0)
        gamma = math.sqrt(share * t["var"].mean())
        item_var = (ITEM_NOISE[name] ** 2 + ins.step ** 2 / 12) / ins.n_items
        aim = {**t, "mean": t["mean"].copy(), "var": t["var"].copy()}
        spec = None                                     # the first pass starts cold, the next from the last
        for it in range(refine + 1):
            spec = {"gamma": gamma, "z_sd": z_sd,
                    **fit_pooled_variances(aim, gamma, R_z, item_var, start=spec)}
            beta = np.linalg.lstsq(Xbar, aim["mean"] - gamma * zbar, rcond=None)[0]
            spec["beta"] = dict(zip(("intercept",) + POOLED_FLAGS, map(float, beta)))
            trial_model = ResponseModel(**{**model, "instruments": {name: InstrumentSpec(**spec)}})
            got = realised_moments(name, trial_model, feat, part, cond, np.random.default_rng([seed, it]))
            if it == refine:
                break
            lat = spec["fit"]
            aim["mean"] = aim["mean"] + (t["mean"] - got["mean"])
            aim["var"] = t["var"] * np.array([lat["var"][c] for c in CONDITIONS]) / got["var"]
            aim["ms_error"] = t["ms_error"] * lat["ms_error"] / got["ms_error"]
            aim["epsilon"] = float(np.clip(t["epsilon"] + lat["epsilon"] - got["epsilon"],
                                           1.0 / (len(CONDITIONS) - 1) + 1e-3, 1.0))
        spec["fit"]["realised"] = {"mean": dict(zip(CONDITIONS, map(float, got["mean"]))),
                                   "var": dict(zip(CONDITIONS, map(float, got["var"]))),
                                   **{q: got[q] for q in ("ms_error", "F", "epsilon")}}
        spec["mean_fit"] = {"paper": dict(zip(CONDITIONS, map(float, t["mean"]))),
                            "model": dict(zip(CONDITIONS, map(float, got["mean"]))),
                            "experience": dict(zip(CONDITIONS, map(float, gamma * zbar)))}
        model["instruments"][name] = spec
    return ResponseModel.from_dict(model)


def effect_decomposition(model: ResponseModel, study_df: pd.DataFrame) -> pd.DataFrame:
    """Each condition's effect against C1 in a pooled model, split into lived experience (one
    column per feature: gamma / z_sd * w_f * (mean_f,c - mean_f,C1) / sd_f) and the flags
    (b_f * change of flag f), beside the paper's effect. Latent scale, before rounding."""
    model = _check_model(model)
    if model.kind != "pooled":
        raise ValueError("effect_decomposition needs a pooled model (hrc.study.calibration.calibrate)")
    feat = features(study_df)
    cond = study_df["condition"].astype(str).to_numpy()
    means = pd.DataFrame({f: feat[f].to_numpy(float) for f in feat.columns}).groupby(cond).mean()
    paper = load_paper()
    rows = []
    for name, spec in model.instruments.items():
        pm = paper["measures"][name]["mean"]
        for c in CONDITIONS[1:]:
            row = {"instrument": name, "condition": c, "paper": pm[c] - pm[CONDITIONS[0]]}
            exp_total = 0.0
            for f in sorted({g for ws in EXPERIENCE.values() for g in ws}):
                w = EXPERIENCE[name].get(f, 0.0)
                mu, sd = model.scaling[f]
                part = (spec.gamma / spec.z_sd * w * (means.loc[c, f] - means.loc[CONDITIONS[0], f]) / sd
                        if sd > 0 and spec.z_sd > 0 else 0.0)
                row[f"exp: {f}"] = float(part)
                exp_total += part
            fl = sum(spec.beta[f] * (float(c in FLAG_CONDITIONS[f]) - float(CONDITIONS[0] in FLAG_CONDITIONS[f]))
                     for f in model.flags)
            row.update({"experience": float(exp_total), "flags": float(fl), "model": float(exp_total + fl)})
            rows.append(row)
    return pd.DataFrame(rows)
