"""What eq. (23)'s trust constraint T >= T_min does in the closed loop (issue 28, item 1).

Two measurements, both on the study's own trials (participant, training, identified coefficients,
T_min, seed, practice: :func:`hrc.study.design._plan_study`):

* **the same trial with T_min = 0** (common random numbers: every random stream is the trial's
  own, so the two runs differ only by the constraint): Δv_avg, Δ mean trust, Δ assembly time, and
  the shares of MPC ticks where the constraint binds or is relaxed (:func:`hrc.trial.speed.constraint_state`);
* **a shadow solve at every tick** (:func:`trial_with_shadow`): the same inputs (state, forecast,
  gains, previous plan) solved again with T_min = 0, so the first input with and without the
  constraint is compared *at the same state*, tick by tick, before the two closed loops drift apart.
  A tick where the constraint binds and ``v < v_free`` is a moment where it slows the robot.

Nothing here changes a trial: the runs use :func:`hrc.trial.loop.run_trial`'s ``mpc_factory`` hook.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from .. import _checks
from ..nmpc import problems as nmpc
from ..params import DEFAULT, Params
from ..trial import speed

__all__ = ["shadow_factory", "trial_with_shadow", "study_trials", "row_trial", "compare", "horizon_error",
           "resolve", "V_EPS"]

V_EPS = 1e-6
"""|v - v_free| above which the constraint is said to change the applied input (chosen: the two
backends agree on the plan to 1e-5 and on a same-backend re-solve to round-off; 1e-6 is far above
the latter and below any speed change that matters, 1e-6 of v_phys is 0.4 micrometre per second)."""


def _free(params: Params) -> Params:
    """``params`` without the trust constraint (T_min = 0 in eq. (23)) and nothing else changed: the
    path split, which moves with T_min (``PathSelectionParams.relative``), is pinned where it was."""
    split = params.paths.rows_for(params.mpc.T_min)
    paths = dataclasses.replace(params.paths, table=split) if params.paths.table is None else params.paths
    return dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=0.0), paths=paths)


_SOLVE_ARGS = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")   # TrustMPC.solve's


class _ShadowTrust(nmpc.TrustMPC):
    """eq. (23) as the trial builds it; each solve is repeated with T_min = 0 on the same inputs and
    the same previous plan (the SCP's first tangent), and both first inputs are logged."""

    def __init__(self, params: Params, rows: list) -> None:
        super().__init__(params)
        self.rows = rows
        self.shadow = nmpc.TrustMPC(_free(params))

    def solve(self, *args, **kw):
        prev = None if self._fb._plan is None else self._fb._plan.copy()
        res = super().solve(*args, **kw)
        self.shadow._fb._plan = prev
        free = self.shadow.solve(*args, **kw)
        T_min = self.params.mpc.T_min
        T = res.predicted.get("T_model") if res.predicted else None
        x = dict(zip(_SOLVE_ARGS, args), **kw)
        self.rows.append({
            "S_R0": float(x["S_R0"]), "S_H0": float(x["S_H0"]), "g": np.array(x["g"], float),
            "S_H_fc": np.array(x["S_H"], float), "plan": np.array(res.plan, float),
            "inputs": {k: (np.array(v, float) if np.ndim(v) else float(v)) for k, v in x.items()},
            "prev_plan": prev,
            "state": speed.constraint_state(res, T_min), "v": res.v, "v_free": free.v,
            "slack": res.slack, "free_fallback": free.fallback,
            "T1": float(T[1]) if T is not None else np.nan,
            "min_T_later": float(np.min(T[2:])) if T is not None and len(T) > 2 else np.nan,
            "min_T_free_later": (float(np.min(free.predicted["T_model"][2:]))
                                 if free.predicted and len(free.predicted.get("T_model", ())) > 2 else np.nan),
        })
        return res


def shadow_factory(rows: list):
    """An ``mpc_factory`` for :func:`hrc.trial.loop.run_trial` that builds the trial's own MPC and, in C3 and
    C4, appends one dict per solve to ``rows`` (a list): the solve's ``S_R0``, ``S_H0``, forecast
    ``S_H_fc`` = S_H(1..N), gains ``g`` and ``plan``; ``state`` (:func:`hrc.trial.speed.constraint_state`),
    the applied ``v`` and the ``v_free`` of the same solve at T_min = 0, ``slack``, the convex model's
    ``T1`` and ``min_T_later`` (min over k = 2..N), and the latter at T_min = 0; ``inputs`` (the
    solve's keywords) and ``prev_plan`` re-create the solve (:func:`resolve`)."""
    if not isinstance(rows, list):
        raise ValueError(f"rows = {rows!r:.80} is invalid: must be a list (one dict per solve is appended)")

    def factory(condition, params: Params):
        return _ShadowTrust(params, rows) if condition.uses_trust else speed.make_mpc(condition, params)

    return factory


def trial_with_shadow(participant, condition: str, seed: int, params: Params = DEFAULT, **kw):
    """:func:`hrc.trial.loop.run_trial` with the shadow solves of :func:`shadow_factory`: (the
    :class:`hrc.trial.loop.TrialResult`, a DataFrame of the solves with the tick time ``t``). The trial
    itself is the one ``run_trial`` gives with the same arguments (the shadow only reads)."""
    from ..trial import loop as trial

    rows: list = []
    res = trial.run_trial(participant, condition, seed, params, mpc_factory=shadow_factory(rows), **kw)
    ticks = pd.DataFrame(rows)
    if len(ticks):
        per = round(params.control.Ts_mpc / params.control.Ts_clik)
        ticks.insert(0, "t", res.log["t"].to_numpy()[::per][:len(ticks)])
        ticks["dv"] = ticks["v"] - ticks["v_free"]
    return res, ticks


def study_trials(participants, conditions=("C3", "C4"), n_participants: int = 20, seed: int = 0,
                 params: Params = DEFAULT) -> list[dict]:
    """The study's trials of ``participants`` (indices) in ``conditions``, each set up alone as
    ``hrc.study.design.run_study(n_participants, seed, params=params)`` runs it (:func:`hrc.study.design.trial_setup`:
    the participant, their training block, identified coefficients and T_min, the trial seed and the
    practice before the trial): a list of dicts with ``index`` and the ``run_trial`` arguments
    (``participant``, ``condition``, ``seed``, ``params``, ``trust_coeffs``, ``products_before``).
    Each participant's training block runs once."""
    from . import design as study

    if isinstance(participants, (str, bytes)) or not hasattr(participants, "__iter__"):
        raise ValueError(f"participants = {participants!r:.80} is invalid: must be a list of participant indices")
    out = []
    for i in participants:
        trained = None
        for c in conditions:
            setup = study.trial_setup(int(i), c, n_participants, seed, params,
                                      training_fn=(lambda *a, _t=trained: _t) if trained is not None else None)
            trained = setup["training"]
            out.append({"index": int(i), **{k: setup[k] for k in ("participant", "condition", "seed", "params",
                                                                   "trust_coeffs", "products_before")}})
    return out


def row_trial(row, n_participants: int = 20, seed: int = 0, params: Params = DEFAULT) -> dict:
    """The trial of one row of a study table (``hrc.study.design.run_study(n_participants, seed)``, e.g. the
    shipped :func:`hrc.study.design.load_default_study`) set up from the row alone, without re-running the
    training block: the participant (``hrc.human.population_member``), the row's identified
    ``a_hat, b_hat, c_hat`` and ``T_min``, its ``trial_seed``, and the practice before it as the
    study counts it (the training block, then ``order - 1`` trials of N_p products). A dict like
    :func:`study_trials`'s. The trial is the row's as long as the table is current (its trust
    columns then equal a fresh run's: ``hrc trial`` and the study's own tests check that)."""
    from .. import human

    params = _checks.params(params)
    need = ("participant", "condition", "order", "trial_seed", "a_hat", "b_hat", "c_hat", "T_min")
    missing = [k for k in need if k not in row]
    if missing:
        raise ValueError(f"row is invalid: lacks {', '.join(missing)} (a row of the study table)")
    i = int(row["participant"])
    p_params = dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=float(row["T_min"])))
    return {"index": i, "participant": human.population_member(i, n_participants, seed, params),
            "condition": str(row["condition"]), "seed": int(row["trial_seed"]), "params": p_params,
            "trust_coeffs": (float(row["a_hat"]), float(row["b_hat"]), float(row["c_hat"])),
            "products_before": params.task.n_training + (int(row["order"]) - 1) * params.task.N_p}


