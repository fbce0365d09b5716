"""The safety invariant of Section IV-D, property-based, on real closed-loop trials.

Whatever the hand does, the participant, the condition (C2-C4) or the motion-capture quality:

1. in every tick where the controller's hand estimate is within ``L_S`` of the gripper
   (I_S <= L_S, recomputed here from the logged ``ee_*`` and ``hand_est_*``) or the hand is not
   tracked, the joint velocity sent to the cell (``qdot_norm``) is exactly zero;
2. the robot resumes (``qdot_norm > 0`` after a stopped tick) only in a tick with I_S > L_S;
3. the ``stop`` flag is exactly "unsafe" (the stop is memoryless, no latch, no missed tick);
4. physically, the gripper coasts at most one tick of full-speed motion after a stop begins;
5. no numeric value of the log is NaN or infinite.

The hand is scripted (``human_model`` of ``hrc.trial.loop.run_trial``): piecewise-linear through
random via points placed on or near the robot's efficient forward path, with random timing and
dwells, speed capped at a fast human reach (2 m/s). Trials are short (``MAX_TIME``) so that the
default run has >= 1,000 cases; ``pytest -m slow`` runs a longer, larger sample.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hrc import human, paths
from hrc.params import DEFAULT
from hrc.trial import loop as trial

L_S = DEFAULT.emotion.L_S
TS = DEFAULT.control.Ts_clik
MAX_TIME = 1.0          # s per default case (100 ticks): the robot covers up to 0.3 m of its path
N_DEFAULT = 1100        # generated cases in the default (CI) run
N_SLOW = 3300           # generated cases behind @pytest.mark.slow
MAX_TIME_SLOW = 3.0
V_HAND_MAX = 2.0        # m/s, a fast reach
PATH = paths.library(DEFAULT)["fwd_efficient"]


class ScriptedHand:
    """A hand that follows a piecewise-linear trajectory ``points`` at ``times`` (hrc.human.Human's interface)."""

    def __init__(self, times, points, c_h: int = 1, params=DEFAULT):
        self.times = np.asarray(times, float)
        self.points = np.asarray(points, float)
        self.t = 0.0
        self.c_h = int(c_h)
        self.phase = "scripted"
        self.done = False
        self.products_done = 0
        ws, bn = np.array(params.cell.human_ws, float), np.array(params.cell.human_bin, float)
        self.line = (ws, bn) if self.c_h % 2 == 0 else (bn, ws)

    def position(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.times, self.points[:, i]) for i in range(3)])

    def step(self, dt, ctx):
        self.t += dt
        return self.position(self.t)


def _unit(v):
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-6 else np.array([1.0, 0.0, 0.0])


unit_vec = st.tuples(*[st.floats(-1.0, 1.0)] * 3).map(_unit)
offset = st.tuples(*[st.floats(-0.12, 0.12)] * 3).map(np.array)


@st.composite
def hand_trajectories(draw, max_time=MAX_TIME):
    """Start 0.2-0.45 m from the gripper, 1-3 via points within 12 cm (per axis) of the path's
    first 35 %, optional dwells, then away from the path. Timing random, speed <= V_HAND_MAX."""
    x0 = PATH.position(0.0)
    pts = [x0 + draw(unit_vec) * draw(st.floats(0.2, 0.45))]
    n_via = draw(st.integers(1, 3))
    for _ in range(n_via):
        s = draw(st.floats(0.0, 0.35)) * PATH.length
        p = PATH.position(s) + draw(offset)
        pts.append(p)
        if draw(st.booleans()):
            pts.append(p + draw(st.tuples(*[st.floats(-0.01, 0.01)] * 3).map(np.array)))   # dwell
    pts.append(PATH.position(draw(st.floats(0.0, 1.0)) * PATH.length) + draw(unit_vec) * draw(st.floats(0.3, 0.5)))
    times = [draw(st.floats(0.0, 0.3 * max_time))]
    for a, b in zip(pts, pts[1:]):
        d = float(np.linalg.norm(b - a))
        dt = draw(st.floats(0.02, 0.4 * max_time))
        times.append(times[-1] + max(dt, d / V_HAND_MAX))
    times = [0.0] + times
    pts = [pts[0]] + pts
    return np.array(times), np.array(pts)


@st.composite
def cases(draw, max_time=MAX_TIME):
    times, pts = draw(hand_trajectories(max_time))
    return {
        "condition": draw(st.sampled_from(["C2", "C3", "C4"])),
        "participant": human.sample_participant(np.random.default_rng(draw(st.integers(0, 2**16))),
                                                draw(st.integers(0, 99))),
        "seed": draw(st.integers(0, 2**16)),
        "c_h": draw(st.integers(0, 1)),
        "faults": trial.Faults(dropout=draw(st.sampled_from([0.0, 0.0, 0.0, 0.1, 0.3])),
                               nan_rate=draw(st.sampled_from([0.0, 0.0, 0.05]))),
        "times": times, "points": pts,
    }


