"""How much do our choices decide? A global sensitivity analysis of the study's decisions (issue 33).

Every number in :mod:`hrc.params` says whether the paper gives it or we chose it. This module takes
the chosen numbers an expert could dispute (:data:`FACTORS`, each with the range an expert would
defend and why, like params' source texts; :data:`LEFT_OUT` says why the other candidates are not
among them) and asks, decision by decision, which of them flip the reproduction's verdicts.

Two stages, because they cost very differently:

* **trials** (``stage="trials"``): factors that change the simulated trials (v_phys, pace_cv, the
  learning rate, mocap noise and dropout, L_S, the S_scale of eq. (15), the T_min rule's quantile,
  the training length, the intrusion rate). A point is a whole study: the training blocks, 4 n
  closed-loop trials, the response model refitted to them (``calibration.calibrate``, as
  ``hrc calibrate`` refits it) and its answers. They are screened by Morris' elementary effects
  (SALib: ``SALib.sample.morris`` / ``SALib.analyze.morris``, :func:`morris_design`) with few
  trajectories and common random numbers: every point runs the same participants (one population
  seed) with the same trial seeds, so a step of a trajectory shows the factor's effect, not a new draw.
* **answers** (``stage="answers"``): factors of the response model only (``SHARE_EXPERIENCE``).
  They reuse the trials: a Morris step that moves only them reruns no trial (the trials of a point
  are keyed by its trial factors), and :func:`answer_sweep` runs a fine grid on the shipped 20-
  participant trials in seconds (one factor: a grid is exact where Sobol's indices would be trivial).

Outputs per point (:func:`point_outputs`): every decision of ``stats.reproduction_table`` against
the paper (1 agree, 0 not), the questionnaire decisions' agreement share over fresh answer draws
(``power.agreement_rates``), F and partial eta squared of every measure, and the mean v_avg and
assembly time per condition. The result (:func:`run_sensitivity`, ``hrc sensitivity``): Morris mu*,
mu, sigma per output (:func:`morris_indices`), per decision the steps that flip it and where
(:func:`flips`, :func:`flip_table`), and the share of the design's points in which each of the
paper's decisions holds (:func:`holds_share`).

Points are independent studies run through the same executor path as ``hrc power`` (a dask
LocalCluster by default, ``--scheduler`` for a cluster), their trials kept in a
``hrc.study.resume.TrialStore`` (resumable), and the result is the same for a seed whatever the
executor. The shipped result, ``hrc/assets/sensitivity.json``, is written by :data:`SHIPPED_COMMAND`.
"""
from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hrc import _checks, human
from hrc.conditions import CONDITIONS
from hrc.params import DEFAULT, Params
from hrc.stats import ASSETS, SUBJECTIVE, load_paper, reproduction_table

SENSITIVITY_PATH = ASSETS / "sensitivity.json"
SHIPPED_COMMAND = ("nice -n 10 python -m hrc sensitivity --participants 4 --trajectories 2 "
                   "--factors all --workers 2 --out out/sensitivity --save hrc/assets/sensitivity.json")
"""The one command that writes the shipped result (see :func:`load_shipped` for what it holds): every
factor of :data:`FACTORS`, 2 trajectories (24 points; a step of share_experience reuses the trials of the
point before), 4 participants per point (the fewest Mauchly's test allows): a screening that runs on two
cores in well under an hour (its cost is in the record it writes). More trajectories and 20 participants
is for a cluster: :func:`full_design_estimate`."""
STAGES = ("trials", "answers")


@dataclasses.dataclass(frozen=True)
class Factor:
    """One chosen number the analysis varies: its range [lo, hi] (each end defended in ``why``), the
    stage it changes (``trials`` or ``answers``), its default and whether it is a whole number."""

    name: str
    lo: float
    hi: float
    default: float
    stage: str
    what: str
    why: str
    integer: bool = False

    def __post_init__(self) -> None:
        if not (self.lo < self.hi and self.lo <= self.default <= self.hi):
            raise ValueError(f"Factor {self.name}: needs lo < hi and the default inside [lo, hi]")
        _checks.choice(self.stage, "stage", STAGES)


FACTORS: dict[str, Factor] = {f.name: f for f in (
    Factor("v_phys", 0.3, 0.5, 0.4, "trials", "ControlParams.v_phys (m/s behind v = 1)",
           "chosen range: 0.3 m/s is a cautious collaborative approach speed, 0.5 m/s the brisk end of what a "
           "Baxter arm near a person is run at; it is the one scale of the objective measures set against the "
           "paper (C2's mean v_avg near 0.5). S_scale follows v_phys by its equal-effect rule (times "
           "S_scale_factor)"),
    Factor("S_scale_factor", -1.0, 1.0, 0.0, "trials", "log2 of MPCParams.S_scale / its equal-effect value",
           "chosen range: a factor 2 either way around hrc.nmpc.equal_effect_scale's value (0.1835 at 0.4 m/s); "
           "the rule equalises the two terms of eq. (15) 'at typical values', and a typical deviation held for "
           "half or twice the horizon moves the balance by about that factor"),
    Factor("pace_cv", 0.12, 0.30, 0.25, "trials", "HumanParams.pace_cv (trial-to-trial pace spread)",
           "chosen range: 0.12 (an earlier chosen value of the package) to 0.30 (a little above the shipped 0.25, "
           "itself chosen without a source); it sets the error term of the time ANOVAs and the velocity "
           "sphericity test"),
    Factor("learning_rate", 0.75, 0.95, 0.85, "trials", "HumanParams.learning_rate_mean (Wright's progress ratio)",
           "chosen range: the centre of Dutton & Thomas' (1984) survey (0.7-0.9) shifted toward slower learning "
           "for a task a worker already half knows; 0.95 is nearly no practice effect"),
    Factor("mocap_noise", 0.0005, 0.005, 0.002, "trials", "MocapParams.noise (m)",
           "chosen range: 0.5 mm (an active-marker system in a well-calibrated volume) to 5 mm (a cell with poor "
           "camera coverage); 2 mm is the chosen typical jitter"),
    Factor("mocap_dropout", 0.0, 0.05, 0.01, "trials", "MocapParams.dropout (share of frames lost)",
           "chosen range: no occlusion to 5 % of frames (a worker leaning over the part often hides the marker)"),
    Factor("L_S", 0.10, 0.22, 0.15, "trials", "EmotionParams.L_S (m, the safety index' distance)",
           "chosen range: a hand's width (10 cm) to just inside the 25 cm a startled hand withdraws "
           "(HumanParams.withdraw_dist must stay beyond L_S)"),
    Factor("T_min_quantile", 0.10, 0.50, 0.25, "trials", "quantile of T_min_from_reports (the T_min rule)",
           "chosen range: from the lower decile (the synthetic rule's 0.1, hrc.trust.T_MIN_QUANTILE) to the "
           "median of the nominal training reports; the shipped rule takes the lower quartile"),
    Factor("n_training", 9, 15, 12, "trials", "TaskParams.n_training (products in the training block)",
           "chosen range: 12 +- 3 products (9 still holds the slow, nominal and one fast product of the "
           "excitation; 15 is about as long as a session affords); whole numbers, 4 Morris levels = 9, 11, 13, 15",
           integer=True),
    Factor("intrusion_rate", 0.01, 0.06, 0.03, "trials", "HumanParams.intrusion_rate_mean (1/s)",
           "chosen range: a third to twice the chosen one reach toward the robot per trial of idle time"),
    Factor("share_experience", 0.10, 0.50, 0.25, "answers", "response.SHARE_EXPERIENCE",
           "chosen range: the lived experience explains a tenth to a half of the paper's within-condition "
           "variance; the workload differences between conditions grow with it (the answer sweep draws them)"),
)}
"""The chosen numbers the analysis varies, each over the range its ``why`` defends."""

