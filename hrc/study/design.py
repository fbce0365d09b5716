"""The synthetic within-subject study of Section V: its design and ``run_study``.

What is simulated and what is modelled:
- objective measures (v_avg, assembly time, waiting, desynchronisation, stops, computed trust)
  come from running the closed loop (``hrc.trial.loop.run_trial``) for every participant x condition;
  they are never drawn from, or calibrated to, the paper's numbers (one scale aside: the
  speed ``v_phys`` behind the normalised v = 1 was chosen so that a typical worker's C2 robot
  runs near the paper's 0.5, because the paper gives v only normalised);
- questionnaire answers come from the response model (``hrc.study.response``; the instruments in
  ``hrc.study.questionnaires``, its fit to the paper in ``hrc.study.calibration``), shipped in
  ``assets/response_model.json``; ``REFIT_COMMAND`` refits it. How robust the decisions are and the
  power against n are in ``hrc.study.power``.

Design: each participant does a training block in the simulated cell (``n_training`` products under
C2's controller, slowed and hurried on purpose; a trust report after each -> identified a, b, c
of eq. (20) and T_min, used by the C3/C4 controllers), then C1..C4 in the order of a Williams balanced Latin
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

from .. import _checks, conditions
from ..conditions import CONDITIONS
from ..params import DEFAULT, Params
from ..stats import ASSETS
from . import resume
from .response import REFIT_COMMAND, ResponseModel, _check_model, _table, answer_questionnaires, load_model

STUDY_PATH = ASSETS / "study_default.csv"
FIXED_PATH = ASSETS / "study_fixed_order.csv"
N_TRAINING = DEFAULT.task.n_training
"""Products in the training block (``TaskParams.n_training``, 12, assembled in the simulated cell by
:func:`training_block`; chapter 06 gives the identification error they leave)."""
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
    from ..trial.loop import run_trial

    return run_trial


def _run_one(task: tuple) -> dict:
    """One trial in a worker: returns the measures (the per-tick log stays in the worker)."""
    trial_fn, participant, condition, seed, params, coeffs, before = task
    res = trial_fn(participant, condition, seed=seed, params=params, trust_coeffs=coeffs, products_before=before)
    return dict(res.measures)


TRAINING_CONDITION = "C2"
"""The controller the robot runs in the training block: the pHRI MPC of eq. (15). The trust MPC of
eq. (23) needs the participant's a, b, c, which the training is there to identify; the wheel of C1
would hand the excitation to the participant. C2's controller is the one every later autonomous
condition builds on, so the participant gets to know the robot as it will behave."""
TRAINING_FAMILIAR = 4
"""Training products first run with the unmodified controller (chosen: the participant gets used
to the task and the robot before the robot is varied; at Wright's curve the first products are
the slow ones)."""
TRAINING_BOUNDS = ((0.0, 0.2), (0.0, 1.0), (1.0, 1.0), (0.0, 1.0))
"""The excitation after the familiar products (chosen): the robot's speed is held in these bounds
(lo, hi) in turn, each for two products: slow (at most 0.2: the robot lags, the worker waits, P_R
drops and P_H hardly moves), nominal (the controller as it is), fast (1: the robot runs ahead of
the worker, both performances drop with the gap), nominal. Without it P_R and P_H vary together
and little over a training block, and b and c trade off (chapter 06)."""
MIN_TRAINING_REPORTS = 6
"""Fewest finished training products from which a, b, c are identified (5 equations for 3
unknowns); with fewer (a training trial cut short by ``max_time``, or a test double with no log)
the participant keeps the population's coefficients and ``params.mpc.T_min``."""


