"""The synthetic within-subject study of Section V: design, questionnaires, response model, ``run_study``.

What is simulated and what is modelled:
- objective measures (v_avg, assembly time, waiting, desynchronisation, stops, computed trust)
  come from running the closed loop (``hrc.trial.run_trial``) for every participant x condition;
  they are never drawn from, or calibrated to, the paper's numbers (one scale aside: the
  speed ``v_phys`` behind the normalised v = 1 was chosen so that a typical worker's C2 robot
  runs near the paper's 0.5, because the paper gives v only normalised);
- questionnaire answers come from a response model: item answers driven by what the participant
  lived through in that trial (an experience index on the pooled table, ``calibrate``), flags for
  what was shown (display, faces), participant effects and noise, rounded and clipped to each
  instrument's scale and scored like the instrument. Its coefficients are fitted to the paper's
  condition means, F, GG epsilon and mean spread, and shipped in ``assets/response_model.json``;
  ``REFIT_COMMAND`` refits them; ``calibrate_within`` keeps the earlier "by construction" model;
  ``agreement_rates`` says how often each of the paper's decisions survives a fresh draw.

Design: each participant does a training block (trust reports -> identified a, b, c of eq. (20)
and T_min, used by the C3/C4 controllers), then C1..C4 in the order of a Williams balanced Latin
square (or a fixed order, for comparison), practising along the way (``hrc.human.Human.practice``).
"""
from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import itertools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from . import _checks, conditions
from .conditions import CONDITIONS
from .params import DEFAULT, Params
from .stats import ASSETS, load_paper

MODEL_PATH = ASSETS / "response_model.json"
STUDY_PATH = ASSETS / "study_default.csv"
REFIT_COMMAND = ("python -m hrc calibrate --save-study assets/study_default.csv "
                 "--save-fixed assets/study_fixed_order.csv")
FIXED_PATH = ASSETS / "study_fixed_order.csv"
N_TRAINING = DEFAULT.task.n_training
"""Products in the training block (``TaskParams.n_training``, 64: the population's median error of
the identified b and c is then about a quarter of b and c; chapter 06 shows the curve)."""
ORDERS = ("williams", "fixed")
"""Condition orders of ``run_study``: the paper's counterbalanced Williams square, or C1, C2, C3, C4
for everybody (the bias counterbalancing prevents, for comparison)."""


# --------------------------------------------------------------------------- design
def williams_square(k: int = 4) -> list[list[int]]:
    """Williams balanced Latin square for an even number ``k`` of conditions.

    Row 0 is 0, 1, k-1, 2, k-2, ...; row i adds i (mod k). Every condition appears once per
    position and every ordered pair of conditions is adjacent exactly once, so first-order
    carry-over effects are balanced.
    """
    if not (isinstance(k, (int, np.integer)) and k >= 2 and k % 2 == 0):
        raise ValueError(f"k = {k!r} is invalid: Williams' single square needs an even k >= 2")
    first, lo, hi = [0], 1, k - 1
    while len(first) < k:
        first.append(lo)
        lo += 1
        if len(first) < k:
            first.append(hi)
            hi -= 1
    return [[(c + i) % k for c in first] for i in range(k)]


def condition_orders(n_participants: int) -> list[tuple[str, ...]]:
    """Condition order of each participant: row ``i mod 4`` of the Williams square."""
    sq = williams_square(len(CONDITIONS))
    return [tuple(CONDITIONS[c] for c in sq[i % len(sq)]) for i in range(n_participants)]


# --------------------------------------------------------------------------- questionnaires
@dataclass(frozen=True)
class Instrument:
    """A questionnaire: ``n_items`` answers on ``lo..hi`` in steps of ``step``; ``reverse`` lists
    the 1-based items scored reversed (lo + hi - x); the score is the mean of the scored items."""

    name: str
    column: str
    n_items: int
    lo: float
    hi: float
    step: float
    reverse: tuple = ()
    items: tuple = ()
    note: str = ""

    def score(self, answers) -> np.ndarray:
        """Score answers of shape (..., n_items); checks range and grid."""
        a = np.asarray(answers, float)
        if a.ndim == 0 or a.shape[-1] != self.n_items:
            raise ValueError(f"answers for {self.name} must have {self.n_items} items in the last axis, got {a.shape}")
        if not np.isfinite(a).all() or a.min() < self.lo or a.max() > self.hi:
            raise ValueError(f"answers for {self.name} must be finite and lie in [{self.lo}, {self.hi}]")
        if not np.allclose((a - self.lo) / self.step, np.rint((a - self.lo) / self.step)):
            raise ValueError(f"answers for {self.name} must lie on the grid {self.lo}, {self.lo + self.step}, ...")
        a = a.copy()
        if self.reverse:
            idx = np.array(self.reverse) - 1
            a[..., idx] = self.lo + self.hi - a[..., idx]
        return a.mean(axis=-1)


QUESTIONNAIRES = {
    "workload": Instrument(
        "NASA-TLX (raw)", "workload_tlx", 6, 0, 100, 5, (),
        ("mental demand", "physical demand", "temporal demand", "performance", "effort", "frustration"),
        "Hart & Staveland (1988). Six subscales on 21 marks, 0-100 in steps of 5; 'performance' is anchored "
        "good (0) to poor (100), so no item is reversed. Raw TLX = unweighted mean of the six (the weighted "
        "TLX multiplies each by its tally in 15 pairwise comparisons; the paper does not say which it used). "
        "The paper's '5-100' is the same scale with its lowest mark counted as 5."),
    "trust": Instrument(
        "Trust in automation (Jian et al. 2000)", "trust_jian", 12, 1, 7, 1, (1, 2, 3, 4, 5),
        ("deceptive", "underhanded", "suspicious of intent", "wary", "harmful outcome", "confident",
         "provides security", "has integrity", "dependable", "reliable", "can trust", "familiar"),
        "12 items on 1-7; items 1-5 are distrust items and are reverse-scored (8 - x); score = mean of 12."),
    "usability": Instrument(
        "IBM CSUQ satisfaction (Lewis 1995)", "usability_ibm", 19, 1, 7, 1, (),
        tuple(f"item {i}" for i in range(1, 20)),
        "19 items on 1-7, anchored here 1 = strongly disagree ... 7 = strongly agree (Lewis' original runs "
        "the other way; the paper's means rise with usability); score = mean of 19."),
}


