"""The synthetic within-subject study of Section V: its design and ``run_study``.

What is simulated and what is modelled:
- objective measures (v_avg, assembly time, waiting, desynchronisation, stops, computed trust)
  come from running the closed loop (``hrc.trial.run_trial``) for every participant x condition;
  they are never drawn from, or calibrated to, the paper's numbers (one scale aside: the
  speed ``v_phys`` behind the normalised v = 1 was chosen so that a typical worker's C2 robot
  runs near the paper's 0.5, because the paper gives v only normalised);
- questionnaire answers come from the response model (``hrc.response``; the instruments in
  ``hrc.questionnaires``, its fit to the paper in ``hrc.calibration``), shipped in
  ``assets/response_model.json``; ``REFIT_COMMAND`` refits it. How robust the decisions are and the
  power against n are in ``hrc.power``.

Design: each participant does a training block (trust reports -> identified a, b, c of eq. (20)
and T_min, used by the C3/C4 controllers), then C1..C4 in the order of a Williams balanced Latin
square (or a fixed order, for comparison), practising along the way (``hrc.human.Human.practice``).
"""
from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import os
import signal
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from . import _checks, resume
from .conditions import CONDITIONS
from .params import DEFAULT, Params
from .response import REFIT_COMMAND, ResponseModel, _check_model, _table, answer_questionnaires, load_model
from .stats import ASSETS

STUDY_PATH = ASSETS / "study_default.csv"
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
    n_participants = _checks.integer(n_participants, "n_participants", 1)
    sq = williams_square(len(CONDITIONS))
    return [tuple(CONDITIONS[c] for c in sq[i % len(sq)]) for i in range(n_participants)]


def load_default_study(path: str | Path | None = None) -> pd.DataFrame:
    """The default study's trial table (n = 20, seed 0), as ``REFIT_COMMAND`` wrote it.

    Its objective measures come from the closed-loop simulation; a test re-runs two participants
    and checks the shipped rows are current. Its questionnaire scores are the shipped response
    model's answers (seed 0), so the table is what ``python -m hrc study`` writes. The book uses it
    because the physics of 80 trials takes a few minutes on two cores.
    """
    if path is not None and (not isinstance(path, (str, os.PathLike)) or not str(path).strip()):
        raise ValueError(f"path = {path!r} is invalid: must name a CSV file")
    path = Path(path) if path is not None else STUDY_PATH
    if not path.is_file():
        raise ValueError(f"path = {str(path)!r} is invalid: no such file (the shipped tables are written by "
                         f"`{REFIT_COMMAND}`)")
    return pd.read_csv(path)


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

    if not isinstance(ss, np.random.SeedSequence):
        raise ValueError(f"ss = {ss!r:.60} is invalid: must be a numpy.random.SeedSequence (the participant's stream)")
    params = _checks.params(params, "params")
    rep = trust.simulate_reports(participant, params.task.n_training, np.random.default_rng(ss), params=params)
    abc = trust.identify(rep["T_report"], rep["P_R"], rep["P_H"], method="constrained").abc
    return abc, trust.individual_T_min(abc, rep["P_R"], rep["P_H"], params)


