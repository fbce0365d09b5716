"""Power beyond the paper: how often each decision would come out again.

``agreement_rates``: the share of fresh answer draws (same trials) whose questionnaire decisions
agree with the paper's. ``power_curve``: the chance that each omnibus test is significant with n
participants, by bootstrap of the simulated study (cheap) or with ``resimulate=True`` from new
participants, every replicate a fresh population run through ``hrc.study.design.run_study``
(``power_seeds``, ``replicate_decisions``). ``decision_classes``: the honest scoreboard, each
questionnaire decision classed calibrated / fitted / emergent against null models refitted with the
lived experience removed or permuted (``class_counts``; the physics apart, ``physics_effects``), and
``reproduction_report``, the ``reproduction.md`` that ``hrc study`` writes.
"""
from __future__ import annotations

import concurrent.futures as cf
import itertools
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from .. import _checks
from ..conditions import CONDITIONS
from ..params import DEFAULT, Params
from ..stats import load_paper
from . import resume
from .design import run_study
from .questionnaires import QUESTIONNAIRES
from .response import ResponseModel, _answer_scores, _check_model, _table, features, load_model


def fast_decision(Y: np.ndarray, alpha: float = 0.05) -> bool:
    """The paper's omnibus decision with the numpy statistics (tested equal to pingouin): Mauchly
    p < alpha, or too few participants to test it -> Greenhouse-Geisser corrected p, else the
    uncorrected p; significant?"""
    from ..stats import decisions_numpy

    return decisions_numpy(Y, alpha)["significant"]


MAX_DRAWS = 100_000
"""The most answer draws :func:`agreement_rates` takes (the book uses 200)."""


def agreement_rates(study_df: pd.DataFrame, model: ResponseModel, n_draws: int = 200, seed: int = 0,
                    paper: dict | None = None) -> pd.DataFrame:
    """How robust each questionnaire decision is: the share of ``n_draws`` fresh answer draws
    (same trials, new participant effects and noise) whose decision agrees with the paper.

    One row per instrument x decision (omnibus, sphericity, each Bonferroni pair, and "all of the
    above"), with the paper's decision and ``agree_share``. A decision the paper made at the edge of
    its own noise agrees in well under all draws; the shipped study is one draw (``rescore`` seed 0).
    """
    from ..stats import decisions_numpy

    paper = load_paper() if paper is None else paper
    _table(study_df, "study_df", ("participant", "condition"))
    model = _check_model(model)
    seed = _checks.seed(seed, "seed")
    n_draws = _checks.count(n_draws, "n_draws", 1, MAX_DRAWS, f"MAX_DRAWS = {MAX_DRAWS}")   # a draw: ~1 ms per instrument
    d = study_df.sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)
    P = d["participant"].nunique()
    if len(d) != P * len(CONDITIONS) or (d.groupby("participant")["condition"].nunique() != len(CONDITIONS)).any():
        raise ValueError("study_df must hold every condition once per participant")
    feat, part, cond = features(d), d["participant"].to_numpy(), d["condition"].astype(str).to_numpy()
    rows = []
    for name in QUESTIONNAIRES:
        pm = paper["measures"][name]
        sig = {tuple(sorted(q)) for q in pm["bonferroni_pairs"]}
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
MAX_REPLICATES = 100_000
"""Most replicates ``n_rep`` of a power curve (the resimulated curve derives every replicate's seed
up front; the bootstrap loops over them)."""
REPLICATES_IN_FLIGHT = 8
"""Replicates of a resimulated power curve whose trials are in the executor at once (``in_flight``)."""


def _check_n_rep(n_rep) -> int:
    """Replicates: an integer in [1, MAX_REPLICATES]."""
    return _checks.count(n_rep, "n_rep", 1, MAX_REPLICATES, f"MAX_REPLICATES = {MAX_REPLICATES}")


def _check_ns(ns) -> list[int]:
    """Sample sizes: distinct integers >= 2 (an RM-ANOVA needs two participants), at least one."""
    if isinstance(ns, (str, bytes)) or not hasattr(ns, "__iter__"):
        raise ValueError(f"ns = {ns!r} is invalid: must be a list of sample sizes, e.g. [8, 12]")
    ns = [_checks.integer(n, "each of ns", 2) for n in ns]
    if not ns or len(set(ns)) != len(ns):
        raise ValueError(f"ns = {ns!r} is invalid: must be distinct sample sizes, at least one")
    return ns


