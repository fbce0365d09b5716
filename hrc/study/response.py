"""The questionnaire response model: what the participant lived through in a trial, turned into
answers.

Item answers are driven by an experience index of standardised trial features (``features``,
``EXPERIENCE``), flags for what was shown (``FLAGS``: autonomy, display, faces), participant effects
(a shared one and a random slope on ``SLOPE_FLAG``) and noise, rounded and clipped to each
instrument's scale and scored like the instrument (``hrc.study.questionnaires``). Two experience
features and both flags are zero outside some conditions by construction (only C1 has a wheel,
only C4 shows faces): ``BY_CONSTRUCTION`` says which and why each stays. ``null_features`` removes
or scrambles the lived experience for the null models of ``hrc.study.power.decision_classes``. Two kinds of model share
this code: the pooled model (shipped, ``assets/response_model.json``; experience standardised over
the whole table, so what a controller does moves the condition means) and the "within" model
(standardised within each condition, kept for comparison). ``hrc.study.calibration`` fits both;
``load_model`` / ``save_model`` read and write them; ``answer_questionnaires`` and ``rescore`` draw
the answers.

A model is a frozen :class:`ResponseModel` (one :class:`InstrumentSpec` per instrument); it also
reads by key like the JSON it is stored as (``model["instruments"]``), and a dict of that JSON is
accepted wherever a model is, checked by ``ResponseModel.from_dict`` (``_check_model``).
"""
from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .. import _checks, conditions
from ..conditions import CONDITIONS
from ..stats import ASSETS
from .questionnaires import QUESTIONNAIRES

MODEL_PATH = ASSETS / "response_model.json"
REFIT_COMMAND = ("python -m hrc calibrate --save-study assets/study_default.csv "
                 "--save-fixed assets/study_fixed_order.csv")
"""The command that refits the shipped model and rewrites the shipped study tables."""


class _ReadsLikeJSON(Mapping):
    """Read access by key, as the JSON the model is stored as (``model["instruments"]["trust"]["beta"]``):
    the keys are the fields that are set (not None), in the asset's order."""

    def __getitem__(self, key: str):
        if key in self._keys():
            return getattr(self, key)
        raise KeyError(key)

    def __iter__(self):
        return iter(self._keys())

    def __len__(self) -> int:
        return len(self._keys())

    def _keys(self) -> list[str]:
        return [f.name for f in dataclasses.fields(self) if getattr(self, f.name) is not None]


@dataclass(frozen=True, eq=False)
class InstrumentSpec(_ReadsLikeJSON):
    """One instrument of a response model: eta = X beta + gamma z + u + v g + tau e (``hrc.study.calibration``)."""

    gamma: float                             # weight of the experience index (chosen: from SHARE_EXPERIENCE)
    z_sd: float | dict | None                # sd of the raw index: pooled one number, within one per condition
    sigma_u: float                           # sd of the participant effect
    sigma_v: float                           # sd of the participant slope on SLOPE_FLAG
    tau: dict                                # residual sd per condition
    fit: dict | None = None                  # moments the fit reached (ms_error, epsilon, var)
    beta: dict | None = None                 # intercept and one coefficient per flag
    mean_fit: dict | None = None             # pooled only: the paper's and the model's condition means

    REQUIRED = ("beta", "gamma", "sigma_u", "sigma_v", "tau", "z_sd")
    """What every instrument holds (``z_sd`` possibly None)."""

    def __post_init__(self):
        for name in ("gamma", "sigma_u", "sigma_v"):
            _checks.nonnegative(getattr(self, name), name)
        if not (isinstance(self.tau, Mapping) and set(CONDITIONS) <= set(self.tau)):
            raise ValueError(f"tau = {self.tau!r:.80} is invalid: must map each of {', '.join(CONDITIONS)} to an sd")
        for c in CONDITIONS:
            _checks.nonnegative(self.tau[c], f"tau[{c!r}]")
        if self.beta is not None and not (isinstance(self.beta, Mapping) and "intercept" in self.beta):
            raise ValueError(f"beta = {self.beta!r:.80} is invalid: must map 'intercept' and each flag to a number")