LEFT_OUT = {
    "Q / R": "paper (Section IV-A: equal weights); the balance they set is S_scale's, which is varied",
    "ITEM_NOISE": "the fit (calibration.calibrate) takes the item noise out of the paper's variance targets: "
                  "more noise is less residual sd, the same total; and answering reads the module constant, "
                  "not the model, so it cannot be varied per point without a refactor",
    "EXPERIENCE weights": "the signs are the instruments' meaning; the sizes are a module constant read globally "
                          "by answering (as ITEM_NOISE); SHARE_EXPERIENCE scales the whole index and is varied",
    "SLOPE_FLAG, TLX_OFFSETS": "a categorical choice and offsets that cancel in a within-subject test",
    "trust weights w1..w4, T0, a, b, c": "the participants' trust is identified per participant from their "
                                         "training; the population centre moves everyone alike",
    "wheel parameters (p_competitive, wheel_*)": "C1 only; a next round (their effect runs through "
                                                 "wheel_changes, response.BY_CONSTRUCTION)",
    "assembly_time_mean, peak_speed_mean": "they scale every condition's times alike; a next round",
    "N, Ts, dt_physics, solver settings": "numerics, tested against their references (chapter 11), not choices of "
                                          "the model",
}
"""Candidates that are not factors, and why."""

MORRIS_LEVELS = 4
"""Levels of the Morris grid (chosen: the usual p = 4 with a jump of p / (2 (p - 1)) = 2/3 of the range)."""
ANSWER_DRAWS = 100
"""Fresh answer draws per point for the questionnaire decisions' agreement shares (Monte Carlo error
<= 0.05 on a share)."""
ANSWER_SEED = 0
"""The answers' seed at every point (common random numbers: the same answer noise everywhere)."""
MAX_POINTS = 2000
"""The most points a design may have (each is a whole study)."""
POINTS_IN_FLIGHT = 4
"""Points whose trials are in the executor at once (more for a larger cluster, see ``hrc sensitivity``)."""


# --------------------------------------------------------------------------- the design
def _factor_names(names) -> list[str]:
    if names is None:
        return list(FACTORS)
    if isinstance(names, str) or not hasattr(names, "__iter__"):
        raise ValueError(f"factors = {names!r} is invalid: must be a list of factor names ({', '.join(FACTORS)})")
    names = list(names)
    bad = [n for n in names if n not in FACTORS]
    if bad or not names or len(set(names)) != len(names):
        raise ValueError(f"factors = {names!r} is invalid: must be distinct names among {', '.join(FACTORS)}, "
                         "at least one")
    if len(names) < 2:
        raise ValueError(f"factors = {names!r} is invalid: Morris screening needs at least two factors")
    return names


def problem(names=None) -> dict:
    """The SALib problem of the factors ``names`` (default all of :data:`FACTORS`)."""
    names = _factor_names(names)
    return {"num_vars": len(names), "names": names, "bounds": [[FACTORS[n].lo, FACTORS[n].hi] for n in names]}


def morris_design(names=None, trajectories: int = 2, seed: int = 0, levels: int = MORRIS_LEVELS) -> pd.DataFrame:
    """The Morris design (SALib ``sample.morris``): ``trajectories`` x (k + 1) points, one row each,
    one column per factor, in trajectory order; an integer factor's levels are whole numbers (its
    bounds are chosen so that they are). Deterministic for a seed."""
    from SALib.sample import morris

    prob = problem(names)
    trajectories = _checks.count(trajectories, "trajectories", 2, 200, "200 (sigma needs at least 2)")
    seed = _checks.seed(seed, "seed")
    levels = _checks.count(levels, "levels", 2, 16, "16")
    if trajectories * (prob["num_vars"] + 1) > MAX_POINTS:
        raise ValueError(f"trajectories = {trajectories} is invalid: {trajectories * (prob['num_vars'] + 1)} points "
                         f"exceed MAX_POINTS = {MAX_POINTS}")
    X = morris.sample(prob, N=trajectories, num_levels=levels, seed=seed)
    d = pd.DataFrame(X, columns=prob["names"])
    for n in prob["names"]:
        # SALib scales the unit grid to [lo, hi] in floating point: lo + 1 * (hi - lo) can land an ulp outside
        d[n] = d[n].clip(FACTORS[n].lo, FACTORS[n].hi)
        if FACTORS[n].integer:
            if not np.allclose(d[n], np.round(d[n]), atol=1e-9):
                raise ValueError(f"factor {n} is a whole number but {levels} levels on [{FACTORS[n].lo:g}, "
                                 f"{FACTORS[n].hi:g}] are not whole numbers")
            d[n] = np.round(d[n]).astype(int)
    return d


def point_params(point: dict, base: Params = DEFAULT) -> Params:
    """The parameters of one point: ``base`` with the point's trial factors set (factors it does not
    name keep their defaults; S_scale is the equal-effect value at the point's v_phys times
    2 ** S_scale_factor, so it follows v_phys as the rule says)."""
    from hrc.nmpc.model import equal_effect_scale

    if not isinstance(point, dict):
        raise ValueError(f"point = {point!r:.80} is invalid: must be a dict of factor values, not {_checks.kind(point)}")
    unknown = [k for k in point if k not in FACTORS]
    if unknown:
        raise ValueError(f"point is invalid: {', '.join(map(repr, unknown))} is not a factor (among "
                         f"{', '.join(FACTORS)})")
    base = _checks.params(base, "base")
    v = {n: _checks.number(point.get(n, FACTORS[n].default), f"point[{n!r}]") for n in FACTORS}
    r = dataclasses.replace
    p = r(base, control=r(base.control, v_phys=v["v_phys"]),
          human=r(base.human, pace_cv=v["pace_cv"], learning_rate_mean=v["learning_rate"],
                  intrusion_rate_mean=v["intrusion_rate"]),
          mocap=r(base.mocap, noise=v["mocap_noise"], dropout=v["mocap_dropout"]),
          emotion=r(base.emotion, L_S=v["L_S"]),
          task=r(base.task, n_training=int(round(v["n_training"]))))
    scale = equal_effect_scale(p) * 2.0 ** v["S_scale_factor"]
    return r(p, mpc=r(p.mpc, S_scale=float(scale)))