def power_seeds(ns, n_rep: int, seed: int = 0) -> dict[int, list[int]]:
    """The population seed of every replicate of a resimulated power curve, all derived up front:
    replicate r at n participants runs ``run_study(n, s)`` with
    ``s = SeedSequence([seed, POWER_SEED_KEY, n]).generate_state(n_rep)[r]`` (so ``hrc.human.population(n, s)``,
    its training, trials and answers). A point of the curve does not depend on the other ``ns``, and
    more replicates extend the list (the first ``n_rep`` seeds stay the same)."""
    ns, n_rep, seed = _check_ns(ns), _check_n_rep(n_rep), _checks.seed(seed, "seed")
    return {int(n): [int(s) for s in np.random.SeedSequence([int(seed), POWER_SEED_KEY, int(n)]).generate_state(
        int(n_rep))] for n in ns}


def _power_replicate(job: tuple) -> pd.DataFrame:
    """One replicate of the resimulated curve: the whole study of a fresh population, its trials in
    ``executor`` (in this process when None), kept in ``store`` (or not, when None); the table gets
    n, replicate, population_seed in front."""
    n, r, pop_seed, executor, trial_fn, params, model, columns, store, on_trial, stop = job
    df = run_study(n, pop_seed, executor=executor, workers=1, params=params, progress=False, trial_fn=trial_fn,
                   model=model, keep=None if store is None else store.view(f"n{n:03d}_r{r:03d}_"),
                   on_trial=on_trial, stop=stop)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ValueError(f"measures name columns the study table does not have: {', '.join(missing)}")
    df.insert(0, "population_seed", pop_seed)
    df.insert(0, "replicate", r)
    df.insert(0, "n", n)
    return df


def _power_manifest(ns, n_rep: int, seed: int, params: Params, trial_fn: Callable | None) -> dict:
    """What determines every trial of a resimulated power curve (the manifest of its ``keep`` folder)."""
    from .design import _default_trial_fn

    return {"what": "trials of hrc.study.power.power_curve(resimulate=True)", "ns": sorted(int(n) for n in ns),
            "n_rep": int(n_rep), "seed": int(seed), "params_sha256": resume.params_hash(params),
            "trial_fn": resume.describe(_default_trial_fn() if trial_fn is None else trial_fn)}


def n_trials(ns, n_rep: int) -> int:
    """Trials of a resimulated power curve: 4 n per replicate."""
    return len(CONDITIONS) * sum(_check_ns(ns)) * _check_n_rep(n_rep)


def replicate_decisions(trials: pd.DataFrame, measures: dict | None = None) -> pd.DataFrame:
    """The omnibus decision of every measure in every replicate of a resimulated power curve
    (``power_curve(..., resimulate=True, return_trials=True)``'s trials): one row per (n, replicate)
    with its population_seed and, per measure, True / False, or None when the test is undefined
    (non-finite values, or no error variance: e.g. every trial cut at the same ``max_time``)."""
    from ..stats import MEASURES

    measures = MEASURES if measures is None else measures
    _table(trials, "trials", ("n", "replicate", "population_seed", "participant", "condition", *measures.values()))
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


def _resimulated_curve(ns, n_rep, seed, executor, model, measures, trial_fn, params, progress, in_flight,
                       keep=None, on_trial=None):
    """``power_curve(..., resimulate=True)``: a fresh population per replicate, its study run through
    ``run_study``. With an executor, ``in_flight`` replicates run at once from driver threads, each
    submitting its 4 n trials to the executor (so a cluster sees thousands of short trials, not a
    hundred long replicates); results are gathered by (n, replicate), never by completion order."""
    store = None if keep is None else resume.TrialStore(keep, _power_manifest(ns, n_rep, seed, params, trial_fn),
                                                        name="keep")
    seeds = power_seeds(ns, n_rep, seed)
    stop = threading.Event()
    jobs = [(n, r, s, executor, trial_fn, params, model, tuple(measures.values()), store, on_trial, stop)
            for n in sorted(ns, reverse=True) for r, s in enumerate(seeds[n])]   # the longest first
    tables = _run_replicates(jobs, executor, in_flight, progress, stop)
    trials = pd.concat([tables[key] for key in sorted(tables)], ignore_index=True)
    return _curve_from(trials, ns, n_rep, measures), trials


