"""What eq. (23)'s trust constraint T >= T_min does in the closed loop (issue 28, item 1).

Two measurements, both on the study's own trials (participant, training, identified coefficients,
T_min, seed, practice: :func:`hrc.study._plan_study`):

* **the same trial with T_min = 0** (common random numbers: every random stream is the trial's
  own, so the two runs differ only by the constraint): Δv_avg, Δ mean trust, Δ assembly time, and
  the shares of MPC ticks where the constraint binds or is relaxed (:func:`hrc.speed.constraint_state`);
* **a shadow solve at every tick** (:func:`trial_with_shadow`): the same inputs (state, forecast,
  gains, previous plan) solved again with T_min = 0, so the first input with and without the
  constraint is compared *at the same state*, tick by tick, before the two closed loops drift apart.
  A tick where the constraint binds and ``v < v_free`` is a moment where it slows the robot.

Nothing here changes a trial: the runs use :func:`hrc.trial.run_trial`'s ``mpc_factory`` hook.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd

from . import _checks, nmpc, speed
from .params import DEFAULT, Params

__all__ = ["shadow_factory", "trial_with_shadow", "study_trials", "compare", "V_EPS"]

V_EPS = 1e-6
"""|v - v_free| above which the constraint is said to change the applied input (chosen: the two
backends agree on the plan to 1e-5 and on a same-backend re-solve to round-off; 1e-6 is far above
the latter and below any speed change that matters, 1e-6 of v_phys is 0.4 micrometre per second)."""


def _free(params: Params) -> Params:
    return dataclasses.replace(params, mpc=dataclasses.replace(params.mpc, T_min=0.0))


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
        self.rows.append({
            "state": speed.constraint_state(res, T_min), "v": res.v, "v_free": free.v,
            "slack": res.slack, "free_fallback": free.fallback,
            "T1": float(T[1]) if T is not None else np.nan,
            "min_T_later": float(np.min(T[2:])) if T is not None and len(T) > 2 else np.nan,
            "min_T_free_later": (float(np.min(free.predicted["T_model"][2:]))
                                 if free.predicted and len(free.predicted.get("T_model", ())) > 2 else np.nan),
        })
        return res


def shadow_factory(rows: list):
    """An ``mpc_factory`` for :func:`hrc.trial.run_trial` that builds the trial's own MPC and, in C3 and
    C4, appends one dict per solve to ``rows`` (a list): ``state`` (:func:`hrc.speed.constraint_state`),
    the applied ``v`` and the ``v_free`` of the same solve at T_min = 0, ``slack``, the convex model's
    ``T1`` and ``min_T_later`` (min over k = 2..N), and the latter at T_min = 0."""
    if not isinstance(rows, list):
        raise ValueError(f"rows = {rows!r:.80} is invalid: must be a list (one dict per solve is appended)")

    def factory(condition, params: Params):
        return _ShadowTrust(params, rows) if condition.uses_trust else speed.make_mpc(condition, params)

    return factory


def trial_with_shadow(participant, condition: str, seed: int, params: Params = DEFAULT, **kw):
    """:func:`hrc.trial.run_trial` with the shadow solves of :func:`shadow_factory`: (the
    :class:`hrc.trial.TrialResult`, a DataFrame of the solves with the tick time ``t``). The trial
    itself is the one ``run_trial`` gives with the same arguments (the shadow only reads)."""
    from . import trial

    rows: list = []
    res = trial.run_trial(participant, condition, seed, params, mpc_factory=shadow_factory(rows), **kw)
    ticks = pd.DataFrame(rows)
    if len(ticks):
        per = round(params.control.Ts_mpc / params.control.Ts_clik)
        ticks.insert(0, "t", res.log["t"].to_numpy()[::per][:len(ticks)])
        ticks["dv"] = ticks["v"] - ticks["v_free"]
    return res, ticks


def study_trials(n_participants: int = 20, seed: int = 0, params: Params = DEFAULT,
                 participants=None, conditions=("C3", "C4")) -> list[dict]:
    """The study's C3/C4 trials as ``run_trial`` keywords (participant, condition, seed, the
    participant's params with their T_min, trust_coeffs, products_before), for ``participants``
    (indices; default all) of ``hrc.study.run_study(n_participants, seed)`` in the Williams order."""
    from . import study, trial

    n_participants = _checks.integer(n_participants, "n_participants", 2)
    tasks, meta = study._plan_study(n_participants, _checks.seed(seed), _checks.params(params), trial.run_trial,
                                    "williams")
    want = set(range(n_participants)) if participants is None else {int(i) for i in participants}
    out = []
    for (_, p, c, s, pp, coeffs, before), m in zip(tasks, meta):
        if m["participant"] in want and c in conditions:
            out.append({"index": m["participant"], "participant": p, "condition": c, "seed": s, "params": pp,
                        "trust_coeffs": coeffs, "products_before": before})
    return out


def compare(task: dict, T_min: float | None = None, shadow: bool = True) -> tuple[dict, pd.DataFrame]:
    """One study trial (a dict of :func:`study_trials`) run as it is (or with ``T_min`` in place of the
    participant's) and again with T_min = 0, common random numbers. Returns a row (participant,
    condition, T_min, binding and relaxed shares, v_avg / mean trust / assembly time with and without
    the constraint and their differences, the shadow counts) and the per-tick shadow table."""
    from . import trial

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
    if len(ticks):
        b = ticks["state"].eq("binding")
        row["binding_slower"] = int((b & (ticks["dv"] < -V_EPS)).sum())
        row["binding_faster"] = int((b & (ticks["dv"] > V_EPS)).sum())
        row["relaxed_changed"] = int((ticks["state"].eq("relaxed") & (ticks["dv"].abs() > V_EPS)).sum())
        row["max_abs_dv"] = float(ticks["dv"].abs().max())
    return row, ticks
