"""Closed-loop trials: the loop finishes the task, keeps its invariants, and is deterministic."""
import numpy as np
import pandas as pd
import pytest

from hrc import human
from hrc.params import DEFAULT
from hrc.trial import loop as trial

REQUIRED = ["t", "S_R", "S_H", "v", "qdot_norm", "ee_x", "ee_y", "ee_z", "hand_x", "hand_y", "hand_z",
            "T", "P_R", "P_H", "I_S", "I_E", "emotion", "path"]


@pytest.fixture(scope="module")
def people():
    return human.population(4, seed=0)


@pytest.fixture(scope="module")
def c2(people):
    return trial.run_trial(people[0], "C2", seed=1)


@pytest.fixture(scope="module")
def c4(people):
    # Participant 3 with this seed once deadlocked: the hand hovered at I_S = L_S while the
    # worried face flickered, and both agents waited for each other. It must finish now.
    return trial.run_trial(people[3], "C4", seed=3930314130)


def test_c2_trial_completes_the_task(c2):
    m, lg = c2.measures, c2.log
    assert m["finished"]
    # Fig. 6: S_R ends at N_p, and the robot delivered r parts per product.
    assert lg["S_R"].iloc[-1] == pytest.approx(DEFAULT.task.N_p, abs=1e-9)
    assert lg["parts_delivered"].iloc[-1] == DEFAULT.task.r * DEFAULT.task.N_p
    assert (c2.events["kind"] == "place").sum() == DEFAULT.task.r * DEFAULT.task.N_p
    assert 0.0 < m["v_avg"] <= 1.0
    assert m["assembly_time_s"] >= m["robot_time_s"] - 1e-9  # the last assembly needs the last part


def test_log_columns_finite_and_progress_monotone(c2, c4):
    for res in (c2, c4):
        lg = res.log
        assert set(REQUIRED) <= set(lg.columns)
        num = lg.select_dtypes(include=[np.number])
        assert np.isfinite(num.to_numpy()).all()
        assert (np.diff(lg["S_R"]) >= -1e-12).all()  # eq. (13): v >= 0, S_R never decreases
        assert lg["v"].between(0.0, 1.0 + 1e-9).all()


def test_places_happen_at_multiples_of_one_over_r(c2):
    # S_R = k/r each time the robot has just put a part down (Fig. 6 / eq. 12).
    lg = c2.log
    placed = lg.index[lg["parts_delivered"].diff() > 0]
    got = lg.loc[placed, "S_R"].to_numpy()
    expect = np.arange(1, len(got) + 1) / DEFAULT.task.r
    np.testing.assert_allclose(got, expect, atol=1e-9)


def test_safety_stop_zeroes_the_command(c2, c4):
    # Recompute I_S independently from the logged gripper and the estimate the controller used.
    L_S = DEFAULT.emotion.L_S
    for res in (c2, c4):
        lg = res.log
        ee = lg[["ee_x", "ee_y", "ee_z"]].to_numpy()
        est = lg[["hand_est_x", "hand_est_y", "hand_est_z"]].to_numpy()
        close = (np.linalg.norm(ee - est, axis=1) <= L_S) | ~lg["tracking"].to_numpy(bool)
        assert close.any(), "the trial never brought the hand near the gripper: test is vacuous"
        assert (lg.loc[close, "qdot_norm"] == 0.0).all()


def test_c4_displays_faces_and_c2_does_not(c2, c4):
    assert c4.measures["finished"]
    assert set(c4.log["emotion"]) <= {"happy", "worried", "bored"}
    assert (c4.log["emotion"] == "worried").any()
    assert (c2.log["emotion"] == "").all()


def test_same_seed_same_log(people):
    a = trial.run_trial(people[2], "C3", seed=5, max_time=4.0)
    b = trial.run_trial(people[2], "C3", seed=5, max_time=4.0)
    pd.testing.assert_frame_equal(a.log, b.log)
    c = trial.run_trial(people[2], "C3", seed=6, max_time=4.0)
    assert not a.log[["hand_x"]].equals(c.log[["hand_x"]])


def test_timeout_is_reported(people):
    res = trial.run_trial(people[0], "C1", seed=0, max_time=2.0)
    assert not res.measures["finished"]
    assert "timeout" in set(res.events["kind"])