# --------------------------------------------------------------------------- response model
FLAG_CONDITIONS = {"autonomy": conditions.where(lambda c: c.autonomous),
                   "display": conditions.where(lambda c: c.shows_trust),
                   "faces": conditions.where(lambda c: c.faces)}
FLAGS = tuple(FLAG_CONDITIONS)
"""What the participant saw: the robot sets its own speed (C2-C4), the performance/trust display
(C3, C4), the robot's faces (C4)."""

EXPERIENCE = {
    "workload": {"wheel_changes": 1.0, "rms_sync": 1.0, "wait_human": 0.5, "safety_stops": 0.5},
    "trust": {"mean_trust": 1.0, "safety_stops": -0.5, "rms_sync": -0.5, "worried_seen": -0.5},
    "usability": {"wheel_changes": -1.0, "wait_human": -0.5, "wait_robot": -0.5, "rms_sync": -0.5,
                  "safety_stops": -0.5},
}
"""Fixed signs and weights (chosen) of the standardised trial features in each instrument's
'lived experience' index z: more adjusting, waiting, desynchronisation and stops -> more
workload, less usability; higher computed trust -> more reported trust."""

ITEM_NOISE = {"workload": 12.0, "trust": 0.8, "usability": 0.7}
"""Item-level answer noise SD (chosen: about an eighth of each scale's range)."""
TLX_OFFSETS = (5.0, -15.0, 5.0, 0.0, 5.0, 0.0)
"""Subscale offsets of NASA-TLX (chosen: bench assembly is light physical work); they sum to 0."""
SHARE_EXPERIENCE = 0.25
"""Share of the paper's within-condition variance explained by the experience index (chosen)."""
SLOPE_FLAG = "display"
"""The flag with a per-participant random slope (chosen): people differ in how much the trust and
performance display and the trust-aware robot of C3/C4 matter to them (Section VI-C credits the
display for the rise in trust). It is what lets the model reach the paper's Greenhouse-Geisser
epsilon: a shared participant effect alone leaves the conditions exchangeable (sphericity)."""


def features(measures: pd.DataFrame) -> pd.DataFrame:
    """Trial features the response model reads, from a table with the trial measures and ``condition``."""
    m = measures
    T = m["assembly_time_s"].astype(float).clip(lower=1e-9)
    c = m["condition"].astype(str)
    out = pd.DataFrame({
        "wheel_changes": m["wheel_changes"].astype(float),
        "wait_human": m["wait_human_s"].astype(float) / T,
        "wait_robot": m["wait_robot_s"].astype(float) / T,
        "rms_sync": m["rms_sync"].astype(float),
        "safety_stops": m["safety_stops"].astype(float),
        "worried_seen": np.where(c.isin(FLAG_CONDITIONS["faces"]),
                                 (m["time_worried_s"].astype(float) + m["time_bored_s"].astype(float)) / T, 0.0),
        "mean_trust": m["mean_trust"].astype(float),
        **{f: c.isin(FLAG_CONDITIONS[f]).astype(float) for f in FLAGS},
    }, index=m.index)
    if not np.isfinite(out.to_numpy()).all():
        raise ValueError("trial measures give non-finite response-model features (check the trial log)")
    return out


def feature_scaling(feat: pd.DataFrame, cond) -> dict:
    """Per condition and feature: (mean, sd) over the participants, the standardisation of ``experience_index``."""
    cond = np.asarray(cond).astype(str)
    return {c: {f: (float(feat[f][cond == c].mean()), float(feat[f][cond == c].std(ddof=0)))
                for f in feat.columns} for c in CONDITIONS}


def _raw_index(feat: pd.DataFrame, name: str, cond, scaling: dict) -> np.ndarray:
    cond = np.asarray(cond).astype(str)
    z = np.zeros(len(feat))
    for c in CONDITIONS:
        rows = cond == c
        for f, w in EXPERIENCE[name].items():
            mu, sd = scaling.get(c, {}).get(f, (0.0, 0.0))
            if sd > 0:                     # a feature constant within a condition (no wheel in C2) drops
                z[rows] += w * (feat[f].to_numpy(float)[rows] - mu) / sd
    return z


def experience_index(feat: pd.DataFrame, name: str, cond, scaling: dict, z_sd: dict | None = None) -> np.ndarray:
    """z = sum_f w_f (x_f - mean_cf) / sd_cf, standardised within each condition c, then divided by
    its sd in that condition (``z_sd``), so z has mean 0 and sd 1 in every condition of the
    calibration table: lived experience says who reports more *within* a condition; the flags carry
    the condition effects. Conditions where no feature varies give z = 0."""
    z = _raw_index(feat, name, cond, scaling)
    cond = np.asarray(cond).astype(str)
    for c in CONDITIONS:
        sd = (z_sd or {}).get(c, 0.0)
        z[cond == c] = z[cond == c] / sd if sd > 0 else 0.0
    return z


def _design(feat: pd.DataFrame) -> np.ndarray:
    return np.column_stack([np.ones(len(feat))] + [feat[f].to_numpy(float) for f in FLAGS])


def _wide(values: np.ndarray, participant, condition) -> np.ndarray:
    w = pd.DataFrame({"p": np.asarray(participant), "c": np.asarray(condition).astype(str), "v": values})
    return w.pivot(index="p", columns="c", values="v")[list(CONDITIONS)].to_numpy(float)


_CENTER = np.eye(len(CONDITIONS)) - 1.0 / len(CONDITIONS)


def ms_error_of(S: np.ndarray) -> float:
    """Expected error mean square of a one-way RM-ANOVA whose participants have covariance ``S``."""
    return float(np.trace(_CENTER @ S @ _CENTER) / (len(S) - 1))


def gg_epsilon_of(S: np.ndarray) -> float:
    """Greenhouse-Geisser epsilon of a covariance matrix (double-centred; Box 1954)."""
    D = _CENTER @ S @ _CENTER
    return float(np.trace(D) ** 2 / ((len(S) - 1) * np.trace(D @ D)))


def _slope_column() -> np.ndarray:
    """g: 1 in the conditions where the ``SLOPE_FLAG`` is on, in ``CONDITIONS`` order."""
    return np.array([float(c in FLAG_CONDITIONS[SLOPE_FLAG]) for c in CONDITIONS])