@dataclass(frozen=True, eq=False)
class ResponseModel(_ReadsLikeJSON):
    """A response model as ``calibrate`` / ``calibrate_within`` return it and the asset stores it
    (``to_dict`` writes the asset's JSON, key for key and in its order; ``from_dict`` checks it)."""

    kind: str = "within"                     # "pooled" (shipped) or "within"
    command: str | None = None               # REFIT_COMMAND
    share_experience: float | None = None
    slope_flag: str | None = None
    flags: list | None = None                # None: all of FLAGS
    scaling: dict = dataclasses.field(default_factory=dict)   # pooled: feature -> (mean, sd); within: per condition
    experience_weights: dict | None = None
    item_noise: dict | None = None
    tlx_offsets: list | None = None
    instruments: dict = dataclasses.field(default_factory=dict)   # name -> InstrumentSpec
    fitted_on: dict | None = None            # n_participants and seed of the fitted study (hrc calibrate)

    def __post_init__(self):
        _checks.choice(self.kind, "kind", ("pooled", "within"))
        if not isinstance(self.scaling, Mapping):
            raise ValueError(f"scaling = {self.scaling!r:.80} is invalid: must be a dict of feature scalings")
        if not (isinstance(self.instruments, Mapping)
                and all(isinstance(v, InstrumentSpec) for v in self.instruments.values())):
            raise ValueError(f"instruments = {self.instruments!r:.80} is invalid: must map instrument names to "
                             "InstrumentSpec (ResponseModel.from_dict converts a JSON dict)")
        if self.flags is not None and not set(self.flags) <= set(FLAGS):
            raise ValueError(f"flags = {self.flags!r} is invalid: must be some of {', '.join(FLAGS)}")

    def to_dict(self) -> dict:
        """The model as JSON-ready nested dicts (what ``save_model`` writes)."""
        out = dict(self)
        out["instruments"] = {name: dict(spec) for name, spec in self.instruments.items()}
        return out

    @classmethod
    def from_dict(cls, d, name: str = "model") -> ResponseModel:
        """A whole model from its JSON dict, refused with a message naming ``name`` when it is not one."""
        what = (f"must be a response model (hrc.study.response.load_model() or hrc.study.calibration.calibrate(...)) with "
                f"'scaling' and 'instruments' for {', '.join(QUESTIONNAIRES)}")
        if not (isinstance(d, Mapping) and isinstance(d.get("scaling"), Mapping)
                and isinstance(d.get("instruments"), Mapping) and set(QUESTIONNAIRES) <= set(d["instruments"])):
            raise ValueError(f"{name} is invalid: {what}")
        unknown = sorted(set(d) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise ValueError(f"{name} is invalid: unknown key(s) {', '.join(map(repr, unknown))}; {what}")
        specs = {}
        for ins, spec in d["instruments"].items():
            missing = [k for k in InstrumentSpec.REQUIRED if not isinstance(spec, Mapping) or k not in spec]
            if missing:
                raise ValueError(f"{name} is invalid: instrument {ins!r} lacks {', '.join(missing)}; {what}")
            extra = sorted(set(spec) - {f.name for f in dataclasses.fields(InstrumentSpec)})
            if extra:
                raise ValueError(f"{name} is invalid: instrument {ins!r} has unknown key(s) {', '.join(extra)}")
            try:
                specs[ins] = spec if isinstance(spec, InstrumentSpec) else InstrumentSpec(**spec)
            except ValueError as err:
                raise ValueError(f"{name} is invalid: instrument {ins!r}: {err}") from None
        try:
            return cls(**{**d, "instruments": specs})
        except ValueError as err:
            raise ValueError(f"{name} is invalid: {err}") from None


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
display for the rise in trust). With the per-condition residual sds (``calibration.calibrate``) it
is one of two ways the model departs from sphericity toward the paper's Greenhouse-Geisser epsilon;
the fit may set its sd to ~0 where unequal spreads alone do better (trust and usability)."""


def _table(df, name: str, columns=()) -> pd.DataFrame:
    """``df`` if it is a DataFrame holding ``columns``; else a ValueError naming ``name`` and what lacks."""
    return _checks.table(df, name, columns, "a pandas DataFrame (a study table)")


MEASURE_COLUMNS = ("condition", "assembly_time_s", "wheel_changes", "wait_human_s", "wait_robot_s", "rms_sync",
                   "safety_stops", "time_worried_s", "mean_trust")
"""The trial measures ``features`` reads."""

BY_CONSTRUCTION = {
    "wheel_changes": "0 outside C1 by construction: only C1 has a wheel. Within C1 it counts real changes "
                     "(the initial setting is not one), so it varies with the worker's wheel style; its C1 "
                     "level follows the chosen wheel parameters (HumanParams wheel_*, p_competitive), not the "
                     "paper, and it carries a large part of the C2 - C1 workload and usability differences "
                     "(calibration.effect_decomposition says how much; most of the rest is desynchronisation, "
                     "rms_sync, measured alike in every condition)",
    "worried_seen": "0 outside C4 by construction: only C4 shows the robot's faces. Within C4 it is the share "
                    "of the trial a worried face was shown (a bored face is not counted: it says the robot "
                    "is waiting, not that the hand is unsafe, and gives no reason to distrust the robot)",
    "display": "a flag, 1 in C3 and C4 by construction (what was shown: the trust and performance display)",
    "faces": "a flag, 1 in C4 by construction (what was shown: the robot's faces)",
}
"""Every term of the response model that is zero outside some conditions by construction, and why
it stays (chapter 10 prints this). Every other experience feature (waiting, RMS of S_R - S_H,
safety stops, computed trust) is measured the same way in every condition."""


def features(measures: pd.DataFrame) -> pd.DataFrame:
    """Trial features the response model reads, from a table with the trial measures and ``condition``."""
    m = _table(measures, "measures", MEASURE_COLUMNS)
    T = m["assembly_time_s"].astype(float).clip(lower=1e-9)
    c = m["condition"].astype(str)
    out = pd.DataFrame({
        "wheel_changes": m["wheel_changes"].astype(float),
        "wait_human": m["wait_human_s"].astype(float) / T,
        "wait_robot": m["wait_robot_s"].astype(float) / T,
        "rms_sync": m["rms_sync"].astype(float),
        "safety_stops": m["safety_stops"].astype(float),
        "worried_seen": np.where(c.isin(FLAG_CONDITIONS["faces"]), m["time_worried_s"].astype(float) / T, 0.0),
        "mean_trust": m["mean_trust"].astype(float),
        **{f: c.isin(FLAG_CONDITIONS[f]).astype(float) for f in FLAGS},
    }, index=m.index)
    if not np.isfinite(out.to_numpy()).all():
        raise ValueError("trial measures give non-finite response-model features (check the trial log)")
    return out


def feature_scaling(feat: pd.DataFrame, cond) -> dict:
    """Per condition and feature: (mean, sd) over the participants, the standardisation of ``experience_index``."""
    cond = _conditions_of(_table(feat, "feat"), cond)
    return {c: {f: (float(feat[f][cond == c].mean()), float(feat[f][cond == c].std(ddof=0)))
                for f in feat.columns} for c in CONDITIONS}


def _conditions_of(feat: pd.DataFrame, cond) -> np.ndarray:
    """``cond`` as one condition name per row of ``feat``."""
    cond = np.asarray(cond).astype(str)
    if cond.shape != (len(feat),):
        raise ValueError(f"cond is invalid: must hold one condition per row of feat ({len(feat)}), got shape {cond.shape}")
    return cond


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
    _table(feat, "feat", EXPERIENCE[_checks.choice(name, "name", tuple(EXPERIENCE))])
    _conditions_of(feat, cond)
    if not isinstance(scaling, Mapping):
        raise ValueError(f"scaling = {scaling!r:.60} is invalid: must be a dict (feature_scaling's)")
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
    ins, spec = QUESTIONNAIRES[name], model.instruments[name]
    cond = np.asarray(cond).astype(str)
    flags = tuple(FLAGS if model.flags is None else model.flags)
    b = spec.beta
    X = np.column_stack([np.ones(len(feat))] + [feat[f].to_numpy(float) for f in flags])
    beta = np.array([b["intercept"]] + [b[f] for f in flags])
    if model.kind == "pooled":
        z = _pooled_raw(feat, name, model.scaling) / spec.z_sd if spec.z_sd else np.zeros(len(feat))
    else:
        z = experience_index(feat, name, cond, model.scaling, spec.z_sd)
    uniq, inv = np.unique(np.asarray(part).astype(str), return_inverse=True)
    u = rng.normal(0.0, spec.sigma_u, len(uniq))[inv]
    v = rng.normal(0.0, spec.sigma_v, len(uniq))[inv] * feat[SLOPE_FLAG].to_numpy(float)
    tau = np.array([spec.tau[c] for c in cond])
    eta = X @ beta + spec.gamma * z + u + v + tau * rng.normal(0.0, 1.0, len(feat))
    offs = np.array(TLX_OFFSETS) if name == "workload" else np.zeros(ins.n_items)
    raw = eta[:, None] + offs[None, :] + rng.normal(0.0, ITEM_NOISE[name], (len(feat), ins.n_items))
    if ins.reverse:                       # a distrust item is answered mirrored, then reverse-scored back
        idx = np.array(ins.reverse) - 1
        raw[:, idx] = ins.lo + ins.hi - raw[:, idx]
    ans = np.clip(ins.lo + ins.step * np.rint((raw - ins.lo) / ins.step), ins.lo, ins.hi)
    return ins.score(ans), ans


def draw_scores(name: str, model: ResponseModel, feat: pd.DataFrame, part, cond, rng: np.random.Generator,
                n_draws: int) -> np.ndarray:
    """``n_draws`` independent answer draws of one instrument at once, scored: an (n_draws, rows)
    array. The same model as :func:`_answer_scores` (participant effects per participant and draw,
    noise, item noise, rounding, clipping, reversal), drawn in one batch for the calibration's
    refinement and the null-model scoreboard (``hrc.study.power.decision_classes``); its stream differs
    from ``_answer_scores``', which the shipped answers use."""
    _checks.choice(name, "name", QUESTIONNAIRES)
    model = _check_model(model)
    n_draws = _checks.count(n_draws, "n_draws", 1, 100_000, "100000")
    ins, spec = QUESTIONNAIRES[name], model.instruments[name]
    cond = np.asarray(cond).astype(str)
    flags = tuple(FLAGS if model.flags is None else model.flags)
    b = spec.beta
    X = np.column_stack([np.ones(len(feat))] + [feat[f].to_numpy(float) for f in flags])
    fixed = X @ np.array([b["intercept"]] + [b[f] for f in flags])
    if model.kind == "pooled":
        z = _pooled_raw(feat, name, model.scaling) / spec.z_sd if spec.z_sd else np.zeros(len(feat))
    else:
        z = experience_index(feat, name, cond, model.scaling, spec.z_sd)
    uniq, inv = np.unique(np.asarray(part).astype(str), return_inverse=True)
    u = rng.normal(0.0, spec.sigma_u, (n_draws, len(uniq)))[:, inv]
    v = rng.normal(0.0, spec.sigma_v, (n_draws, len(uniq)))[:, inv] * feat[SLOPE_FLAG].to_numpy(float)
    tau = np.array([spec.tau[c] for c in cond])
    eta = fixed + spec.gamma * z + u + v + tau * rng.normal(0.0, 1.0, (n_draws, len(feat)))
    offs = np.array(TLX_OFFSETS) if name == "workload" else np.zeros(ins.n_items)
    raw = eta[:, :, None] + offs + rng.normal(0.0, ITEM_NOISE[name], (n_draws, len(feat), ins.n_items))
    if ins.reverse:
        idx = np.array(ins.reverse) - 1
        raw[:, :, idx] = ins.lo + ins.hi - raw[:, :, idx]
    return ins.score(np.clip(ins.lo + ins.step * np.rint((raw - ins.lo) / ins.step), ins.lo, ins.hi))


