"""Tests of hrc.kinematics: eqs. (1)–(11), the placo version, Algorithm 1."""
import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from hrc import baxter, paths
from hrc import kinematics as kin
from hrc.params import DEFAULT

RNG_SEED = 7


def _with_control(**kw):
    return dataclasses.replace(DEFAULT, control=dataclasses.replace(DEFAULT.control, **kw))


@pytest.fixture(scope="module")
def line():
    """A straight 40 cm path in front of the robot, reachable with the gripper down."""
    return paths.CubicPath([[0.65, 0.25, 0.0], [0.55, 0.6, 0.05]])


@pytest.fixture(scope="module")
def curve():
    return paths.CubicPath([[0.68, 0.32, -0.04], [0.72, 0.52, 0.08], [0.45, 0.75, -0.04]])


# ------------------------------------------------------------------ eqs. (1), (2)
def test_fk_matches_placo_and_jacobian_matches_finite_differences():
    rng = np.random.default_rng(RNG_SEED)
    for _ in range(5):
        q = baxter.random_q(rng, 0.2)
        assert np.abs(kin.fk(q) - baxter.fk(q)).max() < 1e-9  # pinocchio model vs placo's RobotWrapper
        J = kin.jacobian(q)
        assert J.shape == (6, 7)
        h = 1e-6
        Jfd = np.zeros((6, 7))
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            Tp, Tm = kin.fk(q + dq), kin.fk(q - dq)
            Jfd[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            Jfd[3:, i] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)  # angular velocity in base
        assert np.abs(J - Jfd).max() <= 1e-6
        x = kin.pose_vector(q)
        assert np.allclose(pin.exp3(x[3:]), kin.fk(q)[:3, :3], atol=1e-12)


# ------------------------------------------------------------------ eqs. (3), (5), (7)–(9)
def test_pinv_solution_realises_xdot_and_nullspace_is_free():
    rng = np.random.default_rng(1)
    J = kin.jacobian(baxter.random_q(rng, 0.3))
    xd = rng.normal(size=6)
    q0 = rng.normal(size=7)
    assert np.allclose(J @ kin.pinv_qdot(J, xd), xd, atol=1e-10)
    assert np.allclose(J @ kin.pinv_qdot(J, xd, q0), xd, atol=1e-10)  # (I - J†J) q0 is invisible to J
    assert not np.allclose(kin.pinv_qdot(J, xd, q0), kin.pinv_qdot(J, xd))


def test_damped_pinv_equals_eq9_written_out_and_eq7():
    rng = np.random.default_rng(2)
    J = kin.jacobian(baxter.random_q(rng, 0.3))
    lam = 0.05
    eq9 = J.T @ np.linalg.inv(J @ J.T + lam ** 2 * np.eye(6))
    eq7 = np.linalg.inv(J.T @ J + lam ** 2 * np.eye(7)) @ J.T  # (JᵀJ + λ²I) q̇ = Jᵀ ẋ
    assert np.abs(kin.damped_pinv(J, lam) - eq9).max() < 1e-10
    assert np.abs(kin.damped_pinv(J, lam) - eq7).max() < 1e-9
    assert np.abs(kin.damped_pinv(J, 1e-7) - np.linalg.pinv(J)).max() < 1e-6  # λ -> 0


@pytest.fixture(scope="module")
def q_singular():
    """A singular configuration, found by minimising the smallest singular value of J (Nelder–Mead)."""
    from scipy.optimize import minimize

    f = lambda q: np.linalg.svd(kin.jacobian(q), compute_uv=False)[-1]  # noqa: E731
    r = minimize(f, np.array([0.3, -0.5, 0.2, 1.2, 0.1, 0.2, 0.0]), method="Nelder-Mead",
                 options=dict(maxiter=3000, xatol=1e-10, fatol=1e-12))
    return r.x