def latent_covariance(gamma: float, R_z: np.ndarray, sigma_u: float, sigma_v: float, tau: np.ndarray,
                      item_var: float) -> np.ndarray:
    """Covariance over conditions of one participant's scores (before rounding and clipping):
    gamma^2 R_z + sd(u)^2 J + sd(v)^2 g g^T + diag(tau^2) + item_var I, g the ``SLOPE_FLAG`` column."""
    g, k = _slope_column(), len(CONDITIONS)
    return (gamma ** 2 * R_z + sigma_u ** 2 * np.ones((k, k)) + sigma_v ** 2 * np.outer(g, g)
            + np.diag(np.asarray(tau, float) ** 2) + item_var * np.eye(k))


def paper_targets(paper: dict, name: str) -> dict:
    """Targets of one instrument from the paper: condition means; within-condition variances from the
    printed spread read as SE (SD^2 = n SE^2); MS_error = MS_condition / F; the GG epsilon."""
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
    if not 0 <= share < 1:
        raise ValueError(f"share = {share!r} is invalid: must lie in [0, 1)")
    feat = features(study_features)
    part = study_features["participant"].to_numpy()
    cond = study_features["condition"].astype(str).to_numpy()
    counts = pd.crosstab(part, cond)
    if list(counts.columns) != list(CONDITIONS) or not (counts.to_numpy() == 1).all():
        raise ValueError("calibrate needs a balanced table: every participant once in each of C1..C4")
    return feat, part, cond


def calibrate_within(study_features: pd.DataFrame, paper: dict | None = None, share: float = SHARE_EXPERIENCE,
                     refine: int = 6, seed: int = 12345) -> dict:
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
            trial_model = {**model, "instruments": {name: spec}}
            sims = np.stack([_answer_scores(name, trial_model, feat, part, cond, np.random.default_rng([seed, it, r]))[0]
                             for r in range(40)])
            got = np.array([sims[:, ci == j].mean() for j in range(len(CONDITIONS))])
            target = target + (t["mean"] - got)
        model["instruments"][name] = spec
    return model


def _answer_scores(name: str, model: dict, feat: pd.DataFrame, part, cond,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Item answers and scores of one instrument for every row (participant effects drawn per participant)."""
    ins, spec = QUESTIONNAIRES[name], model["instruments"][name]
    cond = np.asarray(cond).astype(str)
    flags = tuple(model.get("flags", FLAGS))
    b = spec["beta"]
    X = np.column_stack([np.ones(len(feat))] + [feat[f].to_numpy(float) for f in flags])
    beta = np.array([b["intercept"]] + [b[f] for f in flags])
    if model.get("kind", "within") == "pooled":
        z = _pooled_raw(feat, name, model["scaling"]) / spec["z_sd"] if spec.get("z_sd") else np.zeros(len(feat))
    else:
        z = experience_index(feat, name, cond, model["scaling"], spec.get("z_sd"))
    uniq, inv = np.unique(np.asarray(part).astype(str), return_inverse=True)
    u = rng.normal(0.0, spec["sigma_u"], len(uniq))[inv]
    v = rng.normal(0.0, spec["sigma_v"], len(uniq))[inv] * feat[SLOPE_FLAG].to_numpy(float)
    tau = np.array([spec["tau"][c] for c in cond])
    eta = X @ beta + spec["gamma"] * z + u + v + tau * rng.normal(0.0, 1.0, len(feat))
    offs = np.array(TLX_OFFSETS) if name == "workload" else np.zeros(ins.n_items)
    raw = eta[:, None] + offs[None, :] + rng.normal(0.0, ITEM_NOISE[name], (len(feat), ins.n_items))
    if ins.reverse:                       # a distrust item is answered mirrored, then reverse-scored back
        idx = np.array(ins.reverse) - 1
        raw[:, idx] = ins.lo + ins.hi - raw[:, idx]
    ans = np.clip(ins.lo + ins.step * np.rint((raw - ins.lo) / ins.step), ins.lo, ins.hi)
    return ins.score(ans), ans


# --------------------------------------------------------------------------- the pooled response model
POOLED_FLAGS = ("display", "faces")
"""Flags of the pooled model: only what the paper credits to what was *shown*: the trust and
performance display of C3 and C4 (Section VI-C) and the robot's faces in C4. Manual against
autonomous speed (C1 against C2) has no flag: it must come from what the worker lived through."""


def pooled_scaling(feat: pd.DataFrame) -> dict:
    """(mean, sd) of every experience feature over the whole table (all conditions pooled)."""
    used = sorted({f for w in EXPERIENCE.values() for f in w})
    return {f: (float(feat[f].mean()), float(feat[f].std(ddof=0))) for f in used}


def _pooled_raw(feat: pd.DataFrame, name: str, scaling: dict) -> np.ndarray:
    """sum_f w_f (x_f - mean_f) / sd_f with the pooled (mean, sd) of ``scaling``."""
    z = np.zeros(len(feat))
    for f, w in EXPERIENCE[name].items():
        mu, sd = scaling.get(f, (0.0, 0.0))
        if sd > 0:
            z += w * (feat[f].to_numpy(float) - mu) / sd
    return z


def fit_pooled_variances(t: dict, gamma: float, R_z: np.ndarray, item_var: float) -> dict:
    """sd(u), sd(v) and one common tau of ``latent_covariance`` from three of the paper's second
    moments: MS_error (through F), the Greenhouse-Geisser epsilon and the mean within-condition
    variance (scipy ``least_squares`` on log-variances, relative residuals)."""
    from scipy.optimize import least_squares

    k = len(CONDITIONS)

    def cov(x):
        su2, sv2, t2 = np.exp(x)
        return latent_covariance(gamma, R_z, math.sqrt(su2), math.sqrt(sv2), np.full(k, math.sqrt(t2)), item_var)

    def resid(x):
        S = cov(x)
        return [ms_error_of(S) / t["ms_error"] - 1.0, gg_epsilon_of(S) / t["epsilon"] - 1.0,
                float(np.mean(np.diag(S))) / float(np.mean(t["var"])) - 1.0]

    v0 = float(t["var"].mean())
    r = least_squares(resid, np.log([0.3 * v0, 0.2 * v0, 0.3 * v0]), bounds=(np.log(1e-12 * v0), np.log(10 * v0)),
                      xtol=1e-14, ftol=1e-14, gtol=1e-14)
    S = cov(r.x)
    su2, sv2, t2 = np.exp(r.x)
    return {"sigma_u": float(math.sqrt(su2)), "sigma_v": float(math.sqrt(sv2)),
            "tau": dict.fromkeys(CONDITIONS, float(math.sqrt(t2))),
            "fit": {"ms_error": ms_error_of(S), "epsilon": gg_epsilon_of(S),
                    "var": dict(zip(CONDITIONS, map(float, np.diag(S))))}}


def calibrate(study_features: pd.DataFrame, paper: dict | None = None, share: float = SHARE_EXPERIENCE,
              refine: int = 6, seed: int = 12345) -> dict:
    """Fit the pooled response model to the paper's Section VI-B numbers (the shipped model).

    Per instrument the latent score of participant i in condition c is
        eta = b0 + b_D display + b_F faces + gamma z_ic + u_i + v_i g_c + tau e_ic,
    z the experience index standardised on the *pooled* table (one set of fixed feature weights,
    ``EXPERIENCE``, across all conditions), so what a controller does to the trials moves the
    condition means. gamma^2 = ``share`` x the paper's mean within-condition variance (chosen, not
    fitted). Fitted: (b0, b_D, b_F) to the four condition means by least squares (three
    coefficients for four means, so C1 against C2 is a test of the lived experience), and
    (sd u, sd v, tau) to MS_error = MS_condition / F, epsilon and the mean spread
    (``fit_pooled_variances``): six coefficients for seven targets. ``refine`` passes of simulated
    answers correct the mean targets for rounding and clipping. Each instrument's ``mean_fit``
    holds the model's condition means (simulated) beside the paper's.
    """
    paper = load_paper() if paper is None else paper
    feat, part, cond = _calibration_table(study_features, share)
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
        spec = {"gamma": gamma, "z_sd": z_sd, **fit_pooled_variances(t, gamma, R_z, item_var)}
        target = t["mean"].copy()
        for it in range(refine + 1):
            beta = np.linalg.lstsq(Xbar, target - gamma * zbar, rcond=None)[0]
            spec["beta"] = dict(zip(("intercept",) + POOLED_FLAGS, map(float, beta)))
            trial_model = {**model, "instruments": {name: spec}}
            sims = np.stack([_answer_scores(name, trial_model, feat, part, cond, np.random.default_rng([seed, it, r]))[0]
                             for r in range(40)])
            got = np.array([sims[:, cond == c].mean() for c in CONDITIONS])
            if it == refine:
                break
            target = target + (t["mean"] - got)
        spec["mean_fit"] = {"paper": dict(zip(CONDITIONS, map(float, t["mean"]))),
                            "model": dict(zip(CONDITIONS, map(float, got))),
                            "experience": dict(zip(CONDITIONS, map(float, gamma * zbar)))}
        model["instruments"][name] = spec
    return model


def effect_decomposition(model: dict, study_df: pd.DataFrame) -> pd.DataFrame:
    """Each condition's effect against C1 in a pooled model, split into lived experience (one
    column per feature: gamma / z_sd * w_f * (mean_f,c - mean_f,C1) / sd_f) and the flags
    (b_f * change of flag f), beside the paper's effect. Latent scale, before rounding."""
    if model.get("kind") != "pooled":
        raise ValueError("effect_decomposition needs a pooled model (hrc.study.calibrate)")
    feat = features(study_df)
    cond = study_df["condition"].astype(str).to_numpy()
    means = pd.DataFrame({f: feat[f].to_numpy(float) for f in feat.columns}).groupby(cond).mean()
    paper = load_paper()
    rows = []
    for name, spec in model["instruments"].items():
        pm = paper["measures"][name]["mean"]
        for c in CONDITIONS[1:]:
            row = {"instrument": name, "condition": c, "paper": pm[c] - pm[CONDITIONS[0]]}
            exp_total = 0.0
            for f in sorted({g for ws in EXPERIENCE.values() for g in ws}):
                w = EXPERIENCE[name].get(f, 0.0)
                mu, sd = model["scaling"][f]
                part = (spec["gamma"] / spec["z_sd"] * w * (means.loc[c, f] - means.loc[CONDITIONS[0], f]) / sd
                        if sd > 0 and spec["z_sd"] > 0 else 0.0)
                row[f"exp: {f}"] = float(part)
                exp_total += part
            fl = sum(spec["beta"][f] * (float(c in FLAG_CONDITIONS[f]) - float(CONDITIONS[0] in FLAG_CONDITIONS[f]))
                     for f in model["flags"])
            row.update({"experience": float(exp_total), "flags": float(fl), "model": float(exp_total + fl)})
            rows.append(row)
    return pd.DataFrame(rows)