def training_caps(n_products: int, excite: bool = True) -> tuple[tuple[float, float], ...]:
    """The speed bounds (lo, hi) of each training product: :data:`TRAINING_FAMILIAR` products at
    (0, 1) (the controller unchanged), then :data:`TRAINING_BOUNDS` in turn, two products each; all
    (0, 1) when ``excite`` is False (the no-excitation block)."""
    n_products = _checks.integer(n_products, "n_products", 1)
    if not isinstance(excite, (bool, np.bool_)):
        raise ValueError(f"excite = {excite!r} is invalid: must be True or False")
    free = (0.0, 1.0)
    if not excite:
        return (free,) * n_products
    return tuple(free if j < TRAINING_FAMILIAR
                 else TRAINING_BOUNDS[((j - TRAINING_FAMILIAR) // 2) % len(TRAINING_BOUNDS)] for j in range(n_products))


class _CappedMPC:
    """The training controller: eq. (15)'s MPC whose speed is held in per-product bounds (those of the
    robot's product ``floor(S_R)``, eq. (12) counting products), applied to the solved v like an
    operator's speed override."""

    def __init__(self, inner, caps: tuple):
        self.inner, self.caps = inner, caps

    @property
    def fail_next(self):
        return self.inner.fail_next

    @fail_next.setter
    def fail_next(self, value) -> None:
        self.inner.fail_next = value

    def solve(self, S_R0, *args, **kw):
        res = self.inner.solve(S_R0, *args, **kw)
        lo, hi = self.caps[min(max(int(S_R0), 0), len(self.caps) - 1)]
        v = min(max(res.v, lo), hi)
        return res if v == res.v else dataclasses.replace(res, v=v)


@dataclasses.dataclass(frozen=True)
class TrainingMPC:
    """``mpc_factory`` of the training trial (picklable, so it runs in a worker): the condition's MPC
    (:func:`hrc.trial.speed.make_mpc`) under the per-product speed caps ``caps``."""

    caps: tuple

    def __post_init__(self) -> None:
        ok = isinstance(self.caps, tuple) and len(self.caps) >= 1
        try:
            ok = ok and all(len(c) == 2 and 0 <= float(c[0]) <= float(c[1]) for c in self.caps)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(f"TrainingMPC.caps = {_checks.short(self.caps)} is invalid: must be a non-empty tuple of "
                             "(lo, hi) speed caps per product, 0 <= lo <= hi (training_caps)")

    def __call__(self, condition, params):
        from ..trial.speed import make_mpc

        return _CappedMPC(make_mpc(condition, params), self.caps)


def _training_params(params: Params) -> Params:
    """The training trial's parameters: ``n_training`` products in one trial."""
    return dataclasses.replace(params, task=dataclasses.replace(params.task, N_p=params.task.n_training))


def training_block(participant, ss: np.random.SeedSequence, params: Params = DEFAULT, trial_fn: Callable | None = None,
                   excite: bool = True) -> dict:
    """The training block of one participant, in the simulated cell (Section IV-C, V-E).

    One closed-loop trial of ``params.task.n_training`` products (``trial_fn``, default
    :func:`hrc.trial.loop.run_trial`, with its ``max_time``) under :data:`TRAINING_CONDITION`'s controller
    with the speed caps of :func:`training_caps`; the worker starts unpractised
    (``products_before=0``). After each finished product the participant reports trust from their
    true eq. (20) driven by that product's mean P_R and P_H (:func:`hrc.trust.product_performance`,
    :func:`hrc.trust.report_trust`). From the reports only: (a, b, c) by the constrained fit
    (:func:`hrc.trust.identify`, ``lag=0``) and T_min by :func:`hrc.trust.T_min_from_reports` on the
    uncapped products. Returns a dict: ``abc``, ``T_min``, ``identified`` (False when fewer than
    :data:`MIN_TRAINING_REPORTS` products finished: population coefficients and
    ``params.mpc.T_min``), ``reports`` (the DataFrame of products, caps and reports), ``fit``
    (the :class:`hrc.trust.TrustFit` or None) and ``result`` (the training trial).

    Two approximations, said here: the caps follow the robot's product (``floor(S_R)``) while a
    report's caps are those of the worker's product of the same number, so a product next to a change
    of caps may be labelled with its neighbour's (the robot runs up to about one product ahead or
    behind); and a block cut by ``trial_fn``'s ``max_time`` (600 s for ``run_trial``; the 20 default
    participants finish their 12 products in 167-421 s) reports only its finished products. A
    ``trial_fn`` must accept ``mpc_factory=`` (as ``run_trial`` does)."""
    from .. import trust

    if not isinstance(ss, np.random.SeedSequence):
        raise ValueError(f"ss = {ss!r:.60} is invalid: must be a numpy.random.SeedSequence (the participant's stream)")
    params = _checks.params(params, "params")
    trial_fn = _default_trial_fn() if trial_fn is None else trial_fn
    s_trial, s_report = ss.spawn(2)
    caps = training_caps(params.task.n_training, excite)
    res = trial_fn(participant, TRAINING_CONDITION, seed=int(s_trial.generate_state(1)[0]),
                   params=_training_params(params), trust_coeffs=None, products_before=0,
                   mpc_factory=TrainingMPC(caps))
    log = getattr(res, "log", None)
    perf = (trust.product_performance(log, params.task.h) if isinstance(log, pd.DataFrame)
            else trust.product_performance(pd.DataFrame(columns=["t", "c_h", "human_phase", "P_R", "P_H"])))
    perf = perf.assign(v_lo=[caps[j - 1][0] for j in perf["product"]], v_hi=[caps[j - 1][1] for j in perf["product"]])
    out = {"abc": (params.trust.a, params.trust.b, params.trust.c), "T_min": params.mpc.T_min,
           "identified": False, "fit": None, "result": res}
    if len(perf) == 0:
        out["reports"] = perf.assign(T_true=[], report=[], T_report=[])
        return out
    rep = trust.report_trust(participant, perf["P_R"].to_numpy(), perf["P_H"].to_numpy(),
                             np.random.default_rng(s_report), params=params)
    out["reports"] = perf.assign(T_true=rep["T_true"].to_numpy(), report=rep["report"].to_numpy(),
                                 T_report=rep["T_report"].to_numpy())
    if len(perf) >= MIN_TRAINING_REPORTS:
        fit = trust.identify(rep["T_report"], rep["P_R"], rep["P_H"], method="constrained", lag=0)
        out.update(abc=fit.abc, fit=fit, identified=True,
                   T_min=trust.T_min_from_reports(rep["T_report"], _nominal(perf), T_bar=params.mpc.T_bar))
    return out


def _nominal(perf: pd.DataFrame) -> np.ndarray:
    """The training products on which the robot ran its controller unchanged (bounds (0, 1))."""
    return ((perf["v_lo"] <= 0.0) & (perf["v_hi"] >= 1.0)).to_numpy()


def training(participant, ss: np.random.SeedSequence, params: Params = DEFAULT, trial_fn: Callable | None = None) -> dict:
    """What the study keeps of a participant's training block (:func:`training_block`), as JSON-able
    numbers: ``a_hat``, ``b_hat``, ``c_hat``, ``T_min``, ``identified``, ``n_train_products``."""
    return training_record(training_block(participant, ss, params, trial_fn))


def training_record(block: dict) -> dict:
    """The study's record of a :func:`training_block` (what :func:`training` returns)."""
    if not isinstance(block, dict) or not {"abc", "T_min", "identified", "reports"} <= set(block):
        raise ValueError(f"block = {block!r:.60} is invalid: must be the dict of hrc.study.design.training_block")
    a, b, c = block["abc"]
    return {"a_hat": float(a), "b_hat": float(b), "c_hat": float(c), "T_min": float(block["T_min"]),
            "identified": bool(block["identified"]), "n_train_products": int(len(block["reports"]))}


def synthetic_training(participant, ss: np.random.SeedSequence, params: Params = DEFAULT, trial_fn: Callable | None = None) -> dict:
    """The earlier, non-simulated training block (kept for comparison and for fast tests of the
    study's plumbing): ``n_training`` products with performances drawn uniformly
    (:func:`hrc.trust.simulate_reports`), the constrained fit and :func:`hrc.trust.individual_T_min`;
    ``trial_fn`` is not used. Same record as :func:`training`."""
    from .. import trust

    if not isinstance(ss, np.random.SeedSequence):
        raise ValueError(f"ss = {ss!r:.60} is invalid: must be a numpy.random.SeedSequence (the participant's stream)")
    params = _checks.params(params, "params")
    rep = trust.simulate_reports(participant, params.task.n_training, np.random.default_rng(ss), params=params)
    a, b, c = trust.identify(rep["T_report"], rep["P_R"], rep["P_H"], method="constrained").abc
    return {"a_hat": float(a), "b_hat": float(b), "c_hat": float(c),
            "T_min": trust.individual_T_min((a, b, c), rep["P_R"], rep["P_H"], params),
            "identified": True, "n_train_products": int(params.task.n_training)}


def _train_one(task: tuple) -> dict:
    """One participant's training in a worker: the record of ``training_fn``."""
    training_fn, participant, ss, params, trial_fn = task
    return dict(training_fn(participant, ss, params, trial_fn))


def run_study(n_participants: int = 20, seed: int = 0, executor: cf.Executor | None = None, workers: int = 2,
              params: Params = DEFAULT, progress: bool = True, trial_fn: Callable | None = None,
              model: ResponseModel | None = None, return_items: bool = False, order: str = "williams", *,
              keep: str | Path | resume.TrialStore | None = None, on_trial: Callable[[str], None] | None = None,
              stop: threading.Event | None = None, training_fn: Callable | None = None):
    """Run the synthetic study: one row per participant x condition (tidy), sorted.

    Participants come from ``hrc.human.population(n, seed, params)`` (their traits from
    ``params.human``); every random stream (training,
    each trial's seed, the questionnaire answers) is derived up front from
    ``SeedSequence(seed)``, so the table is identical whatever the executor and worker count.
    Trials run in ``executor`` (any ``concurrent.futures.Executor``, e.g. a dask.distributed
    ``Client.get_executor()``); when None, a ``ProcessPoolExecutor(workers)``, or in this
    process when ``workers == 1``. ``trial_fn`` defaults to ``hrc.trial.loop.run_trial``; ``model`` to
    the shipped response model. ``order`` is ``"williams"`` (the paper's counterbalancing) or
    ``"fixed"`` (C1..C4 for all). The worker practises across the session: a trial in position j
    (1-based) follows the training block and j - 1 trials of ``N_p`` products (``products_before``).

    ``keep``, a folder (or a ``hrc.study.resume.TrialStore``), keeps every trial as it finishes
    (``P03_C2.json``) beside a manifest of the arguments that determine the trials; run again with
    the same arguments, only the missing trials run, and the table is the same, byte for byte, as
    an uninterrupted run's; with other arguments the folder is refused (``ManifestMismatch``).
    ``on_trial(key)`` is called after each trial that ran here; setting ``stop`` (from another
    thread) stops the study: pending trials are cancelled and :class:`Stopped` is raised. However
    the run ends early (KeyboardInterrupt too), pending trials are cancelled and a pool of our own
    is shut down. Returns the DataFrame (and the item answers if ``return_items``).

    Training first: each participant's training block (``training_fn``, default :func:`training`:
    ``n_training`` products in the simulated cell through ``trial_fn``, reports, the identified
    a, b, c and T_min) runs in the same executor and is kept in ``keep``'s ``training`` subfolder;
    then the trials, each set up as :func:`trial_setup` sets one up alone (``hrc trial``).
    """
    n_participants, seed, workers, params, trial_fn, model = _check_study_args(
        n_participants, seed, executor, workers, params, trial_fn, model, order)
    training_fn = _check_training_fn(training_fn)
    if keep is not None and not isinstance(keep, resume.TrialStore):
        manifest = _study_manifest(n_participants, seed, params, trial_fn, order)
        if training_fn is not training:
            manifest["training_fn"] = resume.describe(training_fn)
        keep = resume.TrialStore(keep, manifest, name="keep")
    people, orders, streams = _participants(n_participants, seed, order, params)
    t_tasks = [(training_fn, p, s_train, params, trial_fn) for p, (s_train, _) in zip(people, streams)]
    t_keys = [f"P{i:02d}_training" for i in range(n_participants)]
    t_store = None if keep is None else resume.TrialStore(keep.folder / "training", keep.manifest, prefix=keep.prefix)
    t_ident = [{"participant": i, "condition": "training", "seed": int(seed)} for i in range(n_participants)]
    trainings = _run_trials(t_tasks, t_keys, executor, workers, progress, t_store, None, stop, fn=_train_one,
                            desc="training", ident=t_ident)
    tasks, meta = _plan_study(people, orders, streams, trainings, params, trial_fn)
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
    return {"what": "trials of hrc.study.design.run_study", "n_participants": int(n_participants), "seed": int(seed),
            "order": order, "params_sha256": resume.params_hash(params), "trial_fn": resume.describe(trial_fn)}


def _check_study_args(n_participants, seed, executor, workers, params, trial_fn, model, order,
                      check_model: bool = True) -> tuple:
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
        raise ValueError(f"trial_fn = {trial_fn!r} is invalid: must be a function like hrc.trial.loop.run_trial")
    model = _check_model(load_model() if model is None else model) if check_model else None
    if order not in ORDERS:
        raise ValueError(f"order = {order!r} is invalid: must be one of {', '.join(ORDERS)}")
    return int(n_participants), int(seed), workers, params, trial_fn, model


def _check_training_fn(training_fn) -> Callable:
    training_fn = training if training_fn is None else training_fn
    if not callable(training_fn):
        raise ValueError(f"training_fn = {training_fn!r:.60} is invalid: must be a function like hrc.study.design.training")
    return training_fn


def _participant_stream(i: int, seed: int) -> tuple[np.random.SeedSequence, dict]:
    """Participant ``i``'s training stream and their trial seed in each condition: the ``i``-th child
    of ``SeedSequence(seed)`` (as ``spawn(n)[i]`` gives it), split in two."""
    root = np.random.SeedSequence(seed)
    ss = np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, int(i)), pool_size=root.pool_size)
    s_train, s_trials = ss.spawn(2)
    # one seed per participant and condition (not per position): the same trial draws under
    # either order, so a Williams and a fixed-order run differ only by the practice before each
    return s_train, dict(zip(CONDITIONS, (int(x) for x in s_trials.generate_state(len(CONDITIONS)))))


def _participants(n_participants: int, seed: int, order: str, params: Params = DEFAULT):
    """The study's participants (drawn from ``params.human``), their condition orders and streams
    (training, trial seeds)."""
    from .. import human

    people = human.population(n_participants, seed, params)
    orders = condition_orders(n_participants) if order == "williams" else [CONDITIONS] * n_participants
    return people, orders, [_participant_stream(i, seed) for i in range(n_participants)]


def _trial_task(trial_fn: Callable, participant, condition: str, position: int, trial_seed: int, trained: dict,
                params: Params) -> tuple:
    """The task of ``_run_one`` for one trial: the participant's identified coefficients and T_min,
    the trial seed, and the practice before it (the training block, then ``position`` trials of N_p)."""
    p_params = dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=float(trained["T_min"])))
    coeffs = (float(trained["a_hat"]), float(trained["b_hat"]), float(trained["c_hat"]))
    before = params.task.n_training + position * params.task.N_p
    return (trial_fn, participant, condition, trial_seed, p_params, coeffs, before)