def _trial_key(point: dict) -> tuple:
    """What determines a point's trials: its trial-stage factors (answer factors reuse the trials)."""
    return tuple(round(float(point.get(n, f.default)), 12) for n, f in FACTORS.items() if f.stage == "trials")


# --------------------------------------------------------------------------- one point
@dataclasses.dataclass(frozen=True)
class PointTrial:
    """``trial_fn`` of a point's study (picklable): the participant redrawn from the point's
    ``HumanParams`` with the same stream (``hrc.human.population_member(i, n, seed, params)``:
    common random numbers, only the trait means differ), then ``hrc.trial.run_trial``; the trial's
    CPU time is added to its measures as ``cpu_s`` (for the cost, never for an output).

    (Written when ``hrc.study.run_study`` drew its population from the default ``HumanParams``; it
    now draws from ``params.human``, so the redraw gives the participant it is handed, and is kept so
    that the points' trials stay as they were run.)"""

    n: int
    seed: int
    max_time: float = 600.0

    def __post_init__(self) -> None:
        _checks.integer(self.n, "n", 1)
        _checks.seed(self.seed)
        _checks.positive(self.max_time, "max_time", "s")

    def __call__(self, participant, condition, **kw):
        from hrc.trial import run_trial

        params = kw.get("params", DEFAULT)
        person = human.population_member(int(participant.index), self.n, self.seed, params)
        t0 = time.process_time()
        res = run_trial(person, condition, max_time=self.max_time, **kw)
        res.measures["cpu_s"] = time.process_time() - t0
        return res


@dataclasses.dataclass(frozen=True)
class PointTraining:
    """``training_fn`` of a point's study (picklable): the study's training block
    (``hrc.study.training_block``) of the redrawn participant, with T_min by
    ``hrc.trust.T_min_from_reports`` at the point's ``quantile`` on the nominal products; the record
    of ``hrc.study.training_record`` plus ``cpu_s``."""

    n: int
    seed: int
    quantile: float = 0.25

    def __post_init__(self) -> None:
        _checks.integer(self.n, "n", 1)
        _checks.seed(self.seed)
        _checks.probability(self.quantile, "quantile")

    def __call__(self, participant, ss, params, trial_fn):
        from hrc import study, trust

        t0 = time.process_time()
        person = human.population_member(int(participant.index), self.n, self.seed, params)
        block = study.training_block(person, ss, params, trial_fn)
        rec = study.training_record(block)
        if rec["identified"]:
            rep = block["reports"]
            nominal = ((rep["v_lo"] <= 0.0) & (rep["v_hi"] >= 1.0)).to_numpy()
            rec["T_min"] = trust.T_min_from_reports(rep["T_report"].to_numpy(), nominal, q=self.quantile,
                                                    T_bar=params.mpc.T_bar)
        rec["cpu_s"] = time.process_time() - t0
        return rec


def point_outputs(study_df: pd.DataFrame, share: float, paper: dict | None = None,
                  n_draws: int = ANSWER_DRAWS, refine: int = 8) -> dict:
    """The outputs of one point from its trials: the response model refitted to them at ``share``
    (``calibration.calibrate``), its answers (seed :data:`ANSWER_SEED`), then every decision of
    ``stats.reproduction_table`` against the paper (``decision|measure|quantity``: 1 agree, 0 not),
    the questionnaire decisions' agreement share over ``n_draws`` answer draws
    (``share|measure|decision``), ``F|measure`` and ``eta2p|measure``, and the means
    ``mean|v_avg|C1`` ... ``mean|assembly_time_s|C4``. ``refine``: the fit's refinement passes
    (``calibration.calibrate``'s, 8 as ``hrc calibrate`` fits; fewer only for quick checks)."""
    from hrc.study import calibration, power, response

    paper = load_paper() if paper is None else paper
    model = calibration.calibrate(study_df, paper, share=float(share), refine=refine)
    df = response.rescore(study_df, model, seed=ANSWER_SEED)
    out: dict = {}
    for name, spec in paper["measures"].items():      # one measure at a time: an undefined test is NaN
        try:
            table = reproduction_table(df, {**paper, "measures": {name: spec}})
        except ValueError:                             # no error variance (e.g. every trial cut at max_time)
            continue
        for r in table.itertuples():
            if r.test:
                out[f"decision|{r.measure}|{r.quantity}"] = float(bool(r.agree))
            elif r.quantity in ("F", "eta2p"):
                out[f"{r.quantity}|{r.measure}"] = float(r.package)
    rates = power.agreement_rates(df, model, n_draws=n_draws, seed=ANSWER_SEED, paper=paper)
    for r in rates.itertuples():
        if r.decision != "all of the above":
            out[f"share|{r.measure}|{r.decision}"] = float(r.agree_share)
    for col in ("v_avg", "assembly_time_s"):
        m = df.groupby("condition")[col].mean()
        for c in CONDITIONS:
            out[f"mean|{col}|{c}"] = float(m[c])
    return out


# --------------------------------------------------------------------------- the run
def _manifest(design: pd.DataFrame, n: int, seed: int, max_time: float, base: Params) -> dict:
    from hrc.study import resume

    return {"what": "trials of hrc.study.sensitivity.run_sensitivity", "n_participants": int(n), "seed": int(seed),
            "max_time": float(max_time), "params_sha256": resume.params_hash(base),
            "factors": list(design.columns), "points": [[float(x) for x in row] for row in design.to_numpy()]}


def _run_trial_point(job: tuple) -> tuple[pd.DataFrame, float]:
    """The study of one distinct trial point (in the driver thread; its trials in ``executor``):
    its table (without the cpu column) and the CPU seconds of its trials and training blocks."""
    from hrc import study
    from hrc.study import resume

    u, point, n, seed, max_time, base, executor, store, stop = job
    params = point_params(point, base)
    q = float(point.get("T_min_quantile", FACTORS["T_min_quantile"].default))
    view = store.view(f"t{u:03d}_")
    df = study.run_study(n, seed, executor=executor, workers=1, params=params, progress=False,
                         trial_fn=PointTrial(n, seed, max_time), training_fn=PointTraining(n, seed, q),
                         keep=view, stop=stop)
    t_store = resume.TrialStore(view.folder / "training", view.manifest, prefix=view.prefix)
    cpu = float(df["cpu_s"].sum())
    for i in range(n):
        rec = t_store.load(f"P{i:02d}_training", {"participant": i, "condition": "training", "seed": int(seed)})
        cpu += float(rec.get("cpu_s", 0.0)) if rec else 0.0
    timing = [c for c in ("cpu_s", "wall_time_s", "mpc_solve_ms_median") if c in df.columns]
    return df.drop(columns=timing), cpu


