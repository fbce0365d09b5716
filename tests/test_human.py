"""Synthetic workers: traits, the hand's task cycle, reactions, mocap and the C1 speed wheel."""
import dataclasses

import numpy as np
import pytest

from hrc.human import (
    Human,
    HumanContext,
    Mocap,
    SpeedWheel,
    experts,
    mean_participant,
    min_jerk,
    pilot_hand_samples,
    population,
    sample_participant,
)
from hrc.params import DEFAULT, MocapParams
from hrc.progress import human_progress

DT = 0.01
WS = np.array(DEFAULT.cell.shared_ws)


def _run(human, parts=10 ** 9, ee=WS, emotion="happy", t_max=200.0):
    ctx = HumanContext(0.0, parts, ee, emotion)
    out = []
    while not human.done and human.t < t_max:
        p = human.step(DT, ctx)
        p0, pf = human.line
        out.append((human.t, p, human.phase, human.c_h, human_progress(p, p0, pf, human.c_h, DEFAULT.task.h)))
    return out


def test_population_deterministic_and_prefix_stable():
    a, b = population(6, 11), population(6, 11)
    assert a == b
    assert population(3, 11) == a[:3]          # SeedSequence.spawn: participant i ignores n
    assert population(6, 12) != a
    assert [p.index for p in a] == list(range(6))
    styles = {p.wheel_style for p in population(40, 0)}
    assert styles == {"competitive", "distracted", "careful"}


def test_trust_coefficients_valid_and_centred():
    ps = population(200, 1)
    a = np.array([p.a for p in ps])
    assert np.all((a >= 0) & (a < 1)) and all(p.b >= 0 and p.c >= 0 for p in ps)
    assert abs(a.mean() - DEFAULT.trust.a) < 0.02     # sd 0.05 / sqrt(200) = 0.0035
    assert abs(np.mean([p.b for p in ps]) - DEFAULT.trust.b) < 0.02


def test_experts_fast_steady_attentive():
    e1, e2 = experts()
    m = mean_participant()
    for e in (e1, e2):
        assert e.peak_speed > m.peak_speed and e.speed_cv < m.speed_cv
        assert e.assembly_time < m.assembly_time and e.attention > m.attention


@pytest.mark.parametrize("change", [dict(a=1.0), dict(b=-0.1), dict(wheel_style="lazy"), dict(peak_speed=0.0),
                                    dict(attention=1.5), dict(speed_cv=float("nan"))])
def test_bad_participant_raises(change):
    with pytest.raises(ValueError):
        dataclasses.replace(mean_participant(), **change)


def test_bad_calls_raise():
    with pytest.raises(ValueError):
        sample_participant(np.random.default_rng(0), -1)
    with pytest.raises(ValueError):
        population(0, 1)
    with pytest.raises(ValueError):
        Human(mean_participant(), DEFAULT, rng=None)
    with pytest.raises(ValueError):
        Human(mean_participant(), DEFAULT, np.random.default_rng(0)).step(0.0, HumanContext(0, 0))
    with pytest.raises(ValueError):
        Mocap(DEFAULT.mocap, np.random.default_rng(0)).measure([0.0, 1.0])
    with pytest.raises(ValueError):
        MocapParams(dropout=0.9, dropout_burst=2.0)


def test_min_jerk_profile():
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == 0.5
    tau = np.linspace(0, 1, 20001)
    m = np.array([min_jerk(x) for x in tau])
    assert np.gradient(m, tau).max() == pytest.approx(1.875, abs=1e-6)   # 30/16, by hand


def test_task_cycle_phases_and_progress():
    p = dataclasses.replace(mean_participant(), intrusion_rate=0.0)
    log = _run(Human(p, DEFAULT, np.random.default_rng(0)))
    phases = [row[2] for row in log]
    # collapse runs: the nominal order of one product, N_p times
    runs = [ph for k, ph in enumerate(phases) if k == 0 or ph != phases[k - 1]]
    one = ["reach_out", "grasp", "reach_back", "place"] + ["wait", "assemble"] * DEFAULT.task.r
    assert runs[:-1] == one * DEFAULT.task.N_p
    assert runs[-1] == "done" and log[-1][3] == 2 * DEFAULT.task.N_p
    # S_H: 0.5 on arrival at the bin (c_h = 1), 1 back at the workspace, N_p at the end
    S = np.array([row[4] for row in log])
    c_h = np.array([row[3] for row in log])
    assert S[np.argmax(c_h == 1)] == pytest.approx(0.5, abs=1e-9)
    assert S[np.argmax(c_h == 2)] == pytest.approx(1.0, abs=1e-9)
    assert S[-1] == pytest.approx(DEFAULT.task.N_p, abs=0.02)
    assert np.all(np.diff(S) > -0.02)       # only the small screwing motion can pull it back
    # the hand's speed never exceeds a plausible bound and the trajectory is continuous
    P = np.array([row[1] for row in log])
    assert np.linalg.norm(np.diff(P, axis=0), axis=1).max() < 2.0 * DT