def _plan_study(people, orders, streams, trainings, params: Params, trial_fn: Callable):
    """Every trial of the study, in participant x position order: (tasks for ``_run_one``, their
    table rows' design columns), from the participants' training records."""
    tasks, meta = [], []
    for i, (p, sequence, (_, trial_seeds), trained) in enumerate(zip(people, orders, streams, trainings)):
        for pos, c in enumerate(sequence):
            tasks.append(_trial_task(trial_fn, p, c, pos, trial_seeds[c], trained, params))
            meta.append({"participant": i, "condition": c, "order": pos + 1, "sequence": "-".join(sequence),
                         "trial_seed": trial_seeds[c], "a_hat": float(trained["a_hat"]),
                         "b_hat": float(trained["b_hat"]), "c_hat": float(trained["c_hat"]),
                         "T_min": float(trained["T_min"]), "wheel_style": getattr(p, "wheel_style", "")})
    return tasks, meta


def trial_setup(participant_index: int, condition: str, n_participants: int = 20, seed: int = 0,
                params: Params = DEFAULT, trial_fn: Callable | None = None, order: str = "williams",
                training_fn: Callable | None = None) -> dict:
    """The study's trial of one participant in one condition, set up alone: what
    ``run_study(n_participants, seed, params=params, trial_fn=trial_fn, order=order)`` runs as row
    (participant_index, condition). The participant (``hrc.human.population_member``, from
    ``params.human``), their training block (run here, from the same stream: the same identified a, b, c and T_min), the
    trial seed and the practice before the trial (from its position in the participant's order).
    Returns a dict: ``participant``, ``condition``, ``seed``, ``params`` (with the participant's
    T_min), ``trust_coeffs``, ``products_before``, ``training`` (the record) and ``position``
    (1-based); ``trial_fn(participant, condition, seed=..., params=..., trust_coeffs=...,
    products_before=...)`` then gives that row's measures (``hrc trial`` does exactly that). A
    runnable condition outside the study (``hrc.conditions.RUNNABLE``) is set up as the trial after
    the participant's four, with a seed of its own (the study's trials are unchanged)."""
    from .. import human

    n_participants, seed, _, params, trial_fn, _ = _check_study_args(
        n_participants, seed, None, 1, params, trial_fn, None, order, check_model=False)
    i = _checks.integer(participant_index, "participant_index", 0)
    if i >= n_participants:
        raise ValueError(f"participant_index = {i} is invalid: the study has n_participants = {n_participants} "
                         f"(0 .. {n_participants - 1})")
    condition = _checks.choice(condition, "condition", conditions.runnable())
    training_fn = _check_training_fn(training_fn)
    person = human.population_member(i, n_participants, seed, params)
    sequence = condition_orders(n_participants)[i] if order == "williams" else CONDITIONS
    s_train, trial_seeds = _participant_stream(i, seed)
    trained = dict(training_fn(person, s_train, params, trial_fn))
    # a runnable condition outside the study (hrc.conditions.RUNNABLE) comes after the participant's four,
    # with a seed of its own from their stream and its seed key (the study's seeds stay as they are)
    pos = list(sequence).index(condition) if condition in sequence else len(sequence)
    trial_seed = trial_seeds[condition] if condition in trial_seeds else int(np.random.SeedSequence(
        seed, spawn_key=(i, conditions.seed_key(condition))).generate_state(1)[0])
    _, p, c, s, p_params, coeffs, before = _trial_task(trial_fn, person, condition, pos, trial_seed, trained, params)
    return {"participant": p, "condition": c, "seed": s, "params": p_params, "trust_coeffs": coeffs,
            "products_before": before, "training": trained, "position": pos + 1}