@pytest.mark.parametrize("kwargs, name", [
    ({"condition": "no-such-condition"}, "condition"),
    ({"seed": -1}, "seed"),
    ({"max_time": float("nan")}, "max_time"),
    ({"params": {"N": 3}}, "params"),
])
def test_bad_input(people, kwargs, name):
    args = {"participant": people[0], "condition": "C2", "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=name):
        trial.run_trial(**args)


def test_faults_validated():
    with pytest.raises(ValueError, match="dropout"):
        trial.Faults(dropout=1.5)


def test_low_trust_takes_the_safe_path_and_switches_only_at_path_ends(people):
    # A participant whose trust starts far below the table's threshold (Faults.T0): Algorithm 2's
    # choose_path_fwd(T_avg) must pick the safe path in C3, while C2 (no trust) keeps the efficient one.
    low = trial.Faults(T0=0.2)
    c3 = trial.run_trial(people[0], "C3", seed=4, faults=low, max_time=12.0).log
    c2 = trial.run_trial(people[0], "C2", seed=4, faults=low, max_time=12.0).log
    assert c3["T_avg"].iloc[0] < DEFAULT.paths.T_safe
    assert c3["path"].iloc[0] == "fwd_safe" and c2["path"].iloc[0] == "fwd_efficient"
    # the path only changes in a tick where the robot has just finished a pick or a place
    changed = c3.index[c3["path"].ne(c3["path"].shift()) & (c3.index > 0)]
    assert len(changed) >= 1
    assert c3.loc[changed - 1, "robot_phase"].isin(["pick", "place"]).all()


def _hand_log(stop0: bool = False) -> pd.DataFrame:
    """Six ticks (10 ms each) whose measures are worked out by hand below."""
    return pd.DataFrame({
        "t": [0.0, 0.01, 0.02, 0.03, 0.04, 0.05],
        "robot_phase": ["move", "move", "pick", "move", "move", "done"],
        "v": [0.2, 0.4, 0.0, 0.6, 0.8, 0.0],
        "qdot_norm": [1.0, 0.0, 0.0, 1.0, 0.0, 0.0],
        "human_phase": ["reach", "wait", "wait", "assemble", "assemble", "done"],
        "S_R": [0.3, 0.0, 0.5, 0.5, 1.0, 1.0],
        "S_H": [0.0, 0.4, 0.5, 0.5, 1.0, 1.0],
        "stop": [stop0, True, True, False, True, False],
        "expression": ["happy", "worried", "worried", "bored", "worried", "happy"],
        "distance": [0.5, 0.1, 0.12, 0.3, 0.05, 0.4],
        "T": [0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
    })


def test_trial_measures_by_hand():
    """`_measures` on a six-tick log: every number counted by hand (ticks of 10 ms)."""
    from types import SimpleNamespace

    ev = pd.DataFrame({"t": [0.01, 0.04], "kind": ["safety_stop"] * 2, "detail": ["", ""]})
    wheel = SimpleNamespace(changes=[(0.0, 0.7), (0.02, 0.6), (0.04, 0.5)])
    m = trial._measures(_hand_log(), ev, DEFAULT, "C1", wheel, human_done_t=0.04, robot_done_t=0.05,
                        finished=True, solve_times=[0.001, 0.003, 0.002], fallbacks=1, slack_ticks=2, dropped=5)
    assert m["v_avg"] == pytest.approx((0.2 + 0.4 + 0.6 + 0.8) / 4)      # moving ticks only (not the pick)
    assert m["assembly_time_s"] == 0.04 and m["robot_time_s"] == 0.05
    assert m["wheel_changes"] == 3
    assert m["wait_human_s"] == pytest.approx(0.02)                       # two "wait" ticks
    assert m["wait_robot_s"] == pytest.approx(0.02)                       # moving but still: ticks 1 and 4
    assert m["rms_sync"] == pytest.approx(np.sqrt((0.3 ** 2 + 0.4 ** 2) / 6))  # 0.204
    assert m["safety_stops"] == 2                                         # onsets at ticks 1 and 4
    assert m["time_stopped_s"] == pytest.approx(0.03)
    assert m["time_worried_s"] == pytest.approx(0.03) and m["time_bored_s"] == pytest.approx(0.01)
    assert m["min_distance_m"] == 0.05 and m["mean_trust"] == pytest.approx(0.75)
    assert m["mpc_solve_ms_median"] == pytest.approx(2.0)
    assert (m["mpc_fallbacks"], m["trust_slack_ticks"], m["mocap_dropped_frames"], m["n_events"]) == (1, 2, 5, 2)
    # a trial that starts stopped counts that stop too (onsets at ticks 0 and 4), and no MPC reports 0 ms
    m0 = trial._measures(_hand_log(stop0=True), ev, DEFAULT, "C2", None, 0.04, 0.05, True, [], 0, 0, 0)
    assert m0["safety_stops"] == 2 and m0["time_stopped_s"] == pytest.approx(0.04)
    assert m0["wheel_changes"] == 0 and m0["mpc_solve_ms_median"] == 0.0


# --------------------------------------------------------------------------- one model of the future
@pytest.fixture(scope="module")
def c3(people):
    return trial.run_trial(people[1], "C3", seed=11)


def _mpc_ticks(log, n=100):
    """(row before, row of) 100 MPC ticks (every 10th row) of a trial log."""
    ks = np.arange(10, len(log), 10)
    return [(log.iloc[k - 1], log.iloc[k]) for k in ks[np.linspace(0, len(ks) - 1, n).astype(int)]]


def _trust_state(before):
    from hrc import trust

    st = trust.TrustState(DEFAULT)
    st.T, st.P_R, st.P_H = float(before["T"]), float(before["P_R"]), float(before["P_H"])
    return st


def test_simulator_step_is_the_mpc_model_on_the_trial_log(c3):
    """On 100 MPC ticks of a C3 trial, one step of the MPC's model of eqs. (20)-(22)
    (nmpc.trust_rollout, P_R held where g = 0) from the logged state and the logged v(k), v_h(k)
    gives the trust and performances the trial's simulator logged, to 1e-9."""
    from hrc.nmpc import problems as nmpc

    N = DEFAULT.mpc.N
    n_held = 0
    for before, now in _mpc_ticks(c3.log):
        held = before["robot_phase"] != "move"              # the phase when the tick was decided
        n_held += held
        g = np.full(N, 0.01)
        g[0] = 0.0 if held else 0.01
        roll = nmpc.trust_rollout(np.full(N, now["v"]), now["S_R"], now["S_H"], np.full(N, now["S_H"]),
                                  np.full(N, now["v_h"]), before["T"], before["P_R"], before["P_H"],
                                  DEFAULT.trust.a, DEFAULT.trust.b, DEFAULT.trust.c, g)
        assert roll["T"][1] == pytest.approx(now["T"], abs=1e-9)
        assert roll["P_R"][1] == pytest.approx(now["P_R"], abs=1e-9)
        assert roll["P_H"][1] == pytest.approx(now["P_H"], abs=1e-9)
    assert 3 <= n_held <= 97                                 # both branches are exercised


@pytest.mark.parametrize("backend", ["direct", "cvxpy"])
def test_mpc_prediction_is_one_simulator_step(c3, backend):
    """The MPC's predicted T(1), P_R(1), P_H(1) equal TrustState.update on the same inputs (the
    plan's v(0), the measured v_h(0)), on states taken from a C3 trial, with and without a pause."""
    from hrc.nmpc import problems as nmpc

    N, mpc = DEFAULT.mpc.N, nmpc.TrustMPC(DEFAULT, backend=backend)
    for i, (before, now) in enumerate(_mpc_ticks(c3.log, 20)):
        g = nmpc.gain_vector(0.5, 0.3, DEFAULT, pause_left=0.5 if i % 2 else 0.0, N=N)
        S_H = now["S_H"] + 0.01 * np.arange(1, N + 1)
        vh = np.r_[now["v_h"], np.full(N - 1, 0.2)]
        res = mpc.solve(now["S_R"], now["S_H"], S_H, vh, before["T"], before["P_R"], before["P_H"],
                        DEFAULT.trust.a, DEFAULT.trust.b, DEFAULT.trust.c, g)
        st = _trust_state(before)
        st.update(now["S_R"], now["S_H"], res.v, now["v_h"], hold_P_R=bool(g[0] == 0))
        for key, val in (("T", st.T), ("P_R", st.P_R), ("P_H", st.P_H)):
            assert res.predicted[key][1] == pytest.approx(val, abs=1e-9), key


def test_eq21_velocity_tracks_the_true_hand_velocity():
    """v_h(k) entering eq. (21) against the true along-line hand velocity (central differences
    of the logged true positions) at the MPC ticks during reaches: correlation >= 0.9."""
    ws, bn = np.array(DEFAULT.cell.human_ws), np.array(DEFAULT.cell.human_bin)
    for p in human.population(5, seed=0):                    # participants 0-4 of the default study
        log = trial.run_trial(p, "C3", seed=11).log
        P = log[["hand_x", "hand_y", "hand_z"]].to_numpy()
        V = np.gradient(P, DEFAULT.control.Ts_clik, axis=0)
        line = np.where((log["c_h"] % 2 == 0).to_numpy()[:, None], bn - ws, ws - bn)
        v_true = np.sum(V * line / np.linalg.norm(line, axis=1)[:, None], axis=1)
        at = (np.arange(len(log)) % 10 == 0) & log["human_phase"].isin(["reach_out", "reach_back"]).to_numpy()
        assert at.sum() > 20
        assert np.corrcoef(log["v_h"].to_numpy()[at], v_true[at])[0, 1] >= 0.9, p.index


class _WheelPlayer:
    """A hand that stays at the worker's spot and turns the wheel by a schedule: v = 0.4, then 0.8 from t = 1 s."""

    c_h, phase, done, products_done = 0, "wait", False, 0

    def __init__(self):
        self.t = 0.0
        self.line = (np.array(DEFAULT.cell.human_ws), np.array(DEFAULT.cell.human_bin))

    def step(self, dt, ctx):
        self.t += dt
        return np.array(DEFAULT.cell.human_ws, dtype=float)

    def wheel_speed(self):
        return 0.4 if self.t < 1.0 - 1e-9 else 0.8


def test_c1_wheel_from_the_hand_model_sets_v():
    """The play hook: a hand model with wheel_speed() sets C1's v (decided every Ts_mpc), and every
    change is counted; the synthetic SpeedWheel is not consulted."""
    res = trial.run_trial(human.mean_participant(), "C1", seed=0, max_time=2.0, human_model=_WheelPlayer())
    lg = res.log
    # v is decided at t = 0, 0.1, ..., and held in between: the turn at t = 1 s shows from the tick at 1.0 s
    assert set(np.round(lg.loc[lg["t"] < 1.0 - 1e-9, "v"], 12)) == {0.4}
    assert set(np.round(lg.loc[lg["t"] >= 1.0 - 1e-9, "v"], 12)) == {0.8}
    assert res.measures["wheel_changes"] == 1    # the turn to 0.8 (the first setting, 0.4, is not a change)


def test_c1_wheel_speed_out_of_range_is_refused():
    class Bad(_WheelPlayer):
        def wheel_speed(self):
            return 1.5

    with pytest.raises(ValueError, match=r"wheel_speed\(\) = 1.5 is invalid: must lie in \[0.0, 1.0\]"):
        trial.run_trial(human.mean_participant(), "C1", seed=0, max_time=0.5, human_model=Bad())


# --------------------------------------------------------------------------- the split-out blocks
class _StubCell:
    """Records the gripper's attach / release calls (the sequencer's only use of the cell)."""

    def __init__(self):
        self.calls = []

    def attach(self, name):
        self.calls.append(("attach", name))

    def release(self, name):
        self.calls.append(("release", name))


class _StubClik:
    """A CLIK that reaches the end of every path on its ``M``-th tick, moving at ``v`` m per tick."""

    def __init__(self, M):
        self.M, self.started, self.n = M, [], 0

    def start(self, path, q):
        self.started.append(path)
        self.n = 0

    def tick(self, q, v):
        self.n += 1
        return np.full(7, v), 0.01 * self.n, self.n >= self.M


def _sequencer(trust_paths, M=5):
    from hrc.trial import events, sequencer

    ev = events.Events()
    seq = sequencer.Sequencer(_StubCell(), DEFAULT, trust_paths, ev)
    seq.clik = _StubClik(M)
    return seq, ev


def test_sequencer_runs_algorithm_2_by_hand():
    # Algorithm 2 with r = 2, N_p = 3: 2 r N_p = 12 paths, forward (to the robot bin) and backward
    # alternating; a pick of t_pick = 0.8 s (80 ticks) after each forward path, a place of
    # t_place = 0.8 s after each backward one. A path of M = 5 ticks: 12 (5 + 80) = 1020 ticks.
    seq, ev = _sequencer(trust_paths=False)
    seq.start_path(1.0, None)
    keys, k = [seq.key], 0
    while seq.phase != "done":
        qdot = seq.tick(None, 0.5, False, 1.0, k * 0.01)
        moving_tick = seq.phase == "move" and seq.clik.n not in (0, seq.clik.M)
        assert np.all(qdot == (0.5 if moving_tick else 0.0)), k
        if seq.phase == "move" and seq.clik.n == 0:
            keys.append(seq.key)
        k += 1
        assert k <= 2000
    assert k == 12 * (5 + 80)
    assert seq.c_r == 12 and seq.parts_delivered == 6
    assert keys == ["fwd_efficient", "bwd_efficient"] * 6
    # the robot's parts (all but the face plate) in turn, numbered per kind
    names = [f"{('i_drive', 'switch_row')[i % 2]}_{i // 2}" for i in range(6)]
    assert list(ev.frame()["kind"]) == ["pick", "place"] * 6 + ["robot_done"]
    assert list(ev.frame()["detail"])[:-1] == [n for n in names for _ in (0, 1)]
    assert seq.cell.calls == [(a, n) for n in names for a in ("attach", "release")]
    assert np.all(seq.tick(None, 0.5, False, 1.0, 99.0) == 0.0)          # done: stays still


def test_sequencer_trust_paths_and_stop():
    # params.paths.rows: T_avg < 0.55 (the default T_min) -> the safe paths; chosen only when a path starts.
    seq, _ = _sequencer(trust_paths=True)
    seq.start_path(0.3, None)
    assert seq.key == "fwd_safe"
    for _ in range(5 + 80):                       # the forward path, then the pick; trust is high now
        seq.tick(None, 1.0, False, 0.9, 0.0)
    assert (seq.c_r, seq.phase, seq.key) == (1, "move", "bwd_efficient")
    n = seq.clik.n
    assert np.all(seq.tick(None, 1.0, True, 0.9, 0.0) == 0.0)    # safety stop: zero command ...
    assert seq.clik.n == n + 1 and seq.phase == "move"          # ... while CLIK is ticked at v = 0
    # S_R of eq. (12): c_r = 1 of 2 r = 4 paths per product, plus s / length of the current path
    length = seq.path.length
    assert seq.S_R == pytest.approx((1 + min(seq.s, length) / length) / 4)


class _ExactMocap:
    """hrc.human.Mocap without noise or occlusion; no frame (None) gives no frame, as an occluded marker."""

    def measure(self, p):
        return None if p is None else np.array(p, float)


def test_hand_tracker_plausibility_rule_by_hand():
    from hrc.trial import events, tracking

    ev = events.Events()
    tr = tracking.HandTracker(DEFAULT, np.random.default_rng(0), trial.Faults(blackout=(0.0, 0.02)), ev)
    tr.mocap = _ExactMocap()
    p = np.array([0.5, 0.2, 0.1])
    # no frame yet: the first lost frame already reports tracking lost (age starts at 3)
    assert tr.tick(0.0, p) is None and tr.tick(0.01, p) is None
    assert list(ev.frame()["kind"]) == ["tracking_lost"] and tr.dropped == 2
    assert np.array_equal(tr.tick(0.02, p), p)                     # blackout over
    # a jump is plausible up to 3 m/s * (age + 1) * 10 ms + 5 cm = 8 cm after a valid frame
    assert tr.tick(0.03, p + [0.09, 0, 0]) is not None and ev.frame()["kind"].iloc[-1] == "mocap_outlier"
    assert np.array_equal(tr.last, p)                              # rejected: the last valid frame stays
    assert tr.age == 1
    ok = p + [0.0, 0.10, 0]                                        # 10 cm < 3 * 2 * 0.01 + 0.05 = 11 cm
    tr.tick(0.04, ok)
    assert np.array_equal(tr.last, ok) and tr.age == 0
    tr.tick(0.05, np.full(3, np.nan))
    assert ev.frame()["kind"].iloc[-1] == "mocap_nan" and tr.dropped == 4
    for t in (0.06, 0.07, 0.08):                                  # 4 lost frames in a row: unknown
        tr.tick(t, None)
    assert tr.lost and tr.estimate() is None and tr.velocity_along(np.array([1.0, 0, 0])) == 0.0
    assert list(ev.frame()["kind"]).count("tracking_lost") == 2


def test_speed_source_of_each_condition(people):
    from hrc import conditions
    from hrc.trial import sequencer, speed, tracking

    kinds = {}
    for name in trial.CONDITIONS:
        loop = trial.TrialLoop(people[0], conditions.get(name), 0, DEFAULT)
        kinds[name] = type(loop.speed)
        assert isinstance(loop.robot, sequencer.Sequencer) and isinstance(loop.tracker, tracking.HandTracker)
    # Section V-A: the wheel in C1, eq. (15) in C2, eq. (23) in C3 and C4
    assert kinds == {"C1": speed.WheelSpeed, "C2": speed.PHRISpeed, "C3": speed.TrustSpeed, "C4": speed.TrustSpeed}
    assert trial.make_mpc is speed.make_mpc and trial.SPEED_SOURCES is speed.SPEED_SOURCES
    assert trial.TRACKING_LOST_FRAMES == tracking.TRACKING_LOST_FRAMES == 3


# --------------------------------------------------------------------------- eq. (23): binding or relaxed
def _two_step(T_min, backend, **state):
    """eq. (23) with N = 2 and a constant reference pace v_ref = 0.2 (so the SCP tangent is exact)."""
    import dataclasses

    from hrc.nmpc import problems as nmpc

    p = dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, N=2, T_min=T_min))
    mpc = nmpc.TrustMPC(p, v_ref=lambda S: np.full(np.shape(S), 0.2), v_ref_slope=lambda S: np.zeros(np.shape(S)),
                        backend=backend)
    st = dict(S_R0=0.30, S_H0=0.50, S_H=[0.55, 0.60], vh=[0.2, 0.2], T0=0.8, P_R0=1.0, P_H0=1.0,
              a=0.8, b=0.1, c=0.1, g=[0.0125, 0.0125])
    st.update(state)
    return mpc.solve(**st)