def compare(task: dict, T_min: float | None = None, shadow: bool = True, results: bool = False) -> tuple:
    """One study trial (a dict of :func:`study_trials`) run as it is (or with ``T_min`` in place of the
    participant's) and again with T_min = 0, common random numbers. Returns a row (participant,
    condition, T_min, binding and relaxed shares, v_avg / mean trust / assembly time with and without
    the constraint and their differences, the safe paths, the shadow counts) and the per-tick shadow
    table; with ``results``, also the two :class:`hrc.trial.loop.TrialResult` (with the constraint, without)."""
    from ..trial import loop as trial

    keys = ("index", "participant", "condition", "seed", "params", "trust_coeffs", "products_before")
    if not isinstance(task, dict) or not set(keys) <= set(task):
        raise ValueError(f"task = {_checks.short(task)} is invalid: must be a trial of study_trials "
                         f"(a dict with {', '.join(keys)})")
    params = task["params"]
    if T_min is not None:
        params = dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=float(T_min)))
    kw = {"trust_coeffs": task["trust_coeffs"], "products_before": task["products_before"]}
    args = (task["participant"], task["condition"], task["seed"])
    if shadow:
        res, ticks = trial_with_shadow(*args, params, **kw)
    else:
        res, ticks = trial.run_trial(*args, params, **kw), pd.DataFrame()
    free = trial.run_trial(*args, _free(params), **kw)
    m, f = res.measures, free.measures
    row = {"participant": task["index"], "condition": task["condition"], "T_min": params.mpc.T_min,
           "binding_share": m["trust_binding_share"], "relaxed_share": m["trust_relaxed_share"]}
    for k in ("v_avg", "mean_trust", "assembly_time_s"):
        row[k] = m[k]
        row[f"{k}_free"] = f[k]
        row[f"d_{k}"] = m[k] - f[k]
    starts = res.log.loc[res.log["path"].ne(res.log["path"].shift()), ["path", "T_avg"]]
    row["paths"] = int(len(starts))
    row["safe_paths"] = int(starts["path"].str.endswith("_safe").sum())
    row["T_avg_path_ends_min"] = float(starts["T_avg"].min())
    row["T_avg_path_ends_median"] = float(starts["T_avg"].median())
    if len(ticks):
        b = ticks["state"].eq("binding")
        row["binding_slower"] = int((b & (ticks["dv"] < -V_EPS)).sum())
        row["binding_faster"] = int((b & (ticks["dv"] > V_EPS)).sum())
        row["relaxed_changed"] = int((ticks["state"].eq("relaxed") & (ticks["dv"].abs() > V_EPS)).sum())
        row["relaxed_slower"] = int((ticks["state"].eq("relaxed") & (ticks["dv"] < -V_EPS)).sum())
        row["max_abs_dv"] = float(ticks["dv"].abs().max())
    return (row, ticks, res, free) if results else (row, ticks)