def run_sensitivity(design: pd.DataFrame, n_participants: int = 4, seed: int = 0, executor=None,
                    base: Params = DEFAULT, max_time: float = 600.0, keep: str | Path | None = None,
                    in_flight: int = POINTS_IN_FLIGHT, progress: bool = False, paper: dict | None = None,
                    n_draws: int = ANSWER_DRAWS, refine: int = 8) -> dict:
    """Run every point of ``design`` (:func:`morris_design`'s table; columns are factor names, a
    factor left out keeps its default) and return the outputs and their analysis.

    Each distinct trial point (its trial factors; :func:`_trial_key`) is a study of
    ``n_participants`` (population seed ``seed`` at every point: common random numbers) run by
    ``hrc.study.run_study`` with its trials in ``executor`` (any ``concurrent.futures`` executor, a
    dask ``Client`` too; None: this process), ``in_flight`` points at once; then every point's
    outputs (:func:`point_outputs`) at its answer factors. ``keep`` (a folder) keeps every trial as
    it finishes under a manifest of the design, so a rerun resumes; without it a temporary folder is
    used. Returns a dict: ``design``, ``outputs`` (a DataFrame, one row per point),
    ``indices`` (:func:`morris_indices`), ``flips``, ``holds`` and ``cost`` (trials, CPU and wall
    seconds). Everything but ``cost`` is the same for a seed whatever the executor."""
    from hrc.study import resume

    design = _check_design(design)
    n_participants = _checks.count(n_participants, "n_participants", 4, 1000,
                                   "1000 (at least 4: Mauchly's test needs n > k - 1 = 3)")
    seed = _checks.seed(seed, "seed")
    max_time = _checks.positive(max_time, "max_time", "s")
    base = _checks.params(base, "base")
    in_flight = _checks.count(in_flight, "in_flight", 1, 1000, "1000")
    refine = _checks.count(refine, "refine", 0, 50, "50")
    if executor is not None and hasattr(executor, "get_executor") and not isinstance(executor, cf.Executor):
        executor = executor.get_executor()
    if executor is not None and not hasattr(executor, "submit"):
        raise ValueError("executor must be a concurrent.futures.Executor (an object with .submit)")
    paper = load_paper() if paper is None else paper
    points = design.to_dict("records")
    keys = [_trial_key(p) for p in points]
    distinct = list(dict.fromkeys(keys))
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="hrc-sensitivity-") as tmp:
        store = resume.TrialStore(Path(tmp) if keep is None else keep,
                                  _manifest(design, n_participants, seed, max_time, base), name="keep")
        stop = threading.Event()
        jobs = [(u, points[keys.index(k)], n_participants, seed, max_time, base, executor, store, stop)
                for u, k in enumerate(distinct)]
        tables = _drive(jobs, executor, in_flight, progress, stop)
    cpu = sum(c for _, c in tables.values())
    rows = []
    for p, k in zip(points, keys):
        share = float(p.get("share_experience", FACTORS["share_experience"].default))
        rows.append(point_outputs(tables[distinct.index(k)][0], share, paper, n_draws, refine))
    outputs = pd.DataFrame(rows)
    wall = time.perf_counter() - t0
    n_trials = len(distinct) * n_participants * (len(CONDITIONS) + 1)
    cost = {"points": len(points), "trial_points": len(distinct), "participants": n_participants,
            "trials": n_trials, "study_trials": len(distinct) * n_participants * len(CONDITIONS),
            "training_blocks": len(distinct) * n_participants, "cpu_s": cpu, "wall_s": wall}
    return {"design": design, "outputs": outputs, "indices": morris_indices(design, outputs),
            "flips": flips(design, outputs), "holds": holds_share(outputs, paper), "cost": cost}


def _check_design(design) -> pd.DataFrame:
    if not isinstance(design, pd.DataFrame) or design.empty:
        raise ValueError("design is invalid: must be a non-empty DataFrame of points (hrc.study.sensitivity.morris_design)")
    _factor_names(list(design.columns))
    for n in design.columns:
        f = FACTORS[n]
        v = design[n].to_numpy()
        if not (np.issubdtype(v.dtype, np.number) and np.isfinite(v).all() and (v >= f.lo).all() and (v <= f.hi).all()):
            raise ValueError(f"design column {n} is invalid: every value must be a number in [{f.lo:g}, {f.hi:g}]")
    return design.reset_index(drop=True)


def _check_points(design) -> pd.DataFrame:
    """``design`` if it is a DataFrame of points whose columns are factors (the analysis's input)."""
    design = _checks.table(design, "design", what="a DataFrame of points (hrc.study.sensitivity.morris_design)")
    unknown = [c for c in design.columns if c not in FACTORS]
    if unknown:
        raise ValueError(f"design is invalid: its column(s) {', '.join(map(repr, unknown))} are not factors")
    return design


def _check_outputs(outputs, design: pd.DataFrame | None = None) -> pd.DataFrame:
    """``outputs`` if it is a DataFrame (one row per point of ``design`` when given)."""
    outputs = _checks.table(outputs, "outputs", what="a DataFrame of outputs, one row per point")
    if design is not None and len(outputs) != len(design):
        raise ValueError(f"outputs is invalid: it has {len(outputs)} rows for the design's {len(design)} points")
    return outputs


def _check_result(result, keys) -> dict:
    """``result`` if it is a dict holding ``keys`` (what run_sensitivity returns)."""
    if not isinstance(result, dict):
        raise ValueError(f"result = {result!r:.80} is invalid: must be the dict run_sensitivity returns, "
                         f"not {_checks.kind(result)}")
    missing = [k for k in keys if k not in result]
    if missing:
        raise ValueError(f"result is invalid: must be the dict run_sensitivity returns (it lacks {', '.join(missing)})")
    return result


def _drive(jobs: list, executor, in_flight: int, progress: bool, stop: threading.Event) -> dict:
    """Every distinct trial point's (table, cpu) by index: here one after another, or ``in_flight`` at
    once from driver threads (each submitting its trials to ``executor``); gathered by index, never by
    completion order; on an early end the running points cancel their pending trials."""
    from tqdm.auto import tqdm

    out: dict = {}
    bar = tqdm(total=len(jobs), desc="points", disable=not progress)
    try:
        if executor is None:
            for job in jobs:
                out[job[0]] = _run_trial_point(job)
                bar.update()
            return out
        driver = cf.ThreadPoolExecutor(max_workers=min(int(in_flight), len(jobs)))
        futs = {driver.submit(_run_trial_point, job): job[0] for job in jobs}
        try:
            for fut in cf.as_completed(futs):
                out[futs[fut]] = fut.result()
                bar.update()
        except BaseException:
            stop.set()
            for f in futs:
                f.cancel()
            raise
        finally:
            driver.shutdown(wait=True)
    finally:
        bar.close()
    return out