def test_damping_bounds_joint_speed_near_a_singularity(q_singular):
    J = kin.jacobian(q_singular)
    sv = np.linalg.svd(J, compute_uv=False)
    assert sv[-1] < 1e-6 and sv[-2] > 1e-2  # rank 5
    rng = np.random.default_rng(3)
    for lam in (0.01, 0.05, 0.2):
        Js = kin.damped_pinv(J, lam)
        # each singular value σ maps to σ / (σ² + λ²) <= 1 / (2λ)
        assert np.linalg.norm(Js, 2) <= 1 / (2 * lam) + 1e-12
        assert np.allclose(np.linalg.svd(Js, compute_uv=False)[::-1][:6], np.sort(sv / (sv ** 2 + lam ** 2)),
                           rtol=1e-8, atol=1e-10)
        for _ in range(20):
            xd = rng.normal(size=6)
            assert np.linalg.norm(Js @ xd) <= np.linalg.norm(xd) / (2 * lam) + 1e-12
    # next to it the plain pseudo-inverse blows up along the lost direction, the damped one does not
    q2 = q_singular + 1e-3
    J2 = kin.jacobian(q2)
    u = np.linalg.svd(J2)[0][:, -1]
    assert np.linalg.norm(np.linalg.pinv(J2) @ u) > 10 * np.linalg.norm(kin.damped_pinv(J2, 0.05) @ u)


@pytest.mark.parametrize("lam", [0.0, -0.1, float("nan")])
def test_bad_damping(lam):
    with pytest.raises(ValueError, match="damping"):
        kin.damped_pinv(np.eye(6, 7), lam)


def test_bad_rho_and_v():
    t = np.r_[1.0, 0, 0, 0, 0, 0]
    with pytest.raises(ValueError, match="rho1"):
        kin.compensated_velocity(t, t, 0.5, 1.2, -0.2, 0.3)
    with pytest.raises(ValueError, match="rho1 \\+ rho2"):
        kin.compensated_velocity(t, t, 0.5, 0.5, 0.4, 0.3)
    with pytest.raises(ValueError, match="v = "):
        kin.compensated_velocity(t, t, 1.5, 0.5, 0.5, 0.3)
    with pytest.raises(ValueError):
        dataclasses.replace(DEFAULT.control, rho1=1.5, rho2=-0.5)
    with pytest.raises(ValueError):
        dataclasses.replace(DEFAULT.control, damping=0.0)