def load_default_study(path: str | Path | None = None) -> pd.DataFrame:
    """The default study's trial table (n = 20, seed 0), as ``REFIT_COMMAND`` wrote it.

    Its objective measures come from the closed-loop simulation; a test re-runs two participants
    and checks the shipped rows are current. Its questionnaire scores are the shipped response
    model's answers (seed 0), so the table is what ``python -m hrc study`` writes. The book uses it
    because the physics of 80 trials takes a few minutes on two cores.
    """
    path = Path(path) if path is not None else STUDY_PATH
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run `{REFIT_COMMAND}` to write it")
    return pd.read_csv(path)


def load_model(path: str | Path | None = None) -> dict:
    """The calibrated response model (``assets/response_model.json``)."""
    path = MODEL_PATH if path is None else Path(path)
    if not path.exists():
        raise ValueError(f"no response model at {path}: run `{REFIT_COMMAND}` first")
    with open(path) as fh:
        return json.load(fh)


def save_model(model: dict, path: str | Path | None = None) -> Path:
    path = MODEL_PATH if path is None else Path(path)
    with open(path, "w") as fh:
        json.dump(model, fh, indent=2)
        fh.write("\n")
    return path


def answer_questionnaires(study_df: pd.DataFrame, model: dict, seed) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Draw item-level answers for every row of a study table and score them.

    Returns (scores, items): ``scores`` has the columns workload_tlx, trust_jian, usability_ibm
    aligned with ``study_df``; ``items`` is long (row, instrument, item, answer). Deterministic
    for ``seed`` (an int or a SeedSequence).
    """
    feat = features(study_df)
    part = study_df["participant"].to_numpy()
    cond = study_df["condition"].astype(str).to_numpy()
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    streams = ss.spawn(len(QUESTIONNAIRES))
    scores, items = {}, []
    for (name, ins), s in zip(QUESTIONNAIRES.items(), streams):
        sc, ans = _answer_scores(name, model, feat, part, cond, np.random.default_rng(s))
        scores[ins.column] = sc
        items.append(pd.DataFrame({"row": np.repeat(np.arange(len(feat)), ins.n_items), "instrument": name,
                                   "item": np.tile(np.arange(1, ins.n_items + 1), len(feat)),
                                   "answer": ans.ravel()}))
    return pd.DataFrame(scores, index=study_df.index), pd.concat(items, ignore_index=True)


# --------------------------------------------------------------------------- running the study
def _default_trial_fn():
    from .trial import run_trial

    return run_trial


def _run_one(task: tuple) -> dict:
    """One trial in a worker: returns the measures (the per-tick log stays in the worker)."""
    trial_fn, participant, condition, seed, params, coeffs, before = task
    res = trial_fn(participant, condition, seed=seed, params=params, trust_coeffs=coeffs, products_before=before)
    return dict(res.measures)


def training(participant, ss: np.random.SeedSequence, params: Params = DEFAULT) -> tuple[tuple[float, float, float], float]:
    """Training block of ``params.task.n_training`` products: simulated per-product trust reports from the
    participant's true eq. (20), then (a, b, c) identified inside the model's domain and the
    participant's T_min (``hrc.trust.identify``, ``hrc.trust.individual_T_min``)."""
    from . import trust

    rep = trust.simulate_reports(participant, params.task.n_training, np.random.default_rng(ss), params=params)
    abc = trust.identify(rep["T_report"], rep["P_R"], rep["P_H"], method="constrained").abc
    return abc, trust.individual_T_min(abc, rep["P_R"], rep["P_H"], params)