def run_study(n_participants: int = 20, seed: int = 0, executor: cf.Executor | None = None, workers: int = 2,
              params: Params = DEFAULT, progress: bool = True, trial_fn: Callable | None = None,
              model: ResponseModel | None = None, return_items: bool = False, order: str = "williams", *,
              keep: str | Path | resume.TrialStore | None = None, on_trial: Callable[[str], None] | None = None,
              stop: threading.Event | None = None):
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

    ``keep``, a folder (or a ``hrc.resume.TrialStore``), keeps every trial as it finishes
    (``P03_C2.json``) beside a manifest of the arguments that determine the trials; run again with
    the same arguments, only the missing trials run, and the table is the same, byte for byte, as
    an uninterrupted run's; with other arguments the folder is refused (``ManifestMismatch``).
    ``on_trial(key)`` is called after each trial that ran here; setting ``stop`` (from another
    thread) stops the study: pending trials are cancelled and :class:`Stopped` is raised. However
    the run ends early (KeyboardInterrupt too), pending trials are cancelled and a pool of our own
    is shut down. Returns the DataFrame (and the item answers if ``return_items``).
    """
    n_participants, seed, workers, params, trial_fn, model = _check_study_args(
        n_participants, seed, executor, workers, params, trial_fn, model, order)
    if keep is not None and not isinstance(keep, resume.TrialStore):
        keep = resume.TrialStore(keep, _study_manifest(n_participants, seed, params, trial_fn, order), name="keep")
    tasks, meta = _plan_study(n_participants, seed, params, trial_fn, order)
    keys = [resume.trial_key(m["participant"], m["condition"]) for m in meta]
    results = _run_trials(tasks, keys, executor, workers, progress, keep, on_trial, stop)
    df, items = _study_table(meta, results, model, np.random.SeedSequence([seed, 0xA115]))
    return (df, items) if return_items else df


class Stopped(Exception):
    """``run_study`` was stopped through its ``stop`` event (its finished trials are kept)."""


POLL_S = 0.2
"""How often (seconds) a study waiting for its trials looks at its ``stop`` event."""


def _study_manifest(n_participants: int, seed: int, params: Params, trial_fn: Callable, order: str) -> dict:
    """What determines every trial of ``run_study`` (the manifest of its ``keep`` folder)."""
    return {"what": "trials of hrc.study.run_study", "n_participants": int(n_participants), "seed": int(seed),
            "order": order, "params_sha256": resume.params_hash(params), "trial_fn": resume.describe(trial_fn)}


def _check_study_args(n_participants, seed, executor, workers, params, trial_fn, model, order) -> tuple:
    """``run_study``'s arguments checked before any work: (n, seed, workers, params, trial_fn, model)."""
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
    model = _check_model(load_model() if model is None else model)
    if order not in ORDERS:
        raise ValueError(f"order = {order!r} is invalid: must be one of {', '.join(ORDERS)}")
    return int(n_participants), int(seed), workers, params, trial_fn, model


def _plan_study(n_participants: int, seed: int, params: Params, trial_fn: Callable, order: str):
    """Every trial of the study, in participant x position order: (tasks for ``_run_one``, their
    table rows' design columns). Runs each participant's training block (in this process)."""
    from . import human

    people = human.population(n_participants, seed)
    orders = condition_orders(n_participants) if order == "williams" else [CONDITIONS] * n_participants
    tasks, meta = [], []
    for i, (p, sequence, ss) in enumerate(zip(people, orders, np.random.SeedSequence(seed).spawn(n_participants))):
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
    return tasks, meta


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the driver's to handle (it stops the pool), not each worker's."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_trials(tasks: list, keys: list, executor, workers: int, progress: bool, store, on_trial, stop) -> list:
    """The measures of every task, in the tasks' order: kept ones from ``store``, the others run in
    ``executor``, in a pool of ``workers`` processes of our own, or here; each kept as it finishes."""
    from tqdm.auto import tqdm

    results: list = [None] * len(tasks) if store is None else [store.load(k) for k in keys]
    todo = [j for j, r in enumerate(results) if r is None]
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc="trials", disable=not progress)

    def finish(j: int, measures: dict) -> None:
        results[j] = measures if store is None else store.save(keys[j], measures)
        bar.update()
        if on_trial is not None:
            on_trial(keys[j] if store is None else store.prefix + keys[j])

    own, ok = None, False
    try:
        if executor is None and (workers == 1 or not todo):
            for j in todo:
                if stop is not None and stop.is_set():
                    raise Stopped("run_study stopped")
                finish(j, _run_one(tasks[j]))
        else:
            if executor is None:
                own = executor = cf.ProcessPoolExecutor(max_workers=min(int(workers), len(todo)),
                                                        initializer=_ignore_sigint)
            _gather(executor, tasks, todo, finish, stop)
        ok = True
    finally:
        bar.close()
        if own is not None:
            _close_pool(own, abort=not ok)
    return results


def _gather(executor, tasks: list, todo: list, finish: Callable, stop) -> None:
    """Submit ``tasks[j]`` for j in ``todo`` and ``finish`` each as it completes; cancel the pending
    ones however this ends early (an error, KeyboardInterrupt, ``stop``)."""
    futs = {executor.submit(_run_one, tasks[j]): j for j in todo}
    pending = set(futs)
    try:
        while pending:
            done, pending = cf.wait(pending, timeout=None if stop is None else POLL_S,
                                    return_when=cf.FIRST_COMPLETED)
            for fut in sorted(done, key=futs.get):
                finish(futs[fut], fut.result())
            if stop is not None and stop.is_set() and pending:
                raise Stopped("run_study stopped")
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise


def _close_pool(pool: cf.ProcessPoolExecutor, abort: bool) -> None:
    """Shut our own pool down: wait for it after a whole run; after an early end, cancel what is
    queued and end the worker processes now (their trials are lost, the kept ones are not)."""
    if not abort:
        pool.shutdown()
        return
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        p.terminate()
    for p in procs:
        p.join()


def _study_table(meta: list, results: list, model: ResponseModel, ss_answers: np.random.SeedSequence):
    """The tidy table (design columns, then the trial measures, then the scores) and the item answers."""
    rows = []
    for m, r in zip(meta, results):
        r = {k: v for k, v in r.items() if k != "condition"}
        rows.append({**m, **r})
    df = pd.DataFrame(rows).sort_values(["participant", "condition"], kind="stable").reset_index(drop=True)
    scores, items = answer_questionnaires(df, model, ss_answers)
    for col in scores.columns:
        df[col] = scores[col].to_numpy()
    return df, items


def load_fixed_order_study(path: str | Path | None = None) -> pd.DataFrame:
    """The default participants run in the fixed order C1, C2, C3, C4 (written by ``REFIT_COMMAND``)."""
    return load_default_study(FIXED_PATH if path is None else path)


def practice_by_block(study_df: pd.DataFrame, columns=("assembly_time_s",)) -> pd.DataFrame:
    """Mean of ``columns`` by position in the session (block 1..4), whatever the condition."""
    _table(study_df, "study_df", ("order", *columns))
    return study_df.groupby("order")[list(columns)].mean().rename_axis("block")


def practice_effect(study_df: pd.DataFrame, column: str = "assembly_time_s") -> dict:
    """Change of ``column`` per block (position in the session) with participant and condition held
    fixed: OLS ``column ~ C(participant) + C(condition) + block`` (statsmodels); slope, its 95 % CI,
    and the slope as a share of the mean."""
    import statsmodels.formula.api as smf

    if not isinstance(column, str):
        raise ValueError(f"column = {column!r} is invalid: must be the name of a column of study_df")
    _table(study_df, "study_df", ("participant", "condition", "order", column))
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

    params = _checks.params(params, "params")
    participants = list(participants) if not isinstance(participants, (str, bytes)) else participants
    if not isinstance(participants, list) or not participants or not all(
            hasattr(p, "learning_rate") for p in participants):
        raise ValueError(f"participants = {participants!r:.60} is invalid: must be a non-empty list of "
                         "participants (hrc.human.population(...))")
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
    columns = [columns] if isinstance(columns, str) else list(columns)
    _table(williams_df, "williams_df", ("condition", *columns))
    _table(fixed_df, "fixed_df", ("condition", *columns))
    out = {}
    for col in columns:
        w, f = williams_df.groupby("condition")[col].mean(), fixed_df.groupby("condition")[col].mean()
        out[(col, "Williams")], out[(col, "fixed order")], out[(col, "fixed - Williams")] = w, f, f - w
    return pd.DataFrame(out)


def population_robustness(seeds, n_participants: int = 20, workers: int = 2, executor: cf.Executor | None = None,
                          model: ResponseModel | None = None, paper: dict | None = None) -> pd.DataFrame:
    """The whole study (physics and answers, shipped response model) for fresh populations: one row
    per decision and seed, whether it agrees with the paper, and its group (calibrated / emergent).
    A few minutes per seed on two cores."""
    from .stats import reproduction_table

    seeds = [_checks.seed(s, "each of seeds") for s in seeds]
    if not seeds:
        raise ValueError("seeds = [] is invalid: must hold at least one population seed")
    model = load_model() if model is None else model
    out = []
    for s in seeds:
        df = run_study(n_participants, int(s), executor=executor, workers=workers, model=model, progress=False)
        t = reproduction_table(df, paper)
        t = t[t["test"]].assign(seed=int(s))
        out.append(t[["seed", "measure", "quantity", "group", "agree"]])
    return pd.concat(out, ignore_index=True)