@pytest.mark.parametrize("backend", ["direct", "cvxpy"])
def test_trust_constraint_binding_worked_by_hand(backend):
    """A state whose constraint is active by construction, N = 2. T(1) = 0.8 0.8 + 0.1 + 0.1 = 0.84
    is fixed. The robot lags by 0.2 (gap -0.2) and the worker moves at the reference pace 0.2, so
    P_H(1) = 1 and P_R(1) = 1 - 0.5 0.2 - 0.5 |v(0) - 0.2|: T(2) = 0.8 0.84 + 0.1 P_R(1) + 0.1
    = 0.862 - 0.05 |v(0) - 0.2|. Without the constraint the lag makes v(0) = 1 (T(2) = 0.822);
    T_min = 0.83 allows |v(0) - 0.2| <= 0.64, so the optimum is v(0) = 0.84 with T(2) = T_min
    exactly and no slack: binding. T_min = 0 leaves v(0) = 1: inactive."""
    from hrc.trial import speed

    free = _two_step(0.0, backend)
    assert free.v == pytest.approx(1.0, abs=1e-6)
    assert free.predicted["T"][2] == pytest.approx(0.822, abs=1e-9)
    assert speed.constraint_state(free, 0.0) == "inactive"
    res = _two_step(0.83, backend)
    assert res.v == pytest.approx(0.84, abs=1e-6) and res.plan[1] == pytest.approx(1.0, abs=1e-6)
    assert res.slack == 0.0
    assert res.predicted["T_model"][2] == pytest.approx(0.83, abs=1e-9)
    assert res.predicted["T"][2] == pytest.approx(0.83, abs=1e-6)
    assert speed.constraint_state(res, 0.83) == "binding"
    assert speed.constraint_state(res, 0.83 - 1e-4) == "inactive"       # 1e-4 away: not tight