_MODEL_SPEC_KEYS = ("beta", "gamma", "sigma_u", "sigma_v", "tau")
"""What every instrument of a response model holds (``z_sd`` too, possibly None)."""


def _check_model(model, name: str = "model") -> None:
    """Refuse what is not a whole response model (``load_model()`` or ``calibrate(...)``)."""
    what = (f"must be a response model (hrc.study.load_model() or calibrate(...)) with 'scaling' and "
            f"'instruments' for {', '.join(QUESTIONNAIRES)}")
    if not (isinstance(model, dict) and isinstance(model.get("scaling"), dict)
            and isinstance(model.get("instruments"), dict) and set(QUESTIONNAIRES) <= set(model["instruments"])):
        raise ValueError(f"{name} is invalid: {what}")
    for ins in QUESTIONNAIRES:
        spec = model["instruments"][ins]
        missing = [k for k in (*_MODEL_SPEC_KEYS, "z_sd") if not isinstance(spec, dict) or k not in spec]
        if missing:
            raise ValueError(f"{name} is invalid: instrument {ins!r} lacks {', '.join(missing)}; {what}")


def run_study(n_participants: int = 20, seed: int = 0, executor: cf.Executor | None = None, workers: int = 2,
              params: Params = DEFAULT, progress: bool = True, trial_fn: Callable | None = None,
              model: dict | None = None, return_items: bool = False, order: str = "williams"):
    """Run the synthetic study: one row per participant x condition (tidy), sorted.

    Participants come from ``hrc.human.population(n, seed)``; every random stream (training,
    each trial's seed, the questionnaire answers) is derived up front from
    ``SeedSequence(seed)``, so the table is identical whatever the executor and worker count.
    Trials run in ``executor`` (any ``concurrent.futures.Executor``, e.g. a dask.distributed
    ``Client.get_executor()``); when None, a ``ProcessPoolExecutor(workers)``, or in this
    process when ``workers == 1``. ``trial_fn`` defaults to ``hrc.trial.run_trial``; ``model`` to
    the shipped response model. ``order`` is ``"williams"`` (the paper's counterbalancing) or
    ``"fixed"`` (C1..C4 for all). The worker practises across the session: a trial in position j
    (1-based) follows the training block and j - 1 trials of ``N_p`` products (``products_before``).
    Returns the DataFrame (and the item answers if ``return_items``).
    """
    from . import human

    if isinstance(n_participants, bool) or not isinstance(n_participants, (int, np.integer)) or n_participants < 2:
        raise ValueError(f"n_participants = {n_participants!r} is invalid: must be an integer >= 2 "
                         "(a repeated-measures ANOVA needs at least two participants)")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r} is invalid: must be an integer >= 0")
    workers = _checks.workers(workers, "workers")   # capped at max(2, os.cpu_count()), never a fork bomb
    if executor is not None and not hasattr(executor, "submit"):
        raise ValueError("executor must be a concurrent.futures.Executor (an object with .submit)")
    params = _checks.params(params, "params")
    trial_fn = _default_trial_fn() if trial_fn is None else trial_fn
    if not callable(trial_fn):
        raise ValueError(f"trial_fn = {trial_fn!r} is invalid: must be a function like hrc.trial.run_trial")
    model = load_model() if model is None else model
    _check_model(model)

    if order not in ORDERS:
        raise ValueError(f"order = {order!r} is invalid: must be one of {', '.join(ORDERS)}")
    people = human.population(int(n_participants), int(seed))
    orders = condition_orders(int(n_participants)) if order == "williams" else [CONDITIONS] * int(n_participants)
    root = np.random.SeedSequence(int(seed))
    ss_people = root.spawn(int(n_participants))
    ss_answers = np.random.SeedSequence([int(seed), 0xA115])
    tasks, meta = [], []
    for i, (p, sequence, ss) in enumerate(zip(people, orders, ss_people)):
        s_train, s_trials = ss.spawn(2)
        coeffs, T_min = training(p, s_train, params)
        p_params = dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=T_min))
        # one seed per participant and condition (not per position): the same trial draws under
        # either order, so a Williams and a fixed-order run differ only by the practice before each
        trial_seeds = dict(zip(CONDITIONS, (int(x) for x in s_trials.generate_state(len(CONDITIONS)))))
        for pos, c in enumerate(sequence):
            before = params.task.n_training + pos * params.task.N_p
            tasks.append((trial_fn, p, c, trial_seeds[c], p_params, coeffs, before))
            meta.append({"participant": i, "condition": c, "order": pos + 1, "sequence": "-".join(sequence),
                         "trial_seed": trial_seeds[c], "a_hat": coeffs[0], "b_hat": coeffs[1], "c_hat": coeffs[2],
                         "T_min": T_min,
                         "wheel_style": getattr(p, "wheel_style", "")})

    from tqdm.auto import tqdm

    results: list = [None] * len(tasks)
    bar = tqdm(total=len(tasks), desc="trials", disable=not progress)
    own = None
    try:
        if executor is None and workers == 1:
            for j, t in enumerate(tasks):
                results[j] = _run_one(t)
                bar.update()
        else:
            if executor is None:
                own = executor = cf.ProcessPoolExecutor(max_workers=int(workers))
            futs = {executor.submit(_run_one, t): j for j, t in enumerate(tasks)}
            for fut in cf.as_completed(futs):
                results[futs[fut]] = fut.result()
                bar.update()
    finally:
        bar.close()
        if own is not None:
            own.shutdown()
    rows = []
    for m, r in zip(meta, results):
        r = {k: v for k, v in r.items() if k != "condition"}
        rows.append({**m, **r})
    df = pd.DataFrame(rows).sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)
    scores, items = answer_questionnaires(df, model, ss_answers)
    for col in scores.columns:
        df[col] = scores[col].to_numpy()
    return (df, items) if return_items else df