NULL_MODELS = ("participant_mean", "permuted")
"""The null models of the scoreboard (``null_features``): the lived experience removed (each
participant's features replaced by their own mean over the conditions), or scrambled (each
participant's trials permuted across the conditions)."""


def null_features(feat: pd.DataFrame, part, how: str, rng: np.random.Generator | None = None) -> pd.DataFrame:
    """The features of a null model: the experience features (``EXPERIENCE``'s) of every participant
    replaced by their own mean over the conditions (``how="participant_mean"``: who they are stays,
    what the conditions did to them goes), or their four trials permuted across the conditions at
    random (``"permuted"``, needs ``rng``). The flags (what was shown) stay with the condition."""
    _checks.choice(how, "how", NULL_MODELS)
    used = sorted({f for w in EXPERIENCE.values() for f in w})
    feat = _table(feat, "feat", used)
    part = np.asarray(part).astype(str)
    if part.shape != (len(feat),):
        raise ValueError(f"part is invalid: must hold one participant per row of feat ({len(feat)})")
    out = feat.copy()
    vals = feat[used].to_numpy(float)
    if how == "participant_mean":
        means = pd.DataFrame(vals).groupby(part).transform("mean").to_numpy()
        out[used] = means
        return out
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng is invalid: the permuted null model needs a numpy Generator")
    new = vals.copy()
    for p in np.unique(part):
        rows = np.flatnonzero(part == p)
        new[rows] = vals[rng.permutation(rows)]
    out[used] = new
    return out