@pytest.mark.parametrize("backend", ["direct", "cvxpy"])
def test_trust_constraint_relaxed_when_infeasible_without_slack(backend):
    """T(0) = 0.2, P(0) = 0.3: T(1) = 0.16 + 0.03 + 0.03 = 0.22 is fixed below T_min = 0.55, so no
    plan meets the hard constraint; the soft one gives way by sigma = 0.55 - 0.22 = 0.33 (T(2) =
    0.176 + 0.1 P_R(1) + 0.1 >= 0.22 for any v(0)): relaxed."""
    from hrc.trial import speed

    res = _two_step(0.55, backend, T0=0.2, P_R0=0.3, P_H0=0.3)
    assert not res.fallback
    assert res.slack == pytest.approx(0.33, abs=1e-6)
    assert speed.constraint_state(res, 0.55) == "relaxed"


def test_binding_and_relaxed_shares_in_the_measures(c2, c3):
    """C2 has no trust constraint: both shares 0.0. In C3 the relaxed share counts the solves the
    trial's trust_slack_ticks counted (one solve every 10th tick)."""
    assert c2.measures["trust_binding_share"] == 0.0 and c2.measures["trust_relaxed_share"] == 0.0
    m, n = c3.measures, len(range(0, len(c3.log), 10))
    assert 0.0 <= m["trust_binding_share"] <= 1.0
    assert m["trust_relaxed_share"] * n == pytest.approx(m["trust_slack_ticks"], abs=1e-9)