def test_waits_for_robot_parts():
    p = dataclasses.replace(mean_participant(), intrusion_rate=0.0)
    h = Human(p, DEFAULT, np.random.default_rng(1))
    _run(h, parts=1, t_max=30.0)            # only one of r = 2 parts delivered:
    assert h.phase == "wait" and h.products_done == 0 and h.stage == 1   # first stage done, waits
    assert h.parts_needed == 2
    ctx = HumanContext(h.t, 2, WS, "happy")
    h.step(DT, ctx)
    h.step(DT, ctx)
    assert h.phase == "assemble"


def test_deterministic_for_a_given_rng():
    p = population(1, 4)[0]
    a = _run(Human(p, DEFAULT, np.random.default_rng(9)))
    b = _run(Human(p, DEFAULT, np.random.default_rng(9)))
    assert len(a) == len(b) and all(np.array_equal(x[1], y[1]) for x, y in zip(a, b))


def test_withdraws_when_worried_until_safe():
    p = dataclasses.replace(mean_participant(), intrusion_rate=0.0)
    h = Human(p, DEFAULT, np.random.default_rng(2))
    _run(h, parts=0, t_max=6.0)             # hand now waits at the workspace
    assert h.phase == "wait"
    ee = h.position + np.array([-0.05, 0.02, 0.03])   # gripper 6 cm from the hand
    L_S = DEFAULT.emotion.L_S
    ctx = HumanContext(h.t, 0, ee, "worried")
    d = []
    for _ in range(200):                    # 2 s of a worried face, robot stopped
        d.append(np.linalg.norm(h.step(DT, ctx) - ee))
    assert d[0] < L_S and d[-1] > L_S and h.phase == "withdraw" and h.n_withdrawals == 1
    # the face turns happy: the hand holds, then comes back to its task position
    ctx = HumanContext(h.t, 0, ee, "happy")
    for _ in range(300):
        q = h.step(DT, ctx)
    assert h.phase == "wait" and np.linalg.norm(q - np.array(DEFAULT.cell.human_ws)) < 0.02


def test_intrusions_approach_the_gripper():
    p = dataclasses.replace(mean_participant(), intrusion_rate=0.5, assembly_time=20.0)
    h = Human(p, DEFAULT, np.random.default_rng(3))
    log = _run(h, t_max=30.0)
    assert h.n_intrusions >= 3
    P = np.array([row[1] for row in log])
    home = np.linalg.norm(np.array(DEFAULT.cell.human_ws) - WS)
    reach = min(DEFAULT.human.intrusion_reach * home, DEFAULT.human.intrusion_max)
    assert np.linalg.norm(P - WS, axis=1).min() == pytest.approx(home - reach, abs=0.02)


def test_mocap_noise_and_dropouts():
    mp = MocapParams(noise=0.002, dropout=0.05, dropout_burst=4.0)
    m = Mocap(mp, np.random.default_rng(0))
    p = np.array([0.8, 0.2, -0.1])
    frames = [m.measure(p) for _ in range(100_000)]
    drop = np.array([f is None for f in frames])
    assert abs(drop.mean() - 0.05) < 0.01
    starts = np.sum(drop[1:] & ~drop[:-1])
    assert drop.sum() / starts == pytest.approx(4.0, rel=0.1)   # mean burst length
    X = np.array([f for f in frames if f is not None])
    np.testing.assert_allclose(X.std(axis=0), 0.002, rtol=0.03)
    np.testing.assert_allclose(X.mean(axis=0), p, atol=1e-4)


def _wheel(style, S_R, S_H, seconds=120.0, start=0.7):
    p = dataclasses.replace(mean_participant(), wheel_style=style, wheel_start=start, attention=1.0)
    w = SpeedWheel(p, np.random.default_rng(5))
    v = 0.5
    for k in range(int(seconds / 0.1)):
        v = w.update(k * 0.1, S_R, S_H, v)
    return w, v