def rescore(study_df: pd.DataFrame, model: dict, seed: int = 0) -> pd.DataFrame:
    """The same trials with questionnaire answers redrawn from ``model`` (e.g. a fresh calibration)."""
    _check_model(model)
    seed = _checks.seed(seed, "seed")
    scores, _ = answer_questionnaires(study_df, model, np.random.SeedSequence([int(seed), 0xA115]))
    out = study_df.copy()
    for col in scores.columns:
        out[col] = scores[col].to_numpy()
    return out


# --------------------------------------------------------------------------- practice and order
def load_fixed_order_study(path: str | Path | None = None) -> pd.DataFrame:
    """The default participants run in the fixed order C1, C2, C3, C4 (written by ``REFIT_COMMAND``)."""
    return load_default_study(FIXED_PATH if path is None else path)


def practice_by_block(study_df: pd.DataFrame, columns=("assembly_time_s",)) -> pd.DataFrame:
    """Mean of ``columns`` by position in the session (block 1..4), whatever the condition."""
    return study_df.groupby("order")[list(columns)].mean().rename_axis("block")


def practice_effect(study_df: pd.DataFrame, column: str = "assembly_time_s") -> dict:
    """Change of ``column`` per block (position in the session) with participant and condition held
    fixed: OLS ``column ~ C(participant) + C(condition) + block`` (statsmodels); slope, its 95 % CI,
    and the slope as a share of the mean."""
    import statsmodels.formula.api as smf

    if (study_df.groupby("condition")["order"].nunique() < 2).any():
        raise ValueError("practice_effect needs a counterbalanced table: with a fixed order the block "
                         "is confounded with the condition")
    d = study_df.assign(block=study_df["order"].astype(float))
    fit = smf.ols(f"{column} ~ C(participant) + C(condition) + block", data=d).fit()
    lo, hi = fit.conf_int().loc["block"]
    mean = float(d[column].mean())
    return {"per_block": float(fit.params["block"]), "ci95": (float(lo), float(hi)),
            "per_block_share": float(fit.params["block"]) / mean}


def expected_practice(participants, params: Params = DEFAULT) -> pd.DataFrame:
    """The learning curve's own prediction, no noise: the mean task-time factor of each block's
    products, (n / (n_training + 1))^log2(learning rate), averaged over ``participants``."""
    import math as _m

    N_p, n0 = params.task.N_p, params.task.n_training
    rows = []
    for b in range(len(CONDITIONS)):
        ns = [n0 + b * N_p + j + 1 for j in range(N_p)]
        f = [np.mean([(n / (n0 + 1)) ** _m.log2(p.learning_rate) for n in ns]) for p in participants]
        rows.append({"block": b + 1, "task_time_factor": float(np.mean(f))})
    return pd.DataFrame(rows).set_index("block")


def order_bias(williams_df: pd.DataFrame, fixed_df: pd.DataFrame, columns) -> pd.DataFrame:
    """Condition means under the Williams square and under the fixed order C1..C4 (same
    participants), and their difference: the bias that counterbalancing keeps out of the means."""
    out = {}
    for col in columns:
        w, f = williams_df.groupby("condition")[col].mean(), fixed_df.groupby("condition")[col].mean()
        out[(col, "Williams")], out[(col, "fixed order")], out[(col, "fixed - Williams")] = w, f, f - w
    return pd.DataFrame(out)


def population_robustness(seeds, n_participants: int = 20, workers: int = 2, executor: cf.Executor | None = None,
                          model: dict | None = None, paper: dict | None = None) -> pd.DataFrame:
    """The whole study (physics and answers, shipped response model) for fresh populations: one row
    per decision and seed, whether it agrees with the paper, and its group (calibrated / emergent).
    A few minutes per seed on two cores."""
    from .stats import reproduction_table

    model = load_model() if model is None else model
    out = []
    for s in seeds:
        df = run_study(n_participants, int(s), executor=executor, workers=workers, model=model, progress=False)
        t = reproduction_table(df, paper)
        t = t[t["test"]].assign(seed=int(s))
        out.append(t[["seed", "measure", "quantity", "group", "agree"]])
    return pd.concat(out, ignore_index=True)


# --------------------------------------------------------------------------- power beyond the paper
def fast_decision(Y: np.ndarray, alpha: float = 0.05) -> bool:
    """The paper's omnibus decision with the numpy statistics (tested equal to pingouin): Mauchly
    p < alpha, or too few participants to test it -> Greenhouse-Geisser corrected p, else the
    uncorrected p; significant?"""
    from .stats import decisions_numpy

    return decisions_numpy(Y, alpha)["significant"]


MAX_DRAWS = 100_000
"""The most answer draws :func:`agreement_rates` takes (the book uses 200)."""