POOLED_FLAGS = ("display", "faces")
"""Flags of the pooled model: only what the paper credits to what was *shown*: the trust and
performance display of C3 and C4 (Section VI-C) and the robot's faces in C4. Manual against
autonomous speed (C1 against C2) has no flag: it must come from what the worker lived through."""


def pooled_scaling(feat: pd.DataFrame) -> dict:
    """(mean, sd) of every experience feature over the whole table (all conditions pooled)."""
    used = sorted({f for w in EXPERIENCE.values() for f in w})
    _table(feat, "feat", used)
    return {f: (float(feat[f].mean()), float(feat[f].std(ddof=0))) for f in used}


def _pooled_raw(feat: pd.DataFrame, name: str, scaling: dict) -> np.ndarray:
    """sum_f w_f (x_f - mean_f) / sd_f with the pooled (mean, sd) of ``scaling``."""
    z = np.zeros(len(feat))
    for f, w in EXPERIENCE[name].items():
        mu, sd = scaling.get(f, (0.0, 0.0))
        if sd > 0:
            z += w * (feat[f].to_numpy(float) - mu) / sd
    return z


def _check_model(model, name: str = "model") -> ResponseModel:
    """``model`` as a :class:`ResponseModel` (a dict of its JSON is converted), refused when it is not
    a whole model (``load_model()`` or ``calibrate(...)``)."""
    return model if isinstance(model, ResponseModel) else ResponseModel.from_dict(model, name)