def _run_replicates(jobs: list, executor, in_flight: int, progress: bool, stop: threading.Event) -> dict:
    """Every replicate's table by (n, replicate): here one after another, or ``in_flight`` at once
    from driver threads; on an early end (an error, KeyboardInterrupt) ``stop`` tells the running
    replicates to cancel their pending trials, and they are waited for."""
    from tqdm.auto import tqdm

    tables: dict = {}
    bar = tqdm(total=len(jobs), desc="replicates", disable=not progress)
    try:
        if executor is None:
            for job in jobs:
                tables[job[:2]] = _power_replicate(job)
                bar.update()
            return tables
        driver = cf.ThreadPoolExecutor(max_workers=min(int(in_flight), len(jobs)))
        futs = {driver.submit(_power_replicate, job): job[:2] for job in jobs}
        try:
            for fut in cf.as_completed(futs):
                tables[futs[fut]] = fut.result()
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
    return tables


def _curve_from(trials: pd.DataFrame, ns, n_rep: int, measures: dict) -> pd.DataFrame:
    """The power of each measure at each n: the share of replicates whose omnibus test is significant."""
    import warnings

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
                      stacklevel=4)
    return pd.DataFrame(rows)


def power_curve(study_df: pd.DataFrame | None, ns=range(8, 41, 4), n_rep: int = 100, seed: int = 0,
                executor: cf.Executor | None = None, model: ResponseModel | None = None, measures: dict | None = None, *,
                resimulate: bool = False, trial_fn: Callable | None = None, params: Params = DEFAULT,
                in_flight: int = REPLICATES_IN_FLIGHT, progress: bool = False, return_trials: bool = False,
                keep: str | Path | None = None, on_trial: Callable[[str], None] | None = None):
    """Chance that each omnibus test reaches significance with n participants, n in ``ns``: one row per
    n, with ``n_rep`` and the power of each measure (``measures``: name -> column, default
    ``hrc.stats.MEASURES``); ``n_rep`` is an integer in [1, MAX_REPLICATES].

    By default (``resimulate=False``) each replicate bootstraps n participants (all four trials of each)
    from the simulated study ``study_df`` and redraws their questionnaire answers from the response
    model (fresh participant effects and noise); the physics is not re-run, so the objective measures
    are resampled, not re-simulated. Cheap: seconds.

    With ``resimulate=True`` (``study_df`` is not used, pass None) each replicate is a new study: a fresh
    population ``hrc.human.population(n, s)`` with its own seed s (:func:`power_seeds`, derived from
    ``seed`` up front) run through :func:`hrc.study.design.run_study` (training, 4 n closed-loop trials of ``trial_fn``,
    default ``hrc.trial.loop.run_trial``, under ``params``; answers from ``model``, default the shipped
    response model), so the power of v_avg and assembly time comes from the physics. The trials run
    in ``executor``: any ``concurrent.futures.Executor`` (a ``ProcessPoolExecutor``, or a
    dask.distributed ``Client.get_executor()``; a ``Client`` itself is accepted too), ``in_flight``
    replicates at a time; None runs all in this process. The result is the same for a seed whatever
    the executor. A test that is undefined in a replicate counts as not significant (with a warning).
    ``return_trials`` also returns every replicate's study table, with n, replicate and population_seed
    in front (:func:`replicate_decisions` turns it into each replicate's decisions).
    Cost: 4 n trials per replicate, e.g. ``ns`` 8..24 by 4 with 20 replicates is 6400 trials.
    ``keep`` (a folder) keeps every trial as it finishes, under a manifest of the arguments that
    determine them (``_power_manifest``), so that a rerun with the same arguments runs only the
    missing trials and returns the same curve and trials (``hrc.study.design.run_study``'s ``keep``);
    ``on_trial(key)`` is called after each trial that ran here.
    """
    from ..stats import MEASURES

    measures = MEASURES if measures is None else measures
    model = _check_model(load_model() if model is None else model)
    if not isinstance(resimulate, bool):
        raise ValueError(f"resimulate = {resimulate!r} is invalid: must be True or False")
    if resimulate:                                      # every check before minutes of physics
        ns, n_rep, seed, in_flight, params, trial_fn, executor = _check_resimulate_args(
            ns, n_rep, seed, in_flight, params, trial_fn, measures, executor)
        curve, trials = _resimulated_curve(ns, n_rep, seed, executor, model, measures, trial_fn, params, progress,
                                           in_flight, keep, on_trial)
        return (curve, trials) if return_trials else curve
    if return_trials:
        raise ValueError("return_trials needs resimulate=True (the bootstrap re-runs no trials)")
    if keep is not None or on_trial is not None:
        raise ValueError(f"keep = {keep!r} / on_trial = {on_trial!r} is invalid without resimulate=True "
                         "(the bootstrap runs no trials to keep)")
    return _bootstrap_curve(study_df, ns, n_rep, seed, executor, model, measures)