def agreement_rates(study_df: pd.DataFrame, model: dict, n_draws: int = 200, seed: int = 0,
                    paper: dict | None = None) -> pd.DataFrame:
    """How robust each questionnaire decision is: the share of ``n_draws`` fresh answer draws
    (same trials, new participant effects and noise) whose decision agrees with the paper.

    One row per instrument x decision (omnibus, sphericity, each Bonferroni pair, and "all of the
    above"), with the paper's decision and ``agree_share``. A decision the paper made at the edge of
    its own noise agrees in well under all draws; the shipped study is one draw (``rescore`` seed 0).
    """
    from .stats import _pair, decisions_numpy

    paper = load_paper() if paper is None else paper
    _check_model(model)
    seed = _checks.seed(seed, "seed")
    n_draws = _checks.integer(n_draws, "n_draws", 1)       # not a bool; bounded (a draw is ~1 ms per instrument)
    if n_draws > MAX_DRAWS:
        raise ValueError(f"n_draws = {n_draws} is invalid: must be <= MAX_DRAWS = {MAX_DRAWS}")
    d = study_df.sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)
    P = d["participant"].nunique()
    if len(d) != P * len(CONDITIONS) or (d.groupby("participant")["condition"].nunique() != len(CONDITIONS)).any():
        raise ValueError("study_df must hold every condition once per participant")
    feat, part, cond = features(d), d["participant"].to_numpy(), d["condition"].astype(str).to_numpy()
    rows = []
    for name in QUESTIONNAIRES:
        pm = paper["measures"][name]
        sig = {_pair(*q) for q in pm["bonferroni_pairs"]}
        want = {"omnibus significant": bool(pm["significant"]), "sphericity violated": bool(pm["sphericity_violated"]),
                **{f"Bonferroni {a}-{b} significant": (a, b) in sig for a, b in itertools.combinations(CONDITIONS, 2)}}
        hits, all_agree = dict.fromkeys(want, 0), 0
        rngs = np.random.SeedSequence([int(seed), 0xD1CE]).spawn(int(n_draws))
        for ss in rngs:
            sc = _answer_scores(name, model, feat, part, cond, np.random.default_rng(ss))[0]
            dec = decisions_numpy(sc.reshape(P, len(CONDITIONS)))
            got = {"omnibus significant": dec["significant"], "sphericity violated": dec["sphericity_violated"],
                   **{f"Bonferroni {a}-{b} significant": v for (a, b), v in dec["pairs"].items()}}
            for q in want:
                hits[q] += got[q] == want[q]
            all_agree += got == want
        rows += [{"measure": name, "decision": q, "paper": want[q], "agree_share": hits[q] / n_draws} for q in want]
        rows.append({"measure": name, "decision": "all of the above", "paper": None, "agree_share": all_agree / n_draws})
    return pd.DataFrame(rows)


def _power_task(task: tuple) -> dict:
    study_df, model, n, n_rep, seed, measures = task
    rng = np.random.default_rng(seed)
    d = study_df.sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)
    P, k = d["participant"].nunique(), len(CONDITIONS)
    if len(d) != P * k:
        raise ValueError("study_df must hold every condition once per participant")
    feat = features(d)
    cond = d["condition"].astype(str).to_numpy()
    idx = np.arange(len(d)).reshape(P, k)
    by_col = {q.column: name for name, q in QUESTIONNAIRES.items()}
    hits = dict.fromkeys(measures, 0)
    for _ in range(n_rep):
        pick = rng.integers(0, P, size=n)
        rows = idx[pick].ravel()
        f, c, part = feat.iloc[rows], cond[rows], np.repeat(np.arange(n), k)
        for name, col in measures.items():
            if col in by_col:             # fresh answers from the response model
                q = by_col[col]
                Y = _answer_scores(q, model, f, part, c, rng)[0].reshape(n, k)
            else:                         # objective measure: the simulated trials, resampled
                Y = d[col].to_numpy(float)[rows].reshape(n, k)
            hits[name] += fast_decision(Y)
    return {"n": n, "n_rep": n_rep, **{m: h / n_rep for m, h in hits.items()}}


POWER_SEED_KEY = 0x90E5
"""Namespace of the resimulated power curve's seeds (see :func:`power_seeds`)."""
REPLICATES_IN_FLIGHT = 8
"""Replicates of a resimulated power curve whose trials are in the executor at once (``in_flight``)."""


def power_seeds(ns, n_rep: int, seed: int = 0) -> dict[int, list[int]]:
    """The population seed of every replicate of a resimulated power curve, all derived up front:
    replicate r at n participants runs ``run_study(n, s)`` with
    ``s = SeedSequence([seed, POWER_SEED_KEY, n]).generate_state(n_rep)[r]`` (so ``hrc.human.population(n, s)``,
    its training, trials and answers). A point of the curve does not depend on the other ``ns``, and
    more replicates extend the list (the first ``n_rep`` seeds stay the same)."""
    return {int(n): [int(s) for s in np.random.SeedSequence([int(seed), POWER_SEED_KEY, int(n)]).generate_state(
        int(n_rep))] for n in ns}


def _power_replicate(job: tuple) -> pd.DataFrame:
    """One replicate of the resimulated curve: the whole study of a fresh population, its trials in
    ``executor`` (in this process when None); the table gets n, replicate, population_seed in front."""
    n, r, pop_seed, executor, trial_fn, params, model, columns = job
    df = run_study(n, pop_seed, executor=executor, workers=1, params=params, progress=False, trial_fn=trial_fn,
                   model=model)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"measures name columns the study table does not have: {', '.join(missing)}")
    df.insert(0, "population_seed", pop_seed)
    df.insert(0, "replicate", r)
    df.insert(0, "n", n)
    return df


def replicate_decisions(trials: pd.DataFrame, measures: dict | None = None) -> pd.DataFrame:
    """The omnibus decision of every measure in every replicate of a resimulated power curve
    (``power_curve(..., resimulate=True, return_trials=True)``'s trials): one row per (n, replicate)
    with its population_seed and, per measure, True / False, or None when the test is undefined
    (non-finite values, or no error variance: e.g. every trial cut at the same ``max_time``)."""
    from .stats import MEASURES

    measures = MEASURES if measures is None else measures
    rows = []
    for (n, r), g in trials.groupby(["n", "replicate"], sort=True):
        g = g.sort_values(["participant", "condition"], kind="stable")
        P = g["participant"].nunique()
        row = {"n": int(n), "replicate": int(r), "population_seed": int(g["population_seed"].iloc[0])}
        for name, col in measures.items():
            Y = g[col].to_numpy(float).reshape(P, len(CONDITIONS))
            if np.isfinite(Y).all() and np.ptp(Y) == 0:     # constant: F is 0/0 (rounding can hide it)
                row[name] = None
                continue
            try:
                row[name] = fast_decision(Y)
            except ValueError:
                row[name] = None
        rows.append(row)
    return pd.DataFrame(rows, columns=["n", "replicate", "population_seed", *measures])