def horizon_error(ticks: pd.DataFrame, steps=(1, 3, 5, 10), log: pd.DataFrame | None = None,
                  per: int = 10) -> pd.DataFrame:
    """How far the MPC's model of eq. (13) is from the simulated robot over the horizon, from the
    per-solve table of :func:`trial_with_shadow` (solves every tick, in order).

    For the solve at tick k and m steps ahead: ``model`` is S_R(k) + sum_{j<m} g_k(j) v(k+j), the
    model with the gains predicted at k but the inputs actually applied at k..k+m-1 (so re-planning
    is not counted as model error); ``planned`` is the plan of tick k, S_R(k) + sum_{j<m} g_k(j)
    plan_k(j); ``sim`` is the S_R the simulator reached at tick k+m. Errors are in units of one
    full-speed step of the path under way (max g_k), per m: median, 95th percentile and max of
    |model - sim| and |planned - sim|, and the share of solves where the model is off by more than
    half a step. With the trial's ``log`` (100 Hz, :attr:`hrc.trial.loop.TrialResult.log`) the windows
    k..k+m are split (index ``window``): ``path`` (the robot moves on one path, no stop), ``pause``
    (a pick or place is predicted or happens, no stop) and ``stop`` (a protective stop); ``per``: log
    rows per solve (Ts_mpc / Ts_clik)."""
    if not isinstance(ticks, pd.DataFrame) or not {"S_R0", "g", "plan", "v"} <= set(ticks.columns):
        raise ValueError("ticks is invalid: must be the per-solve table of trial_with_shadow")
    S = ticks["S_R0"].to_numpy(float)
    v = ticks["v"].to_numpy(float)
    if log is not None:
        _checks.table(log, "log", ("stop", "robot_phase"))
        per = _checks.integer(per, "per", 1)
        stop = log["stop"].to_numpy(bool)[::per][:len(ticks)]
        moving = log["robot_phase"].eq("move").to_numpy()[::per][:len(ticks)]
    rows = []
    for m in steps:
        m = _checks.integer(m, "m", 1)
        rec = []
        for k in range(len(ticks) - m):
            g, plan = ticks["g"].iat[k], ticks["plan"].iat[k]
            if m > len(g) or not np.max(g) > 0:
                continue
            unit = float(np.max(g))
            kind = "all"
            if log is not None:
                kind = ("stop" if stop[k:k + m + 1].any() else
                        "pause" if (g[:m] == 0).any() or not moving[k:k + m + 1].all() else "path")
            rec.append((kind, abs(S[k] + float(np.dot(g[:m], v[k:k + m])) - S[k + m]) / unit,
                        abs(S[k] + float(np.dot(g[:m], plan[:m])) - S[k + m]) / unit))
        rec = pd.DataFrame(rec, columns=["window", "model", "planned"])
        groups = [("all", rec)] + ([(w, rec[rec["window"] == w]) for w in ("path", "pause", "stop")]
                                   if log is not None else [])
        for w, r in groups:
            if not len(r):
                continue
            rows.append({"window": w, "steps_ahead": m, "n": int(len(r)),
                         "model_median": float(r["model"].median()), "model_p95": float(r["model"].quantile(0.95)),
                         "model_max": float(r["model"].max()), "model_share_over_half": float((r["model"] > 0.5).mean()),
                         "planned_median": float(r["planned"].median()),
                         "planned_p95": float(r["planned"].quantile(0.95)), "planned_max": float(r["planned"].max())})
    out = pd.DataFrame(rows)
    return out.set_index(["window", "steps_ahead"]) if log is not None else out.drop(columns="window").set_index("steps_ahead")


def resolve(tick, params: Params, T_min: float | None = None):
    """Solve one recorded solve again (a row of :func:`trial_with_shadow`'s table: its ``inputs`` and
    the ``prev_plan`` the SCP started from) with ``params`` and ``T_min`` (default: params'): the
    :class:`hrc.nmpc.fallback.MPCResult`, plan and predicted trust included. With the trial's params
    it is the trial's own solve again."""
    try:
        inputs, prev_plan = tick["inputs"], tick["prev_plan"]
    except (TypeError, KeyError, IndexError):
        inputs = prev_plan = None
    if not isinstance(inputs, dict):
        raise ValueError(f"tick = {_checks.short(tick)} is invalid: must be a row of trial_with_shadow's table "
                         "(with its inputs and prev_plan)")
    params = _checks.params(params)
    if T_min is not None:
        params = dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=float(T_min)))
    mpc = nmpc.TrustMPC(params)
    mpc._fb._plan = None if prev_plan is None else np.array(prev_plan, float)
    return mpc.solve(**inputs)