def _check_resimulate_args(ns, n_rep, seed, in_flight, params, trial_fn, measures, executor) -> tuple:
    """``power_curve(resimulate=True)``'s arguments checked (a dask ``Client`` becomes its executor)."""
    ns = _check_ns(ns)
    n_rep = _check_n_rep(n_rep)
    seed = _checks.seed(seed, "seed")
    in_flight = _checks.integer(in_flight, "in_flight", 1)
    params = _checks.params(params, "params")
    if trial_fn is not None and not callable(trial_fn):
        raise ValueError(f"trial_fn = {trial_fn!r} is invalid: must be a function like hrc.trial.loop.run_trial")
    if not (isinstance(measures, dict) and measures and all(isinstance(c, str) for c in measures.values())):
        raise ValueError("measures must be a non-empty dict: name -> column of the study table")
    if executor is not None and hasattr(executor, "get_executor") and not isinstance(executor, cf.Executor):
        executor = executor.get_executor()          # a dask.distributed Client
    if executor is not None and not hasattr(executor, "submit"):
        raise ValueError("executor must be a concurrent.futures.Executor (an object with .submit)")
    return ns, n_rep, seed, in_flight, params, trial_fn, executor


def _bootstrap_curve(study_df, ns, n_rep, seed, executor, model, measures) -> pd.DataFrame:
    """``power_curve(resimulate=False)``: participants resampled from ``study_df``, answers redrawn."""
    _table(study_df, "study_df", ("participant", "condition"))
    ns, n_rep = _check_ns(ns), _check_n_rep(n_rep)
    seeds = np.random.SeedSequence(seed).generate_state(len(ns))
    tasks = [(study_df, model, n, int(n_rep), int(s), measures) for n, s in zip(ns, seeds)]
    if executor is None:
        out = [_power_task(t) for t in tasks]
    else:
        out = list(executor.map(_power_task, tasks))
    return pd.DataFrame(out).sort_values("n").reset_index(drop=True)


# --------------------------------------------------------------------------- the honest scoreboard
CLASS_DRAWS = 200
"""Answer draws per model of :func:`decision_classes` (chosen: a share of 0.5 then has a Monte Carlo
error of 0.035, and the whole scoreboard runs in seconds)."""
CLASS_PERMUTATIONS = 4
"""Permutations of the permuted null model (each refitted; the draws are split among them)."""
EFFECT_FLAG_RATIO = 2.0
"""A physics effect size (F) is flagged when it differs from the paper's by more than this factor
(either way)."""
CLASSES = ("calibrated", "fitted", "emergent", "not reproduced")
"""The classes of a questionnaire decision (:func:`decision_classes`)."""


def _model_shares(name: str, model: ResponseModel, feat: pd.DataFrame, part, cond, want: dict, rng,
                  n_draws: int) -> np.ndarray:
    """Per decision of ``want`` (omnibus, sphericity, the pairs in all_pairs order): how many of
    ``n_draws`` answer draws of ``model`` on ``feat`` agree with the paper."""
    from ..stats import decisions_batch
    from .response import draw_scores

    sc = draw_scores(name, model, feat, part, cond, rng, n_draws)
    P = len(np.unique(np.asarray(part).astype(str)))
    dec = decisions_batch(sc.reshape(n_draws, P, len(CONDITIONS)))
    got = np.column_stack([dec["significant"], dec["sphericity_violated"], dec["pairs"]])
    return (got == np.array(list(want.values()))[None, :]).sum(axis=0)