# ------------------------------------------------------------------ eqs. (4), (6), compensated velocity
def test_t_tau_and_compensated_velocity_by_hand():
    p = paths.CubicPath([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    assert np.allclose(kin.pose_direction(p, 0.3), [1, 0, 0, 0, 0, 0])  # eq. (4)
    # the gripper 3 mm to the side of s = 0.2; at v = 1, v_phys = 0.3, Ts = 0.01 the look-ahead is 3 mm,
    # so τ_p = (0.003, -0.003, 0) and τ̂_p = (1, -1, 0)/√2 (eq. 6)
    tau = kin.drift_direction([0.2, 0.003, 0.0], p, 0.2, 1.0, 0.3, 0.01)
    assert np.allclose(tau, np.r_[np.array([1, -1, 0]) / np.sqrt(2), 0, 0, 0])
    # ẋ_c = v v_phys (ρ1 t + ρ2 τ) with ρ1 = ρ2 = 0.5, v = 1
    xc = kin.compensated_velocity(kin.pose_direction(p, 0.2), tau, 1.0, 0.5, 0.5, 0.3)
    assert np.allclose(xc[:3], 0.3 * np.array([0.5 + 0.5 / np.sqrt(2), -0.5 / np.sqrt(2), 0.0]))
    # at the end the look-ahead is clamped to l
    assert kin.lookahead_s(p, 0.999, 1.0, 0.3, 0.01) == pytest.approx(1.0)


def test_eq10_eq11_pieces_agree(curve):
    q, err = kin.solve_ik(curve.position(0.1))
    assert err < 1e-9
    R_d = kin.fk(q)[:3, :3]
    c = DEFAULT.control
    J = kin.jacobian(q)
    t = kin.pose_direction(curve, 0.1)
    tau = kin.drift_direction(kin.fk(q)[:3, 3], curve, 0.1, 0.6, c.v_phys, c.Ts_clik)
    # on the path with the held orientation the CLIK error term is zero: eq. (11) reduces to eq. (10)
    assert np.allclose(kin.clik_qdot(q, curve, 0.1, 0.6, R_d),
                       kin.compensated_qdot(J, t, tau, 0.6, c.rho1, c.rho2, c.damping, c.v_phys), atol=1e-12)
    # off the path it adds K J* (x - f_t(q))
    q2 = q + 0.01
    T2 = kin.fk(q2)
    e = kin.pose_error(curve.position(0.1), R_d, T2[:3, 3], T2[:3, :3])
    tau2 = kin.drift_direction(T2[:3, 3], curve, 0.1, 0.6, c.v_phys, c.Ts_clik)
    ref = kin.damped_pinv(kin.jacobian(q2), c.damping) @ (
        kin.compensated_velocity(t, tau2, 0.6, c.rho1, c.rho2, c.v_phys) + c.K * e)
    assert np.allclose(kin.clik_qdot(q2, curve, 0.1, 0.6, R_d), ref, atol=1e-12)


def test_eq11_feedback_term_by_hand(curve):
    """At v = 0 only K (x - f_t(q)) of eq. (11) is left: a gripper 5 mm above the reference point,
    turned 0.1 rad about z from the held orientation, is pulled back by K (-offset, 0, 0, 0.1)."""
    c = DEFAULT.control
    cl = kin.Clik(DEFAULT)
    q0, _ = kin.solve_ik(curve.position(0.1))
    cl.start(curve, q0)
    offset = np.array([0.0, 0.0, 0.005])
    c1, s1 = np.cos(0.1), np.sin(0.1)
    Rz = np.array([[c1, -s1, 0.0], [s1, c1, 0.0], [0.0, 0.0, 1.0]])
    R_a = Rz.T @ cl.R_d                                   # so that R_d R_a^T = Rz(0.1)
    want = c.K * np.r_[-offset, 0.0, 0.0, 0.1]
    np.testing.assert_allclose(cl.xdot(curve.position(cl.s) + offset, R_a, 0.0), want, atol=1e-12)
    e = kin.pose_error(curve.position(cl.s), cl.R_d, curve.position(cl.s) + offset, R_a)
    np.testing.assert_allclose(e, [0, 0, -0.005, 0, 0, 0.1], atol=1e-12)


def test_clik_tick_equals_clik_qdot_off_the_path(curve):
    """The loop's Clik.tick and the plain eq. (11) of clik_qdot are two implementations: the same
    q-dot off the path (a K sign or a drift sign that differs moves q-dot by ~1e-4 rad/s)."""
    rng = np.random.default_rng(7)
    q0, _ = kin.solve_ik(curve.position(0.1))
    cl = kin.Clik(DEFAULT)
    for _ in range(5):
        cl.start(curve, q0)
        R_d = cl.R_d.copy()
        q = q0 + rng.normal(0, 0.02, 7)
        v = float(rng.uniform(0.0, 1.0))
        qd, s, done = cl.tick(q, v)
        assert not done
        np.testing.assert_allclose(qd, kin.clik_qdot(q, curve, s, v, R_d), atol=1e-10)


# ------------------------------------------------------------------ numpy vs placo
def test_numpy_and_placo_clik_agree_away_from_limits(curve):
    rng = np.random.default_rng(4)
    q0, _ = kin.solve_ik(curve.position(0.0))
    cn, cp = kin.Clik(DEFAULT, "numpy"), kin.Clik(DEFAULT, "placo")
    for _ in range(6):
        q = q0 + rng.normal(0, 0.03, 7)
        cn.start(curve, q0), cp.start(curve, q0)
        v = rng.uniform(0.1, 1.0)
        a, sa, _ = cn.tick(q, v)
        b, sb, _ = cp.tick(q, v)
        assert sa == sb
        assert np.abs(a - b).max() <= 1e-6
        assert np.abs(a).max() > 0.01  # a real motion, not two zeros


def test_placo_holds_position_and_velocity_limits():
    lim = baxter.limits()
    pc = kin.PlacoClik(DEFAULT)
    q, _ = kin.solve_ik([0.65, 0.3, 0.0])
    J = kin.jacobian(q)
    xd = np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 5.0]  # a fast spin about z: the wrist w2 runs
    qn = kin.damped_pinv(J, DEFAULT.control.damping) @ xd
    j = int(np.argmax(np.abs(qn)))
    assert np.abs(qn[j]) > lim["velocity"][j]  # the unconstrained solution breaks the velocity limit
    qp = pc.qdot(q, xd)
    assert np.all(np.abs(qp) <= lim["velocity"] + 1e-6)
    # put that joint 1 mrad before the limit it heads for: placo stops there within one tick
    q_edge = q.copy()
    q_edge[j] = (lim["upper"][j] - 1e-3) if qn[j] > 0 else (lim["lower"][j] + 1e-3)
    qp = pc.qdot(q_edge, xd)
    q_next = q_edge + DEFAULT.control.Ts_clik * qp
    assert np.all(q_next <= lim["upper"] + 1e-7) and np.all(q_next >= lim["lower"] - 1e-7)


def test_clik_bad_inputs(curve):
    with pytest.raises(ValueError, match="backend"):
        kin.Clik(DEFAULT, "matlab")
    c = kin.Clik(DEFAULT)
    with pytest.raises(ValueError, match="start"):
        c.tick(baxter.NEUTRAL, 0.5)
    c.start(curve, kin.solve_ik(curve.position(0.0))[0])
    with pytest.raises(ValueError, match="v = "):
        c.tick(baxter.NEUTRAL, -0.1)
    with pytest.raises(ValueError):
        c.tick(np.full(7, np.nan), 0.5)


# ------------------------------------------------------------------ Algorithm 1 without physics
def _run(path, v, params=DEFAULT, backend="numpy"):
    q0, err = kin.solve_ik(path.position(0.0))
    assert err < 1e-9
    cell = kin.KinematicCell(q0, params)
    return kin.move_robot(cell, path, lambda t, s: v, params, backend=backend)


@pytest.mark.parametrize("v", [0.5, 1.0])
def test_move_robot_follows_a_path_kinematically(curve, v):
    log = _run(curve, v)
    lim = baxter.limits()
    assert log.done
    assert curve.length - log.s[-1] <= DEFAULT.planning.end_tol
    assert np.linalg.norm(log.p[-1] - curve.position(curve.length)) < 0.004
    assert log.max_error < 0.001
    assert np.all(log.q >= lim["lower"]) and np.all(log.q <= lim["upper"])
    # the time taken matches l / (v v_phys) within a few ticks
    assert log.t[-1] == pytest.approx(curve.length / (v * DEFAULT.control.v_phys), abs=0.1)
    # orientation held: the gripper frame turns by less than 0.01 rad along the way
    R0 = kin.fk(log.q[0])[:3, :3]
    assert max(np.linalg.norm(pin.log3(kin.fk(q)[:3, :3] @ R0.T)) for q in log.q[::10]) < 0.01


def test_drift_compensation_reduces_error(curve):
    """Fig. 5's point: with ρ2 = 0 the Euler steps along the tangent drift off a curved path;
    ρ1 = ρ2 = 0.5 pulls back toward p(s(t + T_s))."""
    err_comp = _run(curve, 1.0, _with_control(rho1=0.5, rho2=0.5)).max_error
    err_ref = _run(curve, 1.0, _with_control(rho1=1.0, rho2=0.0)).max_error
    assert err_comp < err_ref / 2


def test_placo_backend_follows_too(line):
    log = _run(line, 1.0, backend="placo")
    assert log.done and log.max_error < 0.001


# ------------------------------------------------------------------ Algorithm 1 in the dm-control cell
def _cellsim():
    cell = pytest.importorskip("hrc.cell.sim")
    if not hasattr(cell, "CellSim"):
        pytest.skip("hrc.cell.sim.CellSim not there yet")
    return cell.CellSim


@pytest.fixture(scope="module")
def library():
    return paths.library(DEFAULT)


@pytest.mark.parametrize("name", ["fwd_efficient", "fwd_safe", "bwd_efficient", "bwd_safe"])
@pytest.mark.parametrize("v", [0.5, 1.0])
def test_move_robot_in_the_cell(library, name, v):
    CellSim = _cellsim()
    path = library[name]
    q0, err = kin.solve_ik(path.position(0.0))
    sim = CellSim(DEFAULT, seed=0)
    sim.reset(q0)
    log = kin.move_robot(sim, path, lambda t, s: v, DEFAULT)
    lim = baxter.limits()
    assert log.done
    assert np.linalg.norm(sim.ee_pos() - path.position(path.length)) < 0.01
    assert log.max_error <= 0.005
    qs = np.array(log.q)
    assert np.all(qs >= lim["lower"] - 1e-3) and np.all(qs <= lim["upper"] + 1e-3)


def test_drift_compensation_in_the_cell(library):
    CellSim = _cellsim()
    path = library["fwd_safe"]
    q0, _ = kin.solve_ik(path.position(0.0))
    errs = {}
    for rho2 in (0.0, 0.5):
        sim = CellSim(DEFAULT, seed=0)
        sim.reset(q0)
        params = _with_control(rho1=1.0 - rho2, rho2=rho2)
        errs[rho2] = kin.move_robot(sim, path, lambda t, s: 1.0, params).max_error
    assert errs[0.5] < errs[0.0]


# ------------------------------------------------------------------ the tick's fast paths (issue 29)
class _PlainPath:
    """A CubicPath behind the path interface only: Clik then takes its numpy code, not the float one."""

    def __init__(self, path):
        self.p, self.length = path, path.length

    def position(self, s):
        return self.p.position(s)

    def tangent(self, s):
        return self.p.tangent(s)

    def project(self, x, s_min=0.0, s_max=None):
        return self.p.project(x, s_min, s_max)


def test_clik_xdot_in_floats_is_the_numpy_expression_bit_for_bit(curve):
    """Clik's x-dot on a CubicPath, computed in Python floats from the spline's pieces, against the
    numpy 3-vector expression of eq. (11)'s bracket that any other path gets: the same numbers,
    bit for bit, at the path's ends, at v = 0 and v = 1 and off the path."""
    rng = np.random.default_rng(11)
    fast, plain = kin.Clik(DEFAULT), kin.Clik(DEFAULT)
    q0, _ = kin.solve_ik(curve.position(0.1))
    fast.start(curve, q0)
    plain.start(_PlainPath(curve), q0)
    for s in (0.0, 0.05, 0.2, curve.length - 1e-3, curve.length):
        for v in (0.0, 0.37, 1.0):
            q = q0 + rng.normal(0, 0.02, 7)
            p_a, R_a = kin.fk(q)[:3, 3], kin.fk(q)[:3, :3]
            fast.s = plain.s = s
            a, b = fast.xdot(p_a, R_a, v), plain.xdot(p_a, R_a, v)
            assert a.tobytes() == b.tobytes(), (s, v)


def test_clik_tick_numbers_equal_np_linalg_solve(curve):
    """The tick's q-dot (LAPACK's gesv through numpy's gufunc, unwrapped) equals np.linalg.solve's
    on the same J J' + lambda^2 I, bit for bit."""
    rng = np.random.default_rng(12)
    q0, _ = kin.solve_ik(curve.position(0.1))
    cl = kin.Clik(DEFAULT)
    for _ in range(5):
        A = rng.normal(size=(6, 7))
        A = A @ A.T + 0.0025 * np.eye(6)
        b = rng.normal(size=6)
        assert kin._solve(A, b).tobytes() == np.linalg.solve(A, b).tobytes()
    cl.start(curve, q0)
    q = q0 + rng.normal(0, 0.02, 7)
    s0 = cl.s
    qd, s, _ = cl.tick(q, 0.5)
    p_a, R_a, J = (np.array(x) for x in kin._fk_jac(q))
    cl.s = s                                              # x-dot at the projected s, as tick used it
    want = np.linalg.solve(J @ J.T + DEFAULT.control.damping ** 2 * np.eye(6), cl.xdot(p_a, R_a, 0.5)) @ J
    assert qd.tobytes() == want.tobytes() and s >= s0


def test_warm_projection_finds_the_projection_of_the_full_search(curve):
    """Clik's projection warm-started from the last s against CubicPath.project's full search (a 1 cm
    table, then Newton): the same nearest point to 1e-9 m for points near the path a tick or more
    ahead, never behind the last s, and the full search's answer when the point lies beyond the
    warm start's 2 cm window."""
    rng = np.random.default_rng(13)
    cl = kin.Clik(DEFAULT)
    q0, _ = kin.solve_ik(curve.position(0.0))
    cl.start(curve, q0)
    for s_true in np.linspace(0.01, curve.length - 0.01, 25):
        for back in (0.0, 0.004, 0.015, 0.05):              # last s this far behind (0.05: beyond 2 cm)
            x = curve.position(s_true) + rng.normal(0, 0.003, 3)
            cl.s = max(s_true - back, 0.0)
            got = cl._project(x)
            want = curve.project(x, s_min=cl.s)
            assert got >= cl.s and abs(got - want) < 1e-9, (s_true, back, got, want)
    cl.s = 0.1
    assert cl._project(curve.position(0.05)) == 0.1         # behind the last s: held (monotone)
