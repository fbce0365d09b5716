"""The questionnaire response model: what the participant lived through in a trial, turned into
answers.

Item answers are driven by an experience index of standardised trial features (``features``,
``EXPERIENCE``), flags for what was shown (``FLAGS``: autonomy, display, faces), participant effects
(a shared one and a random slope on ``SLOPE_FLAG``) and noise, rounded and clipped to each
instrument's scale and scored like the instrument (``hrc.questionnaires``). Two kinds of model share
this code: the pooled model (shipped, ``assets/response_model.json``; experience standardised over
the whole table, so what a controller does moves the condition means) and the "within" model
(standardised within each condition, kept for comparison). ``hrc.calibration`` fits both;
``load_model`` / ``save_model`` read and write them; ``answer_questionnaires`` and ``rescore`` draw
the answers.

A model is a JSON-shaped dict, typed as :class:`ResponseModel` (and :class:`InstrumentSpec` per
instrument): the shipped asset, chapter 10 and older code read it by key, and ``_check_model``
refuses anything that is not a whole model at every public boundary.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import TypedDict

import numpy as np
import pandas as pd

from . import _checks, conditions
from .conditions import CONDITIONS
from .questionnaires import QUESTIONNAIRES
from .stats import ASSETS

MODEL_PATH = ASSETS / "response_model.json"
REFIT_COMMAND = ("python -m hrc calibrate --save-study assets/study_default.csv "
                 "--save-fixed assets/study_fixed_order.csv")
"""The command that refits the shipped model and rewrites the shipped study tables."""


class InstrumentSpec(TypedDict, total=False):
    """One instrument of a response model (the keys of ``model["instruments"][name]``)."""

    gamma: float                             # weight of the experience index (chosen: from SHARE_EXPERIENCE)
    z_sd: float | dict[str, float] | None    # sd of the raw index: pooled one number, within one per condition
    sigma_u: float                           # sd of the participant effect
    sigma_v: float                           # sd of the participant slope on SLOPE_FLAG
    tau: dict[str, float]                    # residual sd per condition
    fit: dict                                # moments the fit reached (ms_error, epsilon, var)
    beta: dict[str, float]                   # intercept and one coefficient per flag
    mean_fit: dict                           # pooled only: the paper's and the model's condition means


class ResponseModel(TypedDict, total=False):
    """A response model as ``calibrate`` / ``calibrate_within`` return it and the asset stores it."""

    kind: str                                # "pooled" (shipped) or "within"
    command: str                             # REFIT_COMMAND
    share_experience: float
    slope_flag: str
    flags: list[str]
    scaling: dict                            # pooled: feature -> (mean, sd); within: condition -> that
    experience_weights: dict
    item_noise: dict
    tlx_offsets: list[float]
    instruments: dict[str, InstrumentSpec]
    fitted_on: dict                          # n_participants and seed of the fitted study (hrc calibrate)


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


def _answer_scores(name: str, model: ResponseModel, feat: pd.DataFrame, part, cond,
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


_MODEL_SPEC_KEYS = ("beta", "gamma", "sigma_u", "sigma_v", "tau")
"""What every instrument of a response model holds (``z_sd`` too, possibly None)."""


def _check_model(model, name: str = "model") -> None:
    """Refuse what is not a whole response model (``load_model()`` or ``calibrate(...)``)."""
    what = (f"must be a response model (hrc.response.load_model() or hrc.calibration.calibrate(...)) with 'scaling' and "
            f"'instruments' for {', '.join(QUESTIONNAIRES)}")
    if not (isinstance(model, dict) and isinstance(model.get("scaling"), dict)
            and isinstance(model.get("instruments"), dict) and set(QUESTIONNAIRES) <= set(model["instruments"])):
        raise ValueError(f"{name} is invalid: {what}")
    for ins in QUESTIONNAIRES:
        spec = model["instruments"][ins]
        missing = [k for k in (*_MODEL_SPEC_KEYS, "z_sd") if not isinstance(spec, dict) or k not in spec]
        if missing:
            raise ValueError(f"{name} is invalid: instrument {ins!r} lacks {', '.join(missing)}; {what}")


def load_model(path: str | Path | None = None) -> ResponseModel:
    """The calibrated response model (``assets/response_model.json``)."""
    path = MODEL_PATH if path is None else Path(path)
    if not path.exists():
        raise ValueError(f"no response model at {path}: run `{REFIT_COMMAND}` first")
    with open(path) as fh:
        return json.load(fh)


def save_model(model: ResponseModel, path: str | Path | None = None) -> Path:
    path = MODEL_PATH if path is None else Path(path)
    with open(path, "w") as fh:
        json.dump(model, fh, indent=2)
        fh.write("\n")
    return path


def answer_questionnaires(study_df: pd.DataFrame, model: ResponseModel, seed) -> tuple[pd.DataFrame, pd.DataFrame]:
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


def rescore(study_df: pd.DataFrame, model: ResponseModel, seed: int = 0) -> pd.DataFrame:
    """The same trials with questionnaire answers redrawn from ``model`` (e.g. a fresh calibration)."""
    _check_model(model)
    seed = _checks.seed(seed, "seed")
    scores, _ = answer_questionnaires(study_df, model, np.random.SeedSequence([int(seed), 0xA115]))
    out = study_df.copy()
    for col in scores.columns:
        out[col] = scores[col].to_numpy()
    return out


def _identity_model() -> ResponseModel:
    """A neutral model used only to run the physics before the first calibration (``hrc calibrate``)."""
    inst = {name: {"beta": {"intercept": (q.lo + q.hi) / 2, **dict.fromkeys(FLAGS, 0.0)}, "gamma": 0.0,
                   "sigma_u": 0.0, "sigma_v": 0.0, "tau": dict.fromkeys(CONDITIONS, 0.0), "z_sd": None}
            for name, q in QUESTIONNAIRES.items()}
    return {"scaling": {}, "instruments": inst}