def load_model(path: str | Path | None = None) -> ResponseModel:
    """The calibrated response model (``assets/response_model.json``)."""
    path = MODEL_PATH if path is None else Path(path)
    if not path.exists():
        raise ValueError(f"no response model at {path}: run `{REFIT_COMMAND}` first")
    with open(path) as fh:
        return ResponseModel.from_dict(json.load(fh), f"the response model at {path}")


def save_model(model: ResponseModel, path: str | Path | None = None) -> Path:
    path = MODEL_PATH if path is None else Path(path)
    with open(path, "w") as fh:
        json.dump(_check_model(model).to_dict(), fh, indent=2)
        fh.write("\n")
    return path


def answer_questionnaires(study_df: pd.DataFrame, model: ResponseModel, seed) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Draw item-level answers for every row of a study table and score them.

    Returns (scores, items): ``scores`` has the columns workload_tlx, trust_jian, usability_ibm
    aligned with ``study_df``; ``items`` is long (row, instrument, item, answer). Deterministic
    for ``seed`` (an int or a SeedSequence).
    """
    model = _check_model(model)
    feat = features(_table(study_df, "study_df", ("participant",)))
    if not isinstance(seed, np.random.SeedSequence):
        seed = _checks.seed(seed, "seed")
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
    seed = _checks.seed(seed, "seed")
    _table(study_df, "study_df", ("participant",))
    model = _check_model(model)
    scores, _ = answer_questionnaires(study_df, model, np.random.SeedSequence([int(seed), 0xA115]))
    out = study_df.copy()
    for col in scores.columns:
        out[col] = scores[col].to_numpy()
    return out


def identity_model() -> ResponseModel:
    """A neutral model used only to run the physics before the first calibration (``hrc calibrate``)."""
    inst = {name: InstrumentSpec(beta={"intercept": (q.lo + q.hi) / 2, **dict.fromkeys(FLAGS, 0.0)}, gamma=0.0,
                                 sigma_u=0.0, sigma_v=0.0, tau=dict.fromkeys(CONDITIONS, 0.0), z_sd=None)
            for name, q in QUESTIONNAIRES.items()}
    return ResponseModel(scaling={}, instruments=inst)