def decision_classes(study_df: pd.DataFrame, model: ResponseModel | None = None, paper: dict | None = None,
                     n_draws: int = CLASS_DRAWS, n_perm: int = CLASS_PERMUTATIONS, seed: int = 0) -> pd.DataFrame:
    """Every decision of Section VI-B, classed against a null model (issue 28).

    A questionnaire decision (omnibus, sphericity, each Bonferroni pair) is *calibrated* when it is a
    target of the response model's fit (the omnibus test: the means and MS_error through F; the
    sphericity test: epsilon). Every pair is classed by how often it agrees with the paper over
    ``n_draws`` answer draws (same trials) of three models:

    * ``experience``: ``model`` (default the shipped one) on the study's features;
    * ``null: participant mean``: refitted (``calibration.calibrate``, same targets) on the features with
      the lived experience removed, each participant's features replaced by their own mean over the
      conditions (``response.null_features``), and answered from them;
    * ``null: permuted``: refitted on features whose four trials are permuted across the conditions
      within each participant (``n_perm`` permutations, each refitted, the draws split among them).

    *fitted*: agrees in most draws (share > 0.5) of either null model: the targets and the flags
    give it without the experience. *emergent*: agrees in most draws with the experience and fails
    in most draws of both nulls. *not reproduced*: agrees in at most half the draws of every model.
    Physics decisions (velocity, assembly time) have no answer draws: their class is ``physics``
    and ``shipped`` says whether the table agrees. ``shipped`` is the table's own verdict throughout
    (``stats.reproduction_table``), the shares are over fresh draws.
    """
    from ..stats import MEASURES, SUBJECTIVE, all_pairs, reproduction_table
    from . import calibration
    from .response import null_features

    paper = load_paper() if paper is None else paper
    _table(study_df, "study_df", ("participant", "condition"))
    model = _check_model(load_model() if model is None else model)
    seed = _checks.seed(seed, "seed")
    n_draws = _checks.count(n_draws, "n_draws", 2, MAX_DRAWS, f"MAX_DRAWS = {MAX_DRAWS}")
    n_perm = _checks.count(n_perm, "n_perm", 1, 100, "100")
    d = study_df.sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)
    P = d["participant"].nunique()
    if len(d) != P * len(CONDITIONS) or (d.groupby("participant")["condition"].nunique() != len(CONDITIONS)).any():
        raise ValueError("study_df must hold every condition once per participant")
    feat, part, cond = features(d), d["participant"].to_numpy(), d["condition"].astype(str).to_numpy()
    table = reproduction_table(d, paper)
    verdict = {(r.measure, r.quantity): (bool(r.agree), r.paper) for r in table[table["test"].astype(bool)].itertuples()}
    ss = np.random.SeedSequence([seed, 0x5C0E])
    s_exp, s_mean, s_perm = ss.spawn(3)
    null_mean = null_features(feat, part, "participant_mean")
    m_mean = calibration.calibrate(d, paper, feat=null_mean)
    perms = []
    for s in s_perm.spawn(n_perm):
        rng = np.random.default_rng(s)
        f = null_features(feat, part, "permuted", rng)
        perms.append((f, calibration.calibrate(d, paper, feat=f), rng))
    per_perm = [n_draws // n_perm + (j < n_draws % n_perm) for j in range(n_perm)]
    rows = []
    for name in SUBJECTIVE:
        pm = paper["measures"][name]
        sig = {tuple(sorted(q)) for q in pm["bonferroni_pairs"]}
        want = {"omnibus significant": bool(pm["significant"]), "sphericity violated": bool(pm["sphericity_violated"]),
                **{f"Bonferroni {a}-{b} significant": (a, b) in sig for a, b in all_pairs()}}
        exp = _model_shares(name, model, feat, part, cond, want, np.random.default_rng(s_exp.spawn(1)[0]), n_draws)
        mean = _model_shares(name, m_mean, null_mean, part, cond, want, np.random.default_rng(s_mean.spawn(1)[0]),
                             n_draws)
        perm = sum(_model_shares(name, m, f, part, cond, want, rng, k) for (f, m, rng), k in zip(perms, per_perm)
                   if k > 0)
        for j, (q, w) in enumerate(want.items()):
            a, b, c = exp[j] / n_draws, mean[j] / n_draws, perm[j] / n_draws
            if q in ("omnibus significant", "sphericity violated"):
                cls = "calibrated"
            elif max(b, c) > 0.5:
                cls = "fitted"
            elif a > 0.5:
                cls = "emergent"
            else:
                cls = "not reproduced"
            rows.append({"measure": name, "decision": q, "paper": w, "shipped": verdict[(name, q)][0],
                         "experience": a, "null: participant mean": b, "null: permuted": c, "class": cls})
    for name in MEASURES:
        if name in SUBJECTIVE:
            continue
        for (m, q), (ok, pv) in verdict.items():
            if m == name:
                rows.append({"measure": name, "decision": q, "paper": pv, "shipped": ok, "experience": np.nan,
                             "null: participant mean": np.nan, "null: permuted": np.nan, "class": "physics"})
    return pd.DataFrame(rows)


def class_counts(classes: pd.DataFrame) -> pd.DataFrame:
    """The honest scoreboard: per class (calibrated, fitted, emergent, not reproduced, physics) the
    number of decisions and how many agree with the paper in the shipped table."""
    _table(classes, "classes", ("class", "shipped"))
    rows = []
    for cls in (*CLASSES, "physics"):
        sub = classes[classes["class"] == cls]
        rows.append({"class": cls, "decisions": len(sub), "agree in the shipped table": int(sub["shipped"].sum())})
    return pd.DataFrame(rows).set_index("class")


def physics_effects(study_df: pd.DataFrame, paper: dict | None = None) -> pd.DataFrame:
    """The physics measures' effect sizes beside the paper's: F and partial eta squared, their ratio
    (package / paper) and a flag when F differs by more than ``EFFECT_FLAG_RATIO`` either way.
    A decision can agree with the paper at an effect size far from the paper's."""
    from ..stats import MEASURES, SUBJECTIVE, rm_anova

    paper = load_paper() if paper is None else paper
    rows = []
    for name, col in MEASURES.items():
        if name in SUBJECTIVE:
            continue
        a, pm = rm_anova(study_df, col), paper["measures"][name]
        ratio = a["F"] / pm["F"]
        rows.append({"measure": name, "F paper": pm["F"], "F package": a["F"], "F ratio": ratio,
                     "eta2p paper": pm["eta2p"], "eta2p package": a["eta2p"],
                     "flag": bool(ratio > EFFECT_FLAG_RATIO or ratio < 1 / EFFECT_FLAG_RATIO)})
    return pd.DataFrame(rows).set_index("measure")


def reproduction_report(study_df: pd.DataFrame, model: ResponseModel | None = None, paper: dict | None = None,
                        n_draws: int = CLASS_DRAWS, seed: int = 0) -> str:
    """``reproduction.md`` of ``hrc study``: the honest scoreboard (three counts of the questionnaire
    decisions, decision by decision, the physics apart with its effect sizes), then the full table
    of every number beside the paper's, then how robust each questionnaire decision is."""
    from ..stats import reproduction_table, to_markdown

    paper = load_paper() if paper is None else paper
    model = _check_model(load_model() if model is None else model)
    classes = decision_classes(study_df, model, paper, n_draws=n_draws, seed=seed)
    counts = class_counts(classes)
    q = {c: int(counts.loc[c, "decisions"]) for c in counts.index}
    ag = {c: int(counts.loc[c, "agree in the shipped table"]) for c in counts.index}
    eff = physics_effects(study_df, paper)
    flagged = ", ".join(f"{m} (F {r['F package']:.3g} against {r['F paper']:.3g})" for m, r in eff.iterrows()
                        if r["flag"]) or "none"
    head = (f"# Paper and package\n\n## The honest scoreboard\n\nQuestionnaire decisions ({sum(q[c] for c in CLASSES)}), "
            f"classed by a null model (`hrc.study.power.decision_classes`, {n_draws} answer draws per model): "
            f"**calibrated** {q['calibrated']} (targets of the response model's fit; {ag['calibrated']} agree), "
            f"**fitted** {q['fitted']} (they agree in most draws of a null model with the lived experience "
            f"removed or permuted; {ag['fitted']} agree in the shipped table), "
            f"**emergent** {q['emergent']} (agree in most draws with the experience and fail in most draws of "
            f"both nulls; {ag['emergent']} agree in the shipped table), not reproduced {q['not reproduced']}. "
            f"Physics decisions, counted apart: {ag['physics']} of {q['physics']} agree; effect sizes more than "
            f"{EFFECT_FLAG_RATIO:g}x from the paper's: {flagged}.\n\n")
    table = reproduction_table(study_df, paper)
    rates = (agreement_rates(study_df, model, paper=paper)
             .pivot(index="decision", columns="measure", values="agree_share").reset_index())
    return (head + to_markdown(classes) + "\n### Physics effect sizes\n\n" + to_markdown(eff.reset_index())
            + "\n## Every number beside the paper's\n\n" + to_markdown(table)
            + "\n## How robust is each questionnaire decision?\n\n"
            "Share of 200 fresh draws of the answers (same trials) whose decision agrees with the paper "
            "(`hrc.study.power.agreement_rates`).\n\n" + to_markdown(rates))