# --------------------------------------------------------------------------- the analysis
def steps(design: pd.DataFrame) -> list[tuple[int, int, str]]:
    """The Morris steps: (point before, point after, the factor that moved), consecutive points of a
    trajectory (k + 1 points each) that differ in exactly one factor."""
    design = _check_points(design)
    k = design.shape[1]
    X = design.to_numpy(float)
    out = []
    for t in range(len(X) // (k + 1)):
        for j in range(t * (k + 1), (t + 1) * (k + 1) - 1):
            moved = np.flatnonzero(~np.isclose(X[j], X[j + 1]))
            if len(moved) != 1:
                raise ValueError(f"design is not a Morris design: points {j} and {j + 1} differ in {len(moved)} factors")
            out.append((j, j + 1, design.columns[moved[0]]))
    return out


def elementary_effects(design: pd.DataFrame, y) -> dict[str, np.ndarray]:
    """Per factor, its elementary effects on output ``y`` (one value per point of ``design``):
    (y(after) - y(before)) / (x(after) - x(before)) over the factor's range, i.e. with x scaled to
    [0, 1] (as SALib's Morris does), one per trajectory."""
    y = np.asarray(y, float)
    if y.shape != (len(design),):
        raise ValueError(f"y is invalid: must hold one value per point of the design ({len(design)})")
    ee: dict[str, list] = {n: [] for n in design.columns}
    for a, b, n in steps(design):
        f = FACTORS[n]
        dx = (float(design[n].iloc[b]) - float(design[n].iloc[a])) / (f.hi - f.lo)
        ee[n].append((y[b] - y[a]) / dx)
    return {n: np.array(v) for n, v in ee.items()}


def morris_indices(design: pd.DataFrame, outputs: pd.DataFrame, levels: int = MORRIS_LEVELS) -> pd.DataFrame:
    """SALib's Morris analysis (``SALib.analyze.morris``) of every output column: one row per
    (output, factor) with mu, mu_star, sigma and mu_star_conf (bootstrap, seed 0), on the factor
    scaled to [0, 1]. An output that is constant has mu* = 0 for every factor."""
    from SALib.analyze import morris

    design, outputs = _check_points(design), _check_outputs(outputs, design)
    prob = problem(list(design.columns))
    X = design.to_numpy(float)
    rows = []
    for col in outputs.columns:
        y = outputs[col].to_numpy(float)
        if not np.isfinite(y).all():
            continue
        r = morris.analyze(prob, X, y, num_levels=levels, num_resamples=200, seed=0, print_to_console=False)
        for i, n in enumerate(prob["names"]):
            rows.append({"output": col, "factor": n, "mu": float(r["mu"][i]), "mu_star": float(r["mu_star"][i]),
                         "sigma": float(r["sigma"][i]), "mu_star_conf": float(r["mu_star_conf"][i])})
    return pd.DataFrame(rows, columns=["output", "factor", "mu", "mu_star", "sigma", "mu_star_conf"])


def flips(design: pd.DataFrame, outputs: pd.DataFrame) -> pd.DataFrame:
    """Every Morris step that flips a decision against the paper: the decision, the factor that moved,
    its value before and after, the other factors at that point, and whether the decision agreed
    before and after (1 / 0)."""
    design, outputs = _check_points(design), _check_outputs(outputs, design)
    rows = []
    dec = [c for c in outputs.columns if c.startswith("decision|")]
    for a, b, n in steps(design):
        for c in dec:
            ya, yb = outputs[c].iloc[a], outputs[c].iloc[b]
            if np.isfinite(ya) and np.isfinite(yb) and ya != yb:
                _, measure, quantity = c.split("|", 2)
                rows.append({"measure": measure, "decision": quantity, "factor": n,
                             "from": float(design[n].iloc[a]), "to": float(design[n].iloc[b]),
                             "agree_before": int(ya), "agree_after": int(yb),
                             "at": {m: float(design[m].iloc[a]) for m in design.columns if m != n}})
    return pd.DataFrame(rows, columns=["measure", "decision", "factor", "from", "to", "agree_before",
                                       "agree_after", "at"])


def holds_share(outputs: pd.DataFrame, paper: dict | None = None) -> pd.DataFrame:
    """Per decision: the share of the design's points at which it agrees with the paper (the Morris
    points lie on a grid spread over the whole box, so this is a coarse share of the box), and, for
    the questionnaire decisions, the mean agreement share over fresh answer draws."""
    outputs = _check_outputs(outputs)
    rows = []
    for c in outputs.columns:
        if not c.startswith("decision|"):
            continue
        _, measure, quantity = c.split("|", 2)
        s = f"share|{measure}|{quantity}"
        rows.append({"measure": measure, "decision": quantity, "holds_share": float(outputs[c].mean(skipna=True)),
                     "mean_draw_share": float(outputs[s].mean()) if s in outputs.columns else float("nan")})
    return pd.DataFrame(rows, columns=["measure", "decision", "holds_share", "mean_draw_share"])


#: The flip table's words for a decision no Morris step flips, by whether it agrees at every point or at none.
NEVER_FLIPS = {True: "never flips: agrees at every point", False: "never flips: agrees at no point"}


def _never_flips(holds_share: float) -> str:
    if not np.isfinite(holds_share):
        return "undefined at every point"
    if holds_share in (0.0, 1.0):
        return NEVER_FLIPS[holds_share == 1.0]
    return f"never flips: agrees at {holds_share:.0%} of the points (undefined at the others)"


def flip_table(result: dict) -> pd.DataFrame:
    """Per decision: the share of the box where it holds, and per factor how many of its Morris steps
    flip it (``k/m``), with where (the values of the step) in words. A decision no step flips says
    which of two things that is (:data:`NEVER_FLIPS`): it agrees with the paper at every point, or at none
    (at a small n mostly a lack of power, not a verdict)."""
    result = _check_result(result, ("design", "flips", "holds"))
    design, fl, holds = result["design"], result["flips"], result["holds"]
    per_factor = pd.Series([n for _, _, n in steps(design)]).value_counts()
    rows = []
    for h in holds.itertuples():
        f = fl[(fl["measure"] == h.measure) & (fl["decision"] == h.decision)]
        parts = []
        for n, g in f.groupby("factor", sort=False):
            where = "; ".join(f"{r['from']:.3g}->{r['to']:.3g} ({'holds' if r['agree_after'] else 'fails'})"
                              for _, r in g.iterrows())
            parts.append(f"{n} {len(g)}/{int(per_factor.get(n, 0))}: {where}")
        rows.append({"measure": h.measure, "decision": h.decision, "holds_share": h.holds_share,
                     "flipped by": " | ".join(parts) if parts else _never_flips(h.holds_share)})
    return pd.DataFrame(rows)


def answer_sweep(study_df: pd.DataFrame | None = None, shares=None, paper: dict | None = None,
                 n_draws: int = 2 * ANSWER_DRAWS) -> pd.DataFrame:
    """The answer stage alone on fixed trials (default the shipped 20-participant study): for each
    ``share`` of the experience index (default 0.10 .. 0.50 by 0.05), the response model refitted
    (``calibration.calibrate``) and :func:`point_outputs`' questionnaire decisions and agreement
    shares. One row per share. A refit is a few seconds, so hundreds of shares are affordable; one
    factor needs no Sobol design, the grid is the whole answer."""
    from hrc import study

    study_df = study.load_default_study() if study_df is None else study_df
    shares = np.round(np.arange(0.10, 0.5001, 0.05), 10) if shares is None else shares
    f = FACTORS["share_experience"]
    shares = [_checks.in_range(s, "each of shares", f.lo, f.hi) for s in np.atleast_1d(shares)]
    if not shares:
        raise ValueError("shares is invalid: must hold at least one share")
    rows = []
    for s in shares:
        o = point_outputs(study_df, s, paper, n_draws)
        rows.append({"share_experience": s, **{k: v for k, v in o.items()
                                               if k.split("|")[0] in ("decision", "share")
                                               and k.split("|")[1] in SUBJECTIVE}})
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- the record
def to_record(result: dict, sweep: pd.DataFrame | None = None, command: str = "", trajectories: int = 0,
              seed: int = 0, base: Params = DEFAULT) -> dict:
    """The JSON-able record of a run (what ``hrc sensitivity --save`` writes and chapter 10 reads)."""
    from hrc.study import resume

    def frame(df):
        return json.loads(df.to_json(orient="records"))

    result = _check_result(result, ("design", "outputs", "indices", "flips", "holds", "cost"))
    design = result["design"]
    rec = {"what": "hrc.study.sensitivity: Morris screening of the chosen parameters",
           "command": command, "provenance": _provenance(base),
           "factors": [{**dataclasses.asdict(FACTORS[n])} for n in design.columns],
           "left_out": LEFT_OUT, "trajectories": int(trajectories), "levels": MORRIS_LEVELS, "seed": int(seed),
           "params_sha256": resume.params_hash(base),
           "design": frame(design), "outputs": frame(result["outputs"]), "indices": frame(result["indices"]),
           "flips": frame(result["flips"]), "holds": frame(result["holds"]), "cost": result["cost"],
           "flip_table": frame(flip_table(result))}
    if sweep is not None:
        rec["answer_sweep"] = frame(sweep)
    return rec


def _provenance(base: Params) -> dict:
    import subprocess

    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10,
                                cwd=Path(__file__).parent).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        commit = None
    from importlib.metadata import version

    return {"commit": commit, "salib": version("SALib"), "numpy": np.__version__}


