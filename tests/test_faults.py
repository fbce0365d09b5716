"""Faults injected into real closed-loop trials (``hrc.trial.loop.Faults``): each trial must finish or
stop safely, log the fault in ``result.events``, and keep the safety invariant (unsafe tick ->
zero joint velocity sent). ``python -m pytest -s tests/test_faults.py`` prints the table
(fault, what the controller did, finished, minimum human-robot distance).

The trials are real but short: one product (``N_p = 1``) by a quick assembler (4 s per console),
so a trial is about 12 s of simulated time. Losing the first frames once crashed the loop (the
MPC asked the RLS for a forecast before any measurement); ``test_lost_first_frames_do_not_crash``
keeps it fixed.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from hrc import baxter, human
from hrc.params import DEFAULT
from hrc.trial import loop as trial

P = dataclasses.replace(DEFAULT, task=dataclasses.replace(DEFAULT.task, N_p=1))
L_S = P.emotion.L_S
MAX_TIME = 60.0
SEED = 1
F = trial.Faults


def _participant():
    return dataclasses.replace(human.population(1, seed=0)[0], assembly_time=4.0)


def _forced_status(status: str):
    """An ``mpc_factory`` that makes every convex solve of the trust MPC report ``status`` (the
    solver's answer is kept: only its status word is forced), on either backend of ``hrc.nmpc.problems``."""

    def hook(condition, params):
        ctrl = trial.make_mpc(condition, params)
        conic = getattr(ctrl, "_conic", None)
        if conic is not None:                       # backend "direct": Clarabel's own API
            solve = conic.solve
            conic.solve = lambda: (status, solve()[1])
        else:                                       # backend "cvxpy"
            prob, solve = ctrl.problem, ctrl.problem.solve

            def forced(*a, **k):
                out = solve(*a, **k)
                prob._status = status
                return out

            prob.solve = forced
        return ctrl

    return hook


# name, condition, Faults, events that must be logged, must finish (else: must stop safely), hook
FAULTS = [
    ("none (baseline)", "C2", F(), set(), True, None),
    ("mocap dropout 10 %", "C2", F(dropout=0.1), set(), True, None),
    ("mocap dropout 50 %", "C2", F(dropout=0.5), {"tracking_lost", "safety_stop"}, False, None),
    ("mocap blackout 1 s (t = 3-4 s)", "C2", F(blackout=(3.0, 1.0)), {"tracking_lost", "safety_stop"}, True, None),
    ("mocap outliers 1 m (5 %)", "C2", F(outlier_rate=0.05, outlier_size=1.0), {"mocap_outlier"}, True, None),
    ("mocap NaN frames (5 %)", "C2", F(nan_rate=0.05), {"mocap_nan"}, True, None),
    ("trust T0 = 0.3 < T_min (C3)", "C3", F(T0=0.3), set(), True, None),
    ("MPC fails 30 % (C2)", "C2", F(mpc_fail_rate=0.3), {"mpc_fallback"}, True, None),
    ("MPC fails 30 % (C3)", "C3", F(mpc_fail_rate=0.3), {"mpc_fallback"}, True, None),
    ("MPC fails always (C2)", "C2", F(mpc_fail_rate=1.0), {"mpc_fallback", "timeout"}, False, None),
    ("MPC status optimal_inaccurate (C3)", "C3", F(), set(), True, _forced_status("optimal_inaccurate")),
    ("MPC status infeasible_inaccurate (C3)", "C3", F(), {"mpc_fallback", "timeout"}, False,
     _forced_status("infeasible_inaccurate")),
    ("qdot command x5 (beyond limits)", "C2", F(qdot_scale=5.0), {"qdot_clipped"}, True, None),
]


def unsafe_mask(lg: pd.DataFrame) -> np.ndarray:
    """Ticks where the controller's hand estimate is within L_S of the gripper, or the hand is lost."""
    ee = lg[["ee_x", "ee_y", "ee_z"]].to_numpy()
    est = lg[["hand_est_x", "hand_est_y", "hand_est_z"]].to_numpy()
    return ~lg["tracking"].to_numpy(bool) | (np.linalg.norm(ee - est, axis=1) <= L_S)


def what_it_did(res) -> str:
    """A one-line account of the controller's reaction, from the events and the measures."""
    counts = res.events["kind"].value_counts()
    m = res.measures
    parts = [f"{k} x{counts[k]}" for k in ("tracking_lost", "mocap_outlier", "mocap_nan", "mpc_fallback",
                                          "qdot_clipped", "safety_stop") if k in counts]
    parts.append(f"stopped {m['time_stopped_s']:.1f} s")
    if m["trust_slack_ticks"]:
        parts.append(f"trust slack active {m['trust_slack_ticks']} solves")
    parts.append(f"v_avg {m['v_avg']:.2f}")
    return ", ".join(parts)


def fault_table(runs: dict) -> pd.DataFrame:
    """The report table: fault, what the controller did, finished, minimum human-robot distance."""
    rows = []
    for name, res in runs.items():
        rows.append({"fault": name, "controller": what_it_did(res), "finished": res.measures["finished"],
                     "sim_time_s": round(float(res.log["t"].iloc[-1]), 2),
                     "min_distance_m": round(res.measures["min_distance_m"], 3)})
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name, cond, faults, _, _, hook in FAULTS:
        out[name] = trial.run_trial(_participant(), cond, seed=SEED, params=P, faults=faults, max_time=MAX_TIME,
                                    mpc_factory=hook)
    table = fault_table(out)
    with pd.option_context("display.width", 250, "display.max_colwidth", 120):
        print("\n" + table.to_string(index=False))
    return out


@pytest.mark.parametrize("name, cond, faults, kinds, must_finish, hook", FAULTS, ids=[f[0] for f in FAULTS])
def test_fault_is_survived_and_logged(runs, name, cond, faults, kinds, must_finish, hook):
    res = runs[name]
    lg, ev = res.log, res.events
    logged = set(ev["kind"])
    assert kinds <= logged, f"missing events {kinds - logged}"
    assert np.isfinite(lg.select_dtypes(include=[np.number]).to_numpy()).all()
    if must_finish:
        assert res.measures["finished"], f"did not finish: {what_it_did(res)}"
        assert "timeout" not in logged
    elif not res.measures["finished"]:
        # Not finishing is allowed only as a safe halt: the robot was held still (v = 0) until max_time.
        assert "timeout" in logged and res.measures["v_avg"] == 0.0
    # The safety invariant holds under every fault.
    assert (lg.loc[unsafe_mask(lg), "qdot_norm"] == 0.0).all()
    # Nothing beyond the URDF velocity limits is ever sent.
    assert lg["qdot_norm"].max() <= np.linalg.norm(baxter.limits()["velocity"]) + 1e-9


def test_blackout_stops_the_robot_for_the_whole_second(runs):
    lg = runs["mocap blackout 1 s (t = 3-4 s)"].log
    # Frames from t = 3.00 on are missing; after TRACKING_LOST_FRAMES more ticks the hand is unknown.
    dark = lg["t"].between(3.0 + trial.TRACKING_LOST_FRAMES * 0.01 + 1e-9, 3.995)
    assert dark.sum() >= 90
    assert (~lg.loc[dark, "tracking"]).all()
    assert (lg.loc[dark, "qdot_norm"] == 0.0).all()
    assert lg.loc[dark, "stop"].all()
    ev = runs["mocap blackout 1 s (t = 3-4 s)"].events
    lost = ev.loc[ev["kind"] == "tracking_lost", "t"]
    assert ((lost - (3.0 + trial.TRACKING_LOST_FRAMES * 0.01)).abs() < 0.011).any()


def test_outliers_never_reach_the_estimate(runs):
    lg = runs["mocap outliers 1 m (5 %)"].log
    err = np.linalg.norm(lg[["hand_est_x", "hand_est_y", "hand_est_z"]].to_numpy()
                         - lg[["hand_x", "hand_y", "hand_z"]].to_numpy(), axis=1)
    # A 1 m outlier accepted as the estimate would show up as a ~1 m error; rejected ones leave mm.
    assert err[lg["tracking"].to_numpy(bool)].max() < 0.1


def test_mocap_dropouts_are_counted(runs):
    # Isolated 10 % dropouts are bridged by the RLS velocity (no tracking loss needed); they are
    # counted in the measures. Expected fraction: 10 % injected + the 1 % natural occlusions.
    for name, frac in (("mocap dropout 10 %", 0.1), ("mocap dropout 50 %", 0.5)):
        res = runs[name]
        got = res.measures["mocap_dropped_frames"] / len(res.log)
        expect = frac + (1 - frac) * P.mocap.dropout
        assert got == pytest.approx(expect, abs=4 * np.sqrt(expect * (1 - expect) / len(res.log)) + 0.005)


def test_mpc_always_failing_keeps_the_robot_still(runs):
    res = runs["MPC fails always (C2)"]
    lg = res.log
    assert not res.measures["finished"]
    assert (lg["v"] == 0.0).all()
    assert lg["qdot_norm"].max() < 1e-9         # only the CLIK's nanometre pose correction remains
    ee = lg[["ee_x", "ee_y", "ee_z"]].to_numpy()
    assert np.linalg.norm(ee - ee[0], axis=1).max() < 1e-6
    assert res.measures["mpc_fallbacks"] == int(round(MAX_TIME / P.control.Ts_mpc))


def test_forced_statuses_reach_the_loop(runs):
    ok = runs["MPC status optimal_inaccurate (C3)"]
    # "optimal_inaccurate" is accepted by hrc.nmpc.problems (_OK): the plan is used and the status is logged per tick.
    assert (ok.log["mpc_status"] == "optimal_inaccurate").mean() > 0.99
    assert ok.log["v"].between(0.0, 1.0).all() and ok.measures["v_avg"] > 0.5
    bad = runs["MPC status infeasible_inaccurate (C3)"]
    ev = bad.events
    assert ev.loc[ev["kind"] == "mpc_fallback", "detail"].eq("infeasible_inaccurate").all()
    # Every solve rejected: the fallback plan decays to v = 0 and the robot stays still.
    assert bad.log["v"].iloc[-100:].eq(0.0).all()
    assert bad.log["qdot_norm"].iloc[-100:].max() < 1e-9


def test_velocity_beyond_limits_is_clipped(runs):
    res = runs["qdot command x5 (beyond limits)"]
    lg = res.log
    lo, hi = baxter.limits()["lower"], baxter.limits()["upper"]
    q = lg[[f"q_{j}" for j in baxter.JOINT_SUFFIXES]].to_numpy()
    assert ((q >= lo - 1e-6) & (q <= hi + 1e-6)).all()
    assert "qdot_clipped" in set(res.events["kind"])


def test_infeasible_trust_uses_the_slack(runs):
    res = runs["trust T0 = 0.3 < T_min (C3)"]
    # T(1) = a T0 + b P_R + c P_H (eq. 20) with T0 = 0.3 < T_min: the hard constraint is infeasible
    assert res.log["T"].iloc[0] < P.mpc.T_min
    assert res.measures["trust_slack_ticks"] > 0      # ... so the soft constraint's slack is active
    assert "trust_slack" in set(res.events["kind"])   # and the relaxation is logged


@pytest.mark.parametrize("faults", [F(blackout=(0.0, 0.5)), F(nan_rate=1.0)], ids=["blackout at start", "all NaN"])
def test_lost_first_frames_do_not_crash(faults):
    res = trial.run_trial(_participant(), "C2", seed=0, params=P, faults=faults, max_time=1.0)
    assert "tracking_lost" in set(res.events["kind"])
    lost = ~res.log["tracking"].to_numpy(bool)
    assert lost[0] and (res.log.loc[lost, "qdot_norm"] == 0.0).all()   # still while the hand is unknown


def test_default_trial_whose_first_frame_is_occluded_runs():
    p = human.population(3, seed=11)[2]
    res = trial.run_trial(p, "C4", seed=9, max_time=0.5)          # no Faults at all
    assert not res.log["tracking"].iloc[0]
    assert res.log["qdot_norm"].iloc[0] == 0.0