def test_wheel_styles():
    w, v = _wheel("competitive", 2.0, 0.0, start=1.0)
    assert w.changes == [] and v == 1.0           # dialled once before the start: no change
    # careful: robot far ahead -> clicks down one step at a time to the floor, from the start 0.7
    w, v = _wheel("careful", 2.0, 0.0)
    vs = [0.7] + [c[1] for c in w.changes]
    assert vs[1] == pytest.approx(0.6) and vs[-1] == DEFAULT.human.wheel_v_min == v
    np.testing.assert_allclose(-np.diff(vs), DEFAULT.human.wheel_step, atol=1e-9)
    # careful, robot behind -> up to 1: 0.8, 0.9, 1.0 (three clicks of 0.1)
    w, v = _wheel("careful", 0.0, 2.0)
    assert v == 1.0 and len(w.changes) == 3
    # careful and in sync: the initial setting only, which is not a change
    w, v = _wheel("careful", 1.0, 1.02)
    assert w.changes == [] and v == 0.7
    # distracted: far fewer changes than careful over the same two minutes
    wd, _ = _wheel("distracted", 2.0, 0.0)
    wc, _ = _wheel("careful", 2.0, 0.0)
    assert len(wd.changes) < len(wc.changes)


def test_pilot_samples():
    X = pilot_hand_samples(np.random.default_rng(0), 2000)
    assert X.shape == (2000, 3) and np.all(np.isfinite(X))
    np.testing.assert_array_equal(X, pilot_hand_samples(np.random.default_rng(0), 2000))
    ws, hb = np.array(DEFAULT.cell.human_ws), np.array(DEFAULT.cell.human_bin)
    assert np.min(np.linalg.norm(X - ws, axis=1)) < 0.01
    assert np.min(np.linalg.norm(X - hb, axis=1)) < 0.01
    with pytest.raises(ValueError):
        pilot_hand_samples(np.random.default_rng(0), 0)


def test_trust_coefficients_keep_trust_bounded():
    # With P_R, P_H <= 1, T(k) = a T + b P_R + c P_H stays <= 1 from T0 <= 1 iff a + b + c <= 1.
    people = population(300, seed=7)
    sums = np.array([p.a + p.b + p.c for p in people])
    assert (sums <= 1.0 + 1e-12).all()
    assert all(min(p.a, p.b, p.c) >= 0 and p.a < 1 for p in people)


def test_using_the_wheel_costs_task_time():
    p = dataclasses.replace(mean_participant(), intrusion_rate=0.0)
    a, b = Human(p, DEFAULT, np.random.default_rng(5)), Human(p, DEFAULT, np.random.default_rng(5))
    b.use_wheel()
    b.use_wheel()
    ta = _run(a, parts=99)[-1][0]
    tb = _run(b, parts=99)[-1][0]
    assert tb - ta == pytest.approx(2 * DEFAULT.human.wheel_time, abs=0.02)


def test_practice_follows_wrights_curve_by_hand():
    import dataclasses
    import math

    p = dataclasses.replace(population(1, seed=0)[0], learning_rate=0.8)
    h = Human(p, DEFAULT, np.random.default_rng(0), products_before=DEFAULT.task.n_training)
    assert h.practice == pytest.approx(1.0)                 # the first product after training
    h2 = Human(p, DEFAULT, np.random.default_rng(0), products_before=2 * (DEFAULT.task.n_training + 1) - 1)
    assert h2.practice == pytest.approx(0.8)                # twice the products: times x 0.8
    n, n0 = 74 + 1, DEFAULT.task.n_training + 1             # Wright: times x (n / n0)^log2(0.8)
    h3 = Human(p, DEFAULT, np.random.default_rng(0), products_before=74)
    assert h3.practice == pytest.approx((n / n0) ** math.log2(0.8))
    with pytest.raises(ValueError, match="products_before"):
        Human(p, DEFAULT, np.random.default_rng(0), products_before=-1)


def test_practised_worker_finishes_the_task_sooner():
    import dataclasses

    p = dataclasses.replace(population(1, seed=0)[0], learning_rate=0.85)
    ctx = HumanContext(0.0, 10 ** 9, np.array(DEFAULT.cell.shared_ws), "happy")

    def duration(before):
        h = Human(p, DEFAULT, np.random.default_rng(5), products_before=before)
        while not h.done:
            h.step(0.01, ctx)
        return h.t

    fresh, practised = duration(DEFAULT.task.n_training), duration(10 * DEFAULT.task.n_training)
    # 10x the products: task times x 0.85^log2(~10) = 0.58; the same draws, so the task is shorter
    assert practised < 0.75 * fresh