def _ignore_sigint() -> None:
    """Worker initialiser: Ctrl-C is the driver's to handle (it stops the pool), not each worker's."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_trials(tasks: list, keys: list, executor, workers: int, progress: bool, store, on_trial, stop,
                fn: Callable | None = None, desc: str = "trials", ident: list | None = None) -> list:
    """The records of every task (``fn(task)``, default ``_run_one``: a trial's measures), in the
    tasks' order: kept ones from ``store``, the others run in ``executor``, in a pool of ``workers``
    processes of our own, or here; each kept as it finishes. ``ident``: each task's identity in
    ``store`` (default: a trial task's participant, condition and seed)."""
    from tqdm.auto import tqdm

    fn = _run_one if fn is None else fn
    if ident is None:
        ident = [{"participant": int(t[1].index), "condition": t[2], "seed": int(t[3])} for t in tasks]  # hrc.study.resume
    results: list = [None] * len(tasks) if store is None else [store.load(k, i) for k, i in zip(keys, ident)]
    todo = [j for j, r in enumerate(results) if r is None]
    bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=desc, disable=not progress)

    def finish(j: int, measures: dict) -> None:
        results[j] = measures if store is None else store.save(keys[j], measures, ident[j])
        bar.update()
        if on_trial is not None:
            on_trial(keys[j] if store is None else store.prefix + keys[j])

    own, ok = None, False
    try:
        if executor is None and (workers == 1 or not todo):
            for j in todo:
                if stop is not None and stop.is_set():
                    raise Stopped("run_study stopped")
                finish(j, fn(tasks[j]))
        else:
            if executor is None:
                own = executor = cf.ProcessPoolExecutor(max_workers=min(int(workers), len(todo)),
                                                        initializer=_ignore_sigint)
            _gather(executor, tasks, todo, finish, stop, fn)
        ok = True
    finally:
        bar.close()
        if own is not None:
            _close_pool(own, abort=not ok)
    return results


def _gather(executor, tasks: list, todo: list, finish: Callable, stop, fn: Callable) -> None:
    """Submit ``tasks[j]`` for j in ``todo`` and ``finish`` each as it completes; cancel the pending
    ones however this ends early (an error, KeyboardInterrupt, ``stop``)."""
    futs = {executor.submit(fn, tasks[j]): j for j in todo}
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
    per decision and seed, whether it agrees with the paper, and its group (``stats.decision_group``:
    calibrated / questionnaire pair / physics; the null-model classes are ``hrc.study.power.decision_classes``).
    About five minutes per seed on two cores (20 training blocks, then 80 trials)."""
    from ..stats import reproduction_table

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