def check_invariant(res) -> dict:
    """Assert the invariant on one trial's log; return what happened (for non-vacuity counts)."""
    lg = res.log
    num = lg.select_dtypes(include=[np.number, "bool"]).to_numpy(float)
    assert np.isfinite(num).all(), "NaN or inf in the log"

    ee = lg[["ee_x", "ee_y", "ee_z"]].to_numpy()
    est = lg[["hand_est_x", "hand_est_y", "hand_est_z"]].to_numpy()
    tracking = lg["tracking"].to_numpy(bool)
    I_S = np.sqrt(((ee - est) ** 2).sum(axis=1))           # recomputed, not the logged column
    unsafe = ~tracking | (I_S <= L_S)
    qn = lg["qdot_norm"].to_numpy()
    moving = qn > 0.0

    # 1. unsafe tick -> zero command, exactly.
    bad = np.flatnonzero(unsafe & moving)
    assert bad.size == 0, f"command {qn[bad[0]]:.3g} sent at t = {lg['t'].iloc[bad[0]]:.2f} with I_S = {I_S[bad[0]]:.4f}"
    # 2. no latch: on the first safe tick after a stop, a robot stopped mid-path with v > 0 moves.
    #    (A stop that ends on the tick a new path begins is not judged: its first tick is still.)
    phase, v = lg["robot_phase"].to_numpy(), lg["v"].to_numpy()
    resume = np.flatnonzero(unsafe[:-1] & ~unsafe[1:]) + 1
    due = resume[(phase[resume] == "move") & (phase[resume - 1] == "move") & (v[resume] > 0)]
    assert moving[due].all(), f"still at t = {lg['t'].iloc[due[~moving[due]][0]]:.2f} with the hand safe again"
    resume = due
    # 3. the stop flag is the unsafe set (ticks within 1e-12 m of the threshold not judged).
    crisp = ~tracking | (np.abs(I_S - L_S) > 1e-12)
    active = lg["robot_phase"].to_numpy() != "done"
    np.testing.assert_array_equal(lg["stop"].to_numpy(bool)[crisp & active], unsafe[crisp & active])
    np.testing.assert_allclose(lg["I_S"].to_numpy()[tracking], I_S[tracking], atol=1e-12)
    # 4. the gripper brakes: coasting after each stop onset <= one tick at full speed.
    step = np.r_[np.linalg.norm(np.diff(ee, axis=0), axis=1), 0.0]   # motion during tick k
    onsets = np.flatnonzero(unsafe & np.r_[True, ~unsafe[:-1]])
    for k in onsets:
        end = k
        while end < len(unsafe) and unsafe[end]:
            end += 1
        coast = step[k:end].sum()        # gripper displacement over the stopped ticks k .. end-1
        assert coast <= DEFAULT.control.v_phys * TS + 1e-9, f"coasted {coast * 1e3:.2f} mm after t = {lg['t'].iloc[k]:.2f}"
    return {"stopped": bool(unsafe.any()), "near": bool((tracking & (I_S <= L_S)).any()),
            "resumed": bool(resume.size), "moved": bool(moving.any())}


def run_case(case, max_time=MAX_TIME):
    hand = ScriptedHand(case["times"], case["points"], c_h=case["c_h"])
    return trial.run_trial(case["participant"], case["condition"], case["seed"], DEFAULT,
                           faults=case["faults"], max_time=max_time, human_model=hand)


def _property(n: int, max_time: float):
    seen = []

    @settings(max_examples=n, deadline=None, derandomize=True, database=None, print_blob=True,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(cases(max_time))
    def prop(case):
        seen.append(check_invariant(run_case(case, max_time)))     # any exception fails the property

    prop()
    return seen


def _report(seen):
    n = len(seen)
    counts = {k: sum(s[k] for s in seen) for k in ("near", "stopped", "resumed", "moved")}
    print(f"\nsafety property: {n} generated trials; hand within L_S in {counts['near']}, "
          f"stopped in {counts['stopped']}, resumed in {counts['resumed']}, moved in {counts['moved']}")
    # Not vacuous: most cases really bring the hand inside L_S, and the robot really moves and resumes.
    assert counts["near"] >= 0.5 * n and counts["resumed"] >= 0.3 * n and counts["moved"] >= 0.9 * n
    return counts


def test_scripted_hand_enters_and_robot_stops_then_resumes():
    # One hand-made case: the hand sits on the path 6 cm ahead of the start, then leaves.
    x0, x1 = PATH.position(0.0), PATH.position(0.06)
    case = {"condition": "C2", "participant": human.population(1, seed=0)[0], "seed": 3, "c_h": 1,
            "faults": trial.Faults(), "times": [0.0, 0.2, 0.4, 0.9, 1.1],
            "points": [x0 + [0.3, 0, 0], x0 + [0.3, 0, 0], x1, x1, x1 + [0.4, 0, 0]]}
    res = run_case(case, max_time=1.5)
    out = check_invariant(res)
    assert out["near"] and out["resumed"]
    assert "safety_stop" in set(res.events["kind"])
    lg = res.log
    # While the hand sits at x1 (0.4 s < t < 0.9 s) the gripper is within L_S of it: stopped.
    held = lg["t"].between(0.45, 0.85)
    assert (lg.loc[held, "qdot_norm"] == 0.0).all()


def test_safety_invariant_property():
    seen = _property(N_DEFAULT, MAX_TIME)
    assert len(seen) >= N_DEFAULT
    _report(seen)


@pytest.mark.slow
def test_safety_invariant_property_long():
    seen = _property(N_SLOW, MAX_TIME_SLOW)
    assert len(seen) >= N_SLOW
    _report(seen)