def load_shipped(path: str | Path | None = None) -> dict:
    """The shipped result (``hrc/assets/sensitivity.json``, written by :data:`SHIPPED_COMMAND`) with its
    tables as DataFrames: ``design``, ``outputs``, ``indices``, ``flips``, ``holds``, ``flip_table``,
    ``answer_sweep``; the rest as stored."""
    path = SENSITIVITY_PATH if path is None else Path(path)
    if not path.is_file():
        raise ValueError(f"path = {str(path)!r} is invalid: no such file (written by `{SHIPPED_COMMAND}`)")
    rec = _checks.json_document(path.read_text(), str(path), max_bytes=50_000_000)
    for k in ("design", "outputs", "indices", "flips", "holds", "flip_table", "answer_sweep"):
        if k in rec:
            rec[k] = pd.DataFrame(rec[k])
    return rec


def _check_cost(cost, keys) -> dict:
    """``cost`` if it is a dict holding the numbers ``keys`` (a run's measured ``cost``)."""
    if not isinstance(cost, dict) or any(k not in cost for k in keys):
        raise ValueError(f"cost = {cost!r:.80} is invalid: must be a run's cost dict (with {', '.join(keys)})")
    for k in keys:
        _checks.nonnegative(cost[k], f"cost[{k!r}]")
    return cost


def cost_estimate(cost: dict, cores: int = 64) -> dict:
    """The wall time of the same design on ``cores`` cores, from its measured CPU seconds: CPU / cores,
    but never less than the longest point's share (a point's training blocks run before its trials;
    the estimate assumes the points fill the cores, i.e. at least cores / (5 n) points in flight)."""
    cores = _checks.count(cores, "cores", 1, 1_000_000, "1000000")
    cost = _check_cost(cost, ("cpu_s", "trials"))
    cpu = float(cost["cpu_s"])
    per_trial = cpu / max(1, cost["trials"])
    return {"cores": cores, "cpu_hours": cpu / 3600, "cpu_s_per_trial": per_trial,
            "wall_s": cpu / cores, "wall_min": cpu / cores / 60}


def full_design_estimate(cost: dict, trajectories: int = 10, n_participants: int = 20, cores: int = 64) -> dict:
    """What the full design would cost, from a run's measured CPU per participant (a training block
    and four trials): every factor of :data:`FACTORS`, ``trajectories`` trajectories, ``n_participants``
    per point (the paper's 20). Trial points: ``trajectories`` x (trial factors + 1), an upper bound
    (the answer factors' steps rerun no trial, and coinciding grid points are run once). Wall time on
    ``cores`` cores: CPU / cores, when at least cores / (4 n) points are in flight."""
    trajectories = _checks.count(trajectories, "trajectories", 2, 200, "200")
    n_participants = _checks.count(n_participants, "n_participants", 4, 1000, "1000")
    cores = _checks.count(cores, "cores", 1, 1_000_000, "1000000")
    cost = _check_cost(cost, ("cpu_s", "trial_points", "participants"))
    per_participant = float(cost["cpu_s"]) / max(1, cost["trial_points"] * cost["participants"])
    k_trials = sum(f.stage == "trials" for f in FACTORS.values())
    points = trajectories * (len(FACTORS) + 1)
    trial_points = trajectories * (k_trials + 1)
    cpu = trial_points * n_participants * per_participant
    return {"factors": len(FACTORS), "trajectories": trajectories, "participants": n_participants,
            "points": points, "trial_points": trial_points,
            "trials": trial_points * n_participants * (len(CONDITIONS) + 1),
            "cpu_s_per_participant": per_participant, "cpu_hours": cpu / 3600, "cores": cores,
            "wall_hours": cpu / cores / 3600}