def test_horizon_error_worked_by_hand():
    """Three solves, N = 2, gain 0.01 per step (one step = 0.01). Tick 0 plans (1, 1) but the loop
    applied v = 1 then 0.5, and the simulator moved 0.0100 then 0.0045: at tick 1 S_R = 0.1100
    (model 0.1 + 0.01 = 0.11, error 0), at tick 2 S_R = 0.1145 (model 0.11 + 0.005 = 0.115, error
    0.0005 = 0.05 step; the plan of tick 0 said 0.12: 0.0055 = 0.55 step)."""
    from hrc.study import constraint_effect as ce

    g = np.array([0.01, 0.01])
    ticks = pd.DataFrame({"S_R0": [0.1, 0.11, 0.1145], "v": [1.0, 0.5, 0.5],
                          "g": [g, g, g], "plan": [np.array([1.0, 1.0]), np.array([0.5, 0.5]), np.array([0.5, 0.5])]})
    err = ce.horizon_error(ticks, steps=(1, 2))
    assert err.loc[1, "n"] == 2 and err.loc[2, "n"] == 1
    assert err.loc[1, "model_max"] == pytest.approx(0.05, abs=1e-9)        # tick 1: 0.11 + 0.005 vs 0.1145
    assert err.loc[1, "model_median"] == pytest.approx(0.025, abs=1e-9)    # errors 0 and 0.05
    assert err.loc[2, "model_max"] == pytest.approx(0.05, abs=1e-9)        # 0.1 + 0.01 + 0.005 vs 0.1145
    assert err.loc[2, "planned_max"] == pytest.approx(0.55, abs=1e-9)      # 0.1 + 0.02 vs 0.1145
    with pytest.raises(ValueError, match="ticks"):
        ce.horizon_error(pd.DataFrame({"v": [1.0]}))