def _resimulated_curve(ns, n_rep, seed, executor, model, measures, trial_fn, params, progress, in_flight):
    """``power_curve(..., resimulate=True)``: a fresh population per replicate, its study run through
    ``run_study``. With an executor, ``in_flight`` replicates run at once from driver threads, each
    submitting its 4 n trials to the executor (so a cluster sees thousands of short trials, not a
    hundred long replicates); results are gathered by (n, replicate), never by completion order."""
    import warnings

    from tqdm.auto import tqdm

    seeds = power_seeds(ns, n_rep, seed)
    jobs = [(n, r, s, executor, trial_fn, params, model, tuple(measures.values()))
            for n in sorted(ns, reverse=True) for r, s in enumerate(seeds[n])]   # the longest first
    tables: dict = {}
    bar = tqdm(total=len(jobs), desc="replicates", disable=not progress)
    try:
        if executor is None:
            for job in jobs:
                tables[job[:2]] = _power_replicate(job)
                bar.update()
        else:
            with cf.ThreadPoolExecutor(max_workers=min(int(in_flight), len(jobs))) as driver:
                futs = {driver.submit(_power_replicate, job): job[:2] for job in jobs}
                try:
                    for fut in cf.as_completed(futs):
                        tables[futs[fut]] = fut.result()
                        bar.update()
                except BaseException:
                    for f in futs:
                        f.cancel()
                    raise
    finally:
        bar.close()
    trials = pd.concat([tables[key] for key in sorted(tables)], ignore_index=True)
    dec = replicate_decisions(trials, measures)
    rows = []
    for n in sorted(ns):
        d = dec[dec["n"] == n]
        rows.append({"n": n, "n_rep": int(n_rep), **{m: float((d[m] == True).sum()) / n_rep  # noqa: E712
                                                     for m in measures}})
    undefined = {m: int(dec[m].isna().sum()) for m in measures if dec[m].isna().any()}
    if undefined:
        warnings.warn("power_curve: tests undefined in some replicates (counted as not significant): "
                      + ", ".join(f"{m} {k} of {len(dec)}" for m, k in undefined.items()), RuntimeWarning,
                      stacklevel=3)
    return pd.DataFrame(rows), trials


def power_curve(study_df: pd.DataFrame | None, ns=range(8, 41, 4), n_rep: int = 100, seed: int = 0,
                executor: cf.Executor | None = None, model: dict | None = None, measures: dict | None = None, *,
                resimulate: bool = False, trial_fn: Callable | None = None, params: Params = DEFAULT,
                in_flight: int = REPLICATES_IN_FLIGHT, progress: bool = False, return_trials: bool = False):
    """Chance that each omnibus test reaches significance with n participants, n in ``ns``: one row per
    n, with ``n_rep`` and the power of each measure (``measures``: name -> column, default
    ``hrc.stats.MEASURES``).

    By default (``resimulate=False``) each replicate bootstraps n participants (all four trials of each)
    from the simulated study ``study_df`` and redraws their questionnaire answers from the response
    model (fresh participant effects and noise); the physics is not re-run, so the objective measures
    are resampled, not re-simulated. Cheap: seconds.

    With ``resimulate=True`` (``study_df`` is not used, pass None) each replicate is a new study: a fresh
    population ``hrc.human.population(n, s)`` with its own seed s (:func:`power_seeds`, derived from
    ``seed`` up front) run through :func:`run_study` (training, 4 n closed-loop trials of ``trial_fn``,
    default ``hrc.trial.run_trial``, under ``params``; answers from ``model``, default the shipped
    response model), so the power of v_avg and assembly time comes from the physics. The trials run
    in ``executor``: any ``concurrent.futures.Executor`` (a ``ProcessPoolExecutor``, or a
    dask.distributed ``Client.get_executor()``; a ``Client`` itself is accepted too), ``in_flight``
    replicates at a time; None runs all in this process. The result is the same for a seed whatever
    the executor. A test that is undefined in a replicate counts as not significant (with a warning).
    ``return_trials`` also returns every replicate's study table, with n, replicate and population_seed
    in front (:func:`replicate_decisions` turns it into each replicate's decisions).
    Cost: 4 n trials per replicate, e.g. ``ns`` 8..24 by 4 with 20 replicates is 6400 trials.
    """
    from .stats import MEASURES

    measures = MEASURES if measures is None else measures
    model = load_model() if model is None else model
    if not isinstance(resimulate, bool):
        raise ValueError(f"resimulate = {resimulate!r} is invalid: must be True or False")
    if resimulate:                                      # every check before minutes of physics
        ns = [_checks.integer(n, "each of ns", 2) for n in ns]
        if not ns or len(set(ns)) != len(ns):
            raise ValueError(f"ns = {ns!r} is invalid: must be distinct sample sizes, at least one")
        n_rep = _checks.integer(n_rep, "n_rep", 1)
        seed = _checks.seed(seed, "seed")
        in_flight = _checks.integer(in_flight, "in_flight", 1)
        params = _checks.params(params, "params")
        _check_model(model)
        if trial_fn is not None and not callable(trial_fn):
            raise ValueError(f"trial_fn = {trial_fn!r} is invalid: must be a function like hrc.trial.run_trial")
        if not (isinstance(measures, dict) and measures and all(isinstance(c, str) for c in measures.values())):
            raise ValueError("measures must be a non-empty dict: name -> column of the study table")
        if executor is not None and hasattr(executor, "get_executor") and not isinstance(executor, cf.Executor):
            executor = executor.get_executor()          # a dask.distributed Client
        if executor is not None and not hasattr(executor, "submit"):
            raise ValueError("executor must be a concurrent.futures.Executor (an object with .submit)")
        curve, trials = _resimulated_curve(ns, n_rep, seed, executor, model, measures, trial_fn, params, progress,
                                           in_flight)
        return (curve, trials) if return_trials else curve
    if return_trials:
        raise ValueError("return_trials needs resimulate=True (the bootstrap re-runs no trials)")
    ns = [int(n) for n in ns]
    if any(n < 2 for n in ns):
        raise ValueError("ns must all be >= 2")
    if not (isinstance(n_rep, (int, np.integer)) and n_rep >= 1):
        raise ValueError(f"n_rep = {n_rep!r} is invalid: must be an integer >= 1")
    seeds = np.random.SeedSequence(seed).generate_state(len(ns))
    tasks = [(study_df, model, n, int(n_rep), int(s), measures) for n, s in zip(ns, seeds)]
    if executor is None:
        out = [_power_task(t) for t in tasks]
    else:
        out = list(executor.map(_power_task, tasks))
    return pd.DataFrame(out).sort_values("n").reset_index(drop=True)


# --------------------------------------------------------------------------- calibration run
def _identity_model() -> dict:
    """A neutral model used only to run the physics before the first calibration (``hrc calibrate``)."""
    inst = {name: {"beta": {"intercept": (q.lo + q.hi) / 2, **dict.fromkeys(FLAGS, 0.0)}, "gamma": 0.0,
                   "sigma_u": 0.0, "sigma_v": 0.0, "tau": dict.fromkeys(CONDITIONS, 0.0)}
            for name, q in QUESTIONNAIRES.items()}
    return {"scaling": {}, "instruments": inst}