# --------------------------------------------------------------------------- the command line
def _cli(name: str):
    """A helper of the command line by its name: in ``hrc._cli`` (the shared helpers) or in ``hrc.__main__``
    (the study/power ones), looked up at run time so that ``hrc.study`` imports no command-line module."""
    import importlib

    for mod in ("hrc._cli", "hrc.__main__"):
        try:
            m = importlib.import_module(mod)
        except ImportError:
            continue
        for n in (name, "_" + name):
            if hasattr(m, n):
                return getattr(m, n)
    raise AttributeError(f"the command line has no helper {name!r}")


def add_parser(subparsers):
    """The ``sensitivity`` subcommand of ``python -m hrc``."""
    import argparse

    if not isinstance(subparsers, argparse._SubParsersAction):
        raise ValueError(f"subparsers = {subparsers!r:.80} is invalid: must be what ArgumentParser.add_subparsers() "
                         f"returns, not {_checks.kind(subparsers)}")
    HelpFormatter, _example, _int_at_least = _cli("HelpFormatter"), _cli("example"), _cli("int_at_least")
    _out_dir, _scheduler_address, _seconds = _cli("out_dir"), _cli("scheduler_address"), _cli("seconds")

    s = subparsers.add_parser(
        "sensitivity", formatter_class=HelpFormatter,
        help="global sensitivity of the study's decisions to the chosen parameters (Morris screening, SALib)",
        description="Global sensitivity of the study's decisions to the chosen parameters: a Morris design "
                    "(SALib) over the factors of hrc.study.sensitivity.FACTORS, every point a whole study (training, "
                    "4 n trials, the response model refitted, its answers) with the same participants, then per "
                    "decision which factors flip it and where, on a local pool or a dask cluster.",
        epilog=_example("python -m hrc sensitivity --participants 4 --trajectories 2 "
                        "--factors v_phys,pace_cv,share_experience --out out/sensitivity"))
    s.add_argument("--factors", default="all", metavar="NAME,NAME,...",
                   help="factors to vary, comma-separated, at least two, among: " + ", ".join(FACTORS)
                        + "; all: every one of them")
    s.add_argument("--trajectories", type=_int_at_least("--trajectories", 2), default=2, metavar="R",
                   help="Morris trajectories: integer 2 .. 200; the design has R (k + 1) points, each a study")
    s.add_argument("--participants", type=_int_at_least("--participants", 4, " (Mauchly's test needs n > 3)"),
                   default=4, metavar="N", help="participants of every point's study: integer 4 .. 1000")
    s.add_argument("--seed", type=_int_at_least("--seed"), default=0, metavar="S",
                   help="seed of the design and of every point's population (the same participants everywhere): "
                        "integer >= 0")
    s.add_argument("--scheduler", type=_scheduler_address, default=None, metavar="ADDRESS",
                   help="address of a running dask.distributed scheduler (default: none, a local pool of --workers)")
    s.add_argument("--workers", type=_int_at_least("--workers", 1), default=None, metavar="W",
                   help="local worker processes when there is no --scheduler: integer >= 1 (1: this process; more: "
                        "a dask LocalCluster on 127.0.0.1); the result does not depend on it (default: 2)")
    s.add_argument("--max-time", type=_seconds("--max-time"), default=600.0, metavar="SECONDS",
                   help="longest trial, in simulated seconds")
    s.add_argument("--answer-draws", type=_int_at_least("--answer-draws", 2), default=ANSWER_DRAWS, metavar="D",
                   help="fresh answer draws per point for the questionnaire decisions' agreement shares: integer "
                        "2 .. 100000")
    s.add_argument("--no-answer-sweep", action="store_true",
                   help="skip the answer stage's grid over share_experience on the shipped 20-participant trials "
                        "(about a minute)")
    s.add_argument("--answers-only", action="store_true",
                   help="run only the answer stage: share_experience from 0.1 to 0.5 on the shipped 20-participant "
                        "trials (refits, no trial; a few minutes); --factors and the trial options are then unused")
    s.add_argument("--save", type=Path, default=None, metavar="FILE",
                   help="also write the record as JSON here, in an existing folder (hrc/assets/sensitivity.json is "
                        "the shipped one) (default: none, only --out)")
    s.add_argument("--out", type=_out_dir, required=True, metavar="DIR",
                   help="folder for sensitivity.json, flips.csv and morris.csv (created; hrc.figures.sensitivity "
                        "draws the record); finished trials are kept in DIR/trials, so a rerun with the same arguments resumes; required")
    _cli("add_settings")(s, "the base parameters every point varies, as JSON (a params.json; checked on load) "
                           "(default: the package's parameters, hrc.params.DEFAULT)")
    s.set_defaults(func=cmd_sensitivity)
    return s


def _parse_factors(text: str) -> list[str]:
    if str(text).strip() == "all":
        return list(FACTORS)
    names = [t.strip() for t in str(text).split(",") if t.strip()]
    try:
        return _factor_names(names)
    except ValueError:
        raise ValueError(f"--factors {text!r} is invalid: must be at least two distinct names among "
                         f"{', '.join(FACTORS)}") from None