def test_row_trial_sets_up_the_rows_trial():
    """From a study row: the participant, the row's coefficients, T_min and seed, and the practice
    before it (n_training products, then order - 1 trials of N_p)."""
    from hrc.study import constraint_effect as ce

    row = {"participant": 2, "condition": "C4", "order": 3, "trial_seed": 17, "a_hat": 0.7, "b_hat": 0.1,
           "c_hat": 0.15, "T_min": 0.6}
    t = ce.row_trial(row)
    assert t["participant"] == human.population(20, 0)[2]
    assert (t["index"], t["condition"], t["seed"], t["trust_coeffs"]) == (2, "C4", 17, (0.7, 0.1, 0.15))
    assert t["params"].mpc.T_min == 0.6
    assert t["products_before"] == DEFAULT.task.n_training + 2 * DEFAULT.task.N_p
    with pytest.raises(ValueError, match="trial_seed"):
        ce.row_trial({k: v for k, v in row.items() if k != "trial_seed"})


def test_sequencer_gains_zero_during_the_last_place():
    """The last place (c_r = 2 r N_p = 12, phase place) has no path after it: every gain of eq. (13)
    over the horizon is 0. During the place before it (c_r = 10) the last forward path and its pick
    are still ahead, so some gain is positive."""
    seq, _ = _sequencer(trust_paths=False)
    seq.start_path(1.0, None)
    seen = {}
    for k in range(2000):
        seq.tick(None, 1.0, False, 1.0, k * 0.01)
        if seq.phase == "place" and seq.c_r not in seen:
            seen[seq.c_r] = seq.gains(15, 1.0)
        if seq.phase == "done":
            break
    assert np.all(seen[12] == 0.0)
    assert np.max(seen[10]) > 0.0