def cmd_sensitivity(args) -> int:
    """``hrc sensitivity``: run the design, write the record and its tables, print the flip table."""
    import argparse
    import contextlib
    import shutil
    import sys

    from hrc.study import resume

    need = ("factors", "trajectories", "participants", "seed", "scheduler", "workers", "max_time", "answer_draws",
            "no_answer_sweep", "answers_only", "save", "out")
    if not isinstance(args, argparse.Namespace) or not all(hasattr(args, k) for k in need):
        raise ValueError(f"args = {args!r:.80} is invalid: must be the argparse.Namespace of `hrc sensitivity` "
                         f"(with {', '.join(need)})")
    if args.answers_only:
        return _answers_only(args)
    names = _parse_factors(args.factors)
    if args.trajectories > 200:
        raise ValueError(f"--trajectories {args.trajectories} is invalid: must be at most 200")
    if args.answer_draws > 100_000:
        raise ValueError(f"--answer-draws {args.answer_draws} is invalid: must be at most 100000")
    if args.participants > 1000:
        raise ValueError(f"--participants {args.participants} is invalid: must be at most 1000")
    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers is invalid with --scheduler: the cluster's own workers run the trials")
    base = _cli("settings")(args)
    _cli("check_max_time")(args.max_time, base)
    if args.save is not None and not args.save.parent.is_dir():
        raise ValueError(f"--save {args.save} is invalid: its folder does not exist")
    workers = _checks.workers(2 if args.workers is None else args.workers, "--workers")
    design = morris_design(names, args.trajectories, args.seed)
    keep = Path(args.out) / _cli("KEPT_TRIALS")
    command = (f"python -m hrc sensitivity --factors {','.join(names)} --trajectories {args.trajectories} "
               f"--participants {args.participants} --seed {args.seed} --max-time {args.max_time:g} "
               f"--answer-draws {args.answer_draws}" + (" --no-answer-sweep" if args.no_answer_sweep else "")
               + (f" --params {args.params}" if getattr(args, "params", None) else "")
               + (f" --mpc-solver {args.mpc_solver}" if getattr(args, "mpc_solver", None) else ""))
    try:
        with contextlib.ExitStack() as stack:
            executor, where, threads = _cli("power_executor")(stack, args.scheduler, workers)
            in_flight = max(POINTS_IN_FLIGHT, -(-threads // (len(CONDITIONS) * args.participants)))
            try:
                res = run_sensitivity(design, args.participants, args.seed, executor, base=base, max_time=args.max_time,
                                      keep=keep, in_flight=in_flight, progress=sys.stderr.isatty(),
                                      n_draws=args.answer_draws)
            except resume.ManifestMismatch as err:
                raise ValueError(f"--out {args.out} holds the kept trials of another design ({err.key} differs); "
                                 f"rerun with the same arguments or use another --out") from None
        sweep = None if args.no_answer_sweep else answer_sweep()
        rec = to_record(res, sweep, command, args.trajectories, args.seed)
        rec["cost"] = {**res["cost"], "where": where, "estimate_64_cores": cost_estimate(res["cost"], 64),
                       "full_design_64_cores": full_design_estimate(res["cost"])}
        _write(args.out, rec, res, args.save)
    except KeyboardInterrupt:
        return _cli("interrupted")(keep, len(design) * args.participants * (len(CONDITIONS) + 1), args.out)
    shutil.rmtree(keep, ignore_errors=True)
    print(flip_table(res).to_string(index=False))
    c = rec["cost"]
    print(f"{c['trials']} trials ({c['trial_points']} trial points of {c['points']}) in {c['wall_s']:.0f} s on "
          f"{where}, {c['cpu_s'] / 3600:.2f} CPU-hours; on 64 cores about {c['estimate_64_cores']['wall_min']:.1f} min; "
          f"written to {args.out}", file=sys.stderr)
    return 0


def answers_record(sweep: pd.DataFrame, command: str, cost: dict, base: Params = DEFAULT) -> dict:
    """The record of the answer stage alone (``hrc sensitivity --answers-only``): the grid over
    share_experience on the shipped 20-participant trials, no trial run."""
    from hrc.study import resume

    sweep = _checks.table(sweep, "sweep", ("share_experience",), "a DataFrame of answer_sweep()")
    if not isinstance(command, str):
        raise ValueError(f"command = {command!r:.80} is invalid: must be the command line as a str")
    if not isinstance(cost, dict):
        raise ValueError(f"cost = {cost!r:.80} is invalid: must be a dict, not {_checks.kind(cost)}")

    return {"what": "hrc.study.sensitivity: the answer stage alone (share_experience on the shipped trials; "
                    "the trial stage's Morris screening is not in this record)",
            "command": command, "provenance": _provenance(base),
            "factors": [dataclasses.asdict(FACTORS["share_experience"])], "left_out": LEFT_OUT,
            "params_sha256": resume.params_hash(base), "answer_sweep": json.loads(sweep.to_json(orient="records")),
            "cost": cost}


def _answers_only(args) -> int:
    """``hrc sensitivity --answers-only``: :func:`answer_sweep` on the shipped trials, written as the record."""
    import sys

    if args.no_answer_sweep:
        raise ValueError("--answers-only is invalid with --no-answer-sweep: the answer sweep is all it runs")
    if args.answer_draws > 100_000:
        raise ValueError(f"--answer-draws {args.answer_draws} is invalid: must be at most 100000")
    if args.save is not None and not args.save.parent.is_dir():
        raise ValueError(f"--save {args.save} is invalid: its folder does not exist")
    t0, c0 = time.perf_counter(), time.process_time()
    sweep = answer_sweep(n_draws=args.answer_draws)
    cost = {"trials": 0, "refits": int(len(sweep)), "cpu_s": time.process_time() - c0,
            "wall_s": time.perf_counter() - t0, "where": "this process"}
    rec = answers_record(sweep, f"python -m hrc sensitivity --answers-only --answer-draws {args.answer_draws}", cost)
    text = json.dumps(rec, indent=1, allow_nan=True, default=float) + "\n"
    with _cli("atomic_dir")(args.out) as stage:
        (stage / "sensitivity.json").write_text(text)
        sweep.to_csv(stage / "answer_sweep.csv", index=False)
    if args.save is not None:
        from hrc.study import resume

        resume.write_atomic(Path(args.save), text)
    print(f"{len(sweep)} refits in {cost['wall_s']:.0f} s; written to {args.out}", file=sys.stderr)
    return 0


def _write(out, rec: dict, res: dict, save: Path | None) -> None:
    """sensitivity.json, flips.csv and morris.csv (the tornado and the flip map are drawn from the record
    by ``hrc.figures.sensitivity``, chapter 10; the study does not import the figures)."""
    text = json.dumps(rec, indent=1, allow_nan=True, default=float) + "\n"
    with _cli("atomic_dir")(out) as stage:
        (stage / "sensitivity.json").write_text(text)
        flip_table(res).to_csv(stage / "flips.csv", index=False)
        res["indices"].to_csv(stage / "morris.csv", index=False)
    if save is not None:
        from hrc.study import resume

        resume.write_atomic(Path(save), text)


def key_outputs() -> list[str]:
    """The continuous outputs the tornado draws: the physics F values, C2's mean v_avg (the audit's
    number), and the questionnaire omnibus and C2-C1 agreement shares."""
    return ["F|velocity", "F|assembly_time", "mean|v_avg|C2", "mean|assembly_time_s|C3",
            "share|workload|Bonferroni C1-C2 significant", "share|trust|omnibus significant"]


__all__ = ["ANSWER_DRAWS", "FACTORS", "Factor", "LEFT_OUT", "MORRIS_LEVELS", "PointTraining", "PointTrial",
           "SENSITIVITY_PATH", "SHIPPED_COMMAND", "add_parser", "answer_sweep", "answers_record", "cost_estimate", "elementary_effects",
           "flip_table", "flips", "full_design_estimate", "holds_share", "key_outputs", "load_shipped", "morris_design", "morris_indices",
           "point_outputs", "point_params", "problem", "run_sensitivity", "steps", "to_record"]



def _main(argv=None) -> int:
    """``python -m hrc.study.sensitivity ...``: the subcommand alone (the same as ``python -m hrc sensitivity``)."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="python -m hrc")
    add_parser(p.add_subparsers(dest="command", required=True))
    args = p.parse_args(["sensitivity", *(sys.argv[1:] if argv is None else argv)])
    with _cli("interruptible")():
        try:
            _cli("check_out")(Path(args.out))
            return args.func(args)
        except (ValueError, OSError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 2


if __name__ == "__main__":
    raise SystemExit(_main())
