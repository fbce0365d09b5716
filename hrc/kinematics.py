"""Joint velocity control along a path, Section III-B: eqs. (1)–(11) and Algorithm 1.

The working arm is ``hrc.baxter.ARM`` (left); joints s0..w2 (n = 7); the controlled point is the
``left_gripper`` frame; everything is in Baxter's ``base`` frame (SI units). The task is m = 6:
linear velocity of the gripper point and angular velocity, both expressed in ``base``
(pinocchio's ``LOCAL_WORLD_ALIGNED``).

The path velocity ``v`` is normalised to [0, 1]; the physical end-effector speed is
``v * params.control.v_phys`` (m/s), so ds/dt = v * v_phys along a path parametrised by arc length.

Two implementations of eq. (11): :func:`clik_qdot` (plain numpy on a shared pinocchio model) and
:class:`PlacoClik` (placo's ``KinematicsSolver``: the same least-squares task, plus joint position
and velocity limits as constraints). Away from the limits they agree to 1e-6 rad/s.
"""
from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass

import numpy as np

from . import _checks, baxter
from .params import DEFAULT, Params

_H = math.sqrt(0.5)
R_GRASP = np.array([[-_H, -_H, 0.0], [-_H, _H, 0.0], [0.0, 0.0, -1.0]])
"""Pick-and-place orientation used to build and check paths: gripper z axis straight down, its x axis
toward (-1, -1, 0)/sqrt(2) (the yaw of ``NEUTRAL``, so wrist w2 stays mid-range)."""
R_GRASP.setflags(write=False)


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for a 6x6 float matrix A and a 6-vector b: LAPACK's gesv through numpy's
    own gufunc, as ``np.linalg.solve`` calls it (the same numbers) without its checks and error
    state (a few µs a tick, issue 29); here A = J Jᵀ + λ² I is positive definite, never singular."""
    return _SOLVE1(A, b, signature="dd->d")


_SOLVE1 = np.linalg._umath_linalg.solve1


def _cubic_path():
    """``hrc.paths.CubicPath`` when hrc.paths is loaded, else None: found in ``sys.modules``, not imported,
    so that kinematics and paths (whose planning imports kinematics) form no import circle (issue 32).
    A CubicPath instance exists only once hrc.paths is loaded, so the fast-path test is the same."""
    mod = sys.modules.get("hrc.paths")
    return None if mod is None else mod.CubicPath


# ---------------------------------------------------------------------------- the model (eq. 1)
@functools.lru_cache(maxsize=1)
def _pin():
    import pinocchio

    return pinocchio


@functools.lru_cache(maxsize=1)
def _model():
    """One shared pinocchio model of the working arm (the other joints locked at zero)."""
    import pinocchio as pin

    full = pin.buildModelFromUrdf(str(baxter.urdf_path()))
    lock = [full.getJointId(n) for n in full.names[1:] if n not in baxter.JOINTS]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    assert tuple(model.names[1:]) == baxter.JOINTS
    return model, model.createData(), model.getFrameId(baxter.EE_FRAME)


def fk(q) -> np.ndarray:
    """Eq. (1), x = f_t(q): the 4x4 pose of the gripper frame in ``base``."""
    import pinocchio as pin

    q = baxter.check_q(q)
    model, data, fid = _model()
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[fid].homogeneous.copy()


def pose_vector(q) -> np.ndarray:
    """Eq. (1) as the 6-vector x = [p, phi], phi the rotation vector (axis * angle) of the gripper."""
    import pinocchio as pin

    T = fk(q)
    return np.r_[T[:3, 3], pin.log3(T[:3, :3])]


def jacobian(q) -> np.ndarray:
    """Eq. (2): the 6x7 task Jacobian J(q) of the gripper point, rows [linear; angular], in ``base``."""
    import pinocchio as pin

    q = baxter.check_q(q)
    model, data, fid = _model()
    return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED).copy()


def _fk_jac(q: np.ndarray):
    import pinocchio as pin

    model, data, fid = _model()
    J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
    pin.updateFramePlacement(model, data, fid)
    M = data.oMf[fid]
    return M.translation, M.rotation, J


# ---------------------------------------------------------------------------- eqs. (3)–(10)
def _check_damping(damping) -> float:
    return _checks.number(damping, "damping", "lambda must be a finite number > 0", lambda x: x > 0)


def _check_rho(rho1, rho2) -> None:
    for name, r in (("rho1", rho1), ("rho2", rho2)):
        _checks.number(r, name, "must lie in [0, 1]", lambda x: 0.0 <= x <= 1.0)
    if abs(rho1 + rho2 - 1.0) > 1e-9:
        raise ValueError(f"rho1 + rho2 = {rho1 + rho2!r} is invalid: must equal 1")


def _check_v(v) -> float:
    return _checks.number(v, "v", "the normalised path velocity must lie in [0, 1]", lambda x: 0.0 <= x <= 1.0)


def _check_J(J) -> np.ndarray:
    raw = np.asarray(J)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"J = {J!r:.80} is invalid: must be a finite 2-D matrix of real numbers")
    J = np.asarray(raw, float)
    if J.ndim != 2 or not np.isfinite(J).all():
        raise ValueError("J is invalid: must be a finite 2-D matrix")
    return J


_PATH_API = ("position", "tangent", "project", "length")


def _check_path(path):
    """A path: an ``hrc.paths.CubicPath`` or anything with its ``position``, ``tangent``,
    ``project`` and ``length``."""
    if not all(hasattr(path, k) for k in _PATH_API):
        raise ValueError(f"path = {path!r:.80} is invalid: must be an hrc.paths.CubicPath (position, tangent, "
                         "project, length)")
    return path


def _check_R(R, name: str) -> np.ndarray:
    raw = np.asarray(R)
    if raw.dtype.kind not in "iuf" or raw.shape != (3, 3) or not np.isfinite(raw).all():
        raise ValueError(f"{name} = {R!r:.80} is invalid: must be a finite 3 x 3 rotation matrix")
    return np.asarray(raw, float)


MAX_IK_ITERS = 100_000
"""The most Newton steps :func:`solve_ik` may be asked for."""


def pinv_qdot(J, xdot, qdot0=None) -> np.ndarray:
    """Eq. (3): q̇ = J† ẋ + (I − J† J) q̇0, J† the Moore–Penrose pseudo-inverse."""
    J = _check_J(J)
    Jp = np.linalg.pinv(J)
    qd = Jp @ baxter.check_vector(xdot, J.shape[0], "xdot", f"{J.shape[0]} values (one per row of J)")
    if qdot0 is not None:
        q0 = baxter.check_vector(qdot0, J.shape[1], "qdot0", f"{J.shape[1]} values (one per column of J)")
        qd = qd + (np.eye(J.shape[1]) - Jp @ J) @ q0
    return qd


def pose_direction(path, s: float) -> np.ndarray:
    """Eq. (4): t(s) = [t̂_p(s), 0], the change of the pose with s (orientation held fixed)."""
    return np.r_[_check_path(path).tangent(s), 0.0, 0.0, 0.0]


def path_qdot(J, path, s: float, v: float, v_phys: float, qdot0=None) -> np.ndarray:
    """Eq. (5): q̇ = v J† t(s) + (I − J† J) q̇0 (v normalised, so ẋ = v v_phys t)."""
    return pinv_qdot(J, _check_v(v) * _checks.positive(v_phys, "v_phys") * pose_direction(path, s), qdot0)


def lookahead_s(path, s: float, v: float, v_phys: float, Ts: float) -> float:
    """s(t + T_s) = s + v v_phys T_s, clamped to l (the next reference point of eq. (6))."""
    s = _checks.number(s, "s")
    return min(s + _check_v(v) * _checks.positive(v_phys, "v_phys") * _checks.positive(Ts, "Ts"), _check_path(path).length)


def drift_direction(p_a, path, s: float, v: float, v_phys: float, Ts: float) -> np.ndarray:
    """Eq. (6): τ = [τ̂_p, 0], τ_p = p(s(t + T_s)) − p_a. When p_a already sits on that point
    (|τ_p| < 1e-9 m) the direction is undefined and t(s) is returned instead."""
    tau = path.position(lookahead_s(path, s, v, v_phys, Ts)) - baxter.check_vector(p_a, 3, "p_a", "a 3-D point")
    n = math.sqrt(tau @ tau)
    if n < 1e-9:
        return pose_direction(path, s)
    return np.r_[tau / n, 0.0, 0.0, 0.0]


def compensated_velocity(t, tau, v: float, rho1: float, rho2: float, v_phys: float) -> np.ndarray:
    """ẋ_c = v (ρ1 t + ρ2 τ), times v_phys for physical units (Section III-B, below eq. (6))."""
    _check_rho(rho1, rho2)
    t, tau = baxter.check_vector(t, 6, "t", "a 6-vector"), baxter.check_vector(tau, 6, "tau", "a 6-vector")
    return _check_v(v) * _checks.positive(v_phys, "v_phys") * (rho1 * t + rho2 * tau)


def damped_pinv(J, damping: float) -> np.ndarray:
    """Eq. (9): J* = Jᵀ (J Jᵀ + λ² I)⁻¹, the damped least-squares inverse (λ = ``damping`` > 0).

    It solves eq. (7), (JᵀJ + λ²I) q̇ = Jᵀẋ; each singular value σ of J becomes σ/(σ² + λ²) ≤ 1/(2λ).
    """
    lam = _check_damping(damping)
    J = _check_J(J)
    m = J.shape[0]
    return np.linalg.solve(J @ J.T + lam * lam * np.eye(m), J).T


def dls_qdot(J, xdot, damping: float) -> np.ndarray:
    """Eq. (8): q̇ = J* ẋ."""
    Jd = damped_pinv(J, damping)                    # checks J
    return Jd @ baxter.check_vector(xdot, Jd.shape[1], "xdot", f"{Jd.shape[1]} values")


def compensated_qdot(J, t, tau, v, rho1, rho2, damping, v_phys) -> np.ndarray:
    """Eq. (10): q̇ = v J* (ρ1 t + ρ2 τ) (times v_phys)."""
    return damped_pinv(J, damping) @ compensated_velocity(t, tau, v, rho1, rho2, v_phys)


def pose_error(p_d, R_d, p_a, R_a) -> np.ndarray:
    """x(t) − f_t(q) of eq. (11): [p_d − p_a, log(R_d R_aᵀ)] (orientation as a rotation vector in base)."""
    import pinocchio as pin

    p_d = baxter.check_vector(p_d, 3, "p_d", "a 3-D point")
    p_a = baxter.check_vector(p_a, 3, "p_a", "a 3-D point")
    return np.r_[p_d - p_a, pin.log3(_check_R(R_d, "R_d") @ _check_R(R_a, "R_a").T)]


def clik_qdot(q, path, s: float, v: float, R_d, params: Params = DEFAULT) -> np.ndarray:
    """Eq. (11), plain numpy: q̇ = J* {v [ρ1 t(s) + ρ2 τ] + K [x(t) − f_t(q)]}.

    x(t) = [p(s), R_d]: the reference point at the current arc length s and the held orientation.
    Returns q̇ (rad/s) of the 7 arm joints.
    """
    c = _checks.params(params).control
    q = baxter.check_q(q)
    R_d = _check_R(R_d, "R_d")
    p_a, R_a, J = _fk_jac(q)
    t = pose_direction(path, s)
    tau = drift_direction(p_a, path, s, v, c.v_phys, c.Ts_clik)
    xdot = compensated_velocity(t, tau, v, c.rho1, c.rho2, c.v_phys) + c.K * pose_error(path.position(s), R_d, p_a, R_a)
    return damped_pinv(J, c.damping) @ xdot


def solve_ik(p, R=None, q0=None, iters: int = 300, tol: float = 1e-9, margin: float = 0.0,
             max_step: float = 0.1):
    """Pose IK by damped Newton steps (eq. (9) with λ = 1e-2, steps capped at ``max_step`` rad):
    returns (q, |error|)."""
    return _solve_ik(p, R, q0, iters, tol, margin, max_step)


def _solve_ik(p, R, q0, iters, tol, margin, max_step):
    """Implementation of :func:`solve_ik`.

    Used to put the arm at a path's start and to check a path's reachability. ``R`` defaults to
    :data:`R_GRASP`; joints are clipped ``margin`` inside the URDF limits.
    """
    import pinocchio as pin

    R = R_GRASP if R is None else np.asarray(R, float)
    if R.shape != (3, 3) or not np.isfinite(R).all():
        raise ValueError(f"R has shape {R.shape} or is not finite: expected a 3 x 3 rotation matrix")
    p = baxter.check_vector(p, 3, "p", "a 3-D point (x, y, z) in metres")
    if isinstance(iters, bool) or not isinstance(iters, (int, np.integer)) or not 1 <= iters <= MAX_IK_ITERS:
        raise ValueError(f"iters = {iters!r} is invalid: must be an integer in [1, MAX_IK_ITERS = {MAX_IK_ITERS}]")
    tol = _checks.positive(tol, "tol")
    max_step = _checks.positive(max_step, "max_step", "rad")
    margin = _checks.nonnegative(margin, "margin", "rad")
    q = baxter.NEUTRAL.copy() if q0 is None else baxter.check_q(q0).copy()
    lim = baxter.limits()
    if not (math.isfinite(margin) and 0 <= margin < 0.5 * float(np.min(lim["upper"] - lim["lower"]))):
        raise ValueError(f"margin = {margin!r} is invalid: must be >= 0 and leave every joint some range")
    lo, hi = lim["lower"] + margin, lim["upper"] - margin
    q = np.clip(q, lo, hi)
    err = np.inf
    for _ in range(iters):
        p_a, R_a, J = _fk_jac(q)
        e = np.r_[p - p_a, pin.log3(R @ R_a.T)]
        err = float(np.linalg.norm(e))
        if err < tol:
            break
        dq = damped_pinv(J, 1e-2) @ e
        big = np.abs(dq).max()
        if big > max_step:
            dq *= max_step / big
        q = np.clip(q + dq, lo, hi)
    return q, err


# ---------------------------------------------------------------------------- placo version
class PlacoClik:
    """Eq. (11) with placo's ``KinematicsSolver``: position + orientation tasks (weight 1) and a
    regularisation of weight λ², i.e. min |J Δq − T_s ẋ|² + λ²|Δq|² — the problem eq. (7) solves —
    plus joint position and velocity limits as hard constraints. One solver, reused every tick."""

    def __init__(self, params: Params = DEFAULT):
        import placo

        self.params = _checks.params(params)
        c = params.control
        self.robot = baxter.load_robot()
        self.solver = placo.KinematicsSolver(self.robot)
        self.solver.mask_fbase(True)
        for name in self.robot.joint_names():
            if name not in baxter.JOINTS:
                self.solver.mask_dof(name)
        self.solver.dt = c.Ts_clik
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(True)
        self.pos = self.solver.add_position_task(baxter.EE_FRAME, np.zeros(3))
        self.pos.configure("position", "soft", 1.0)
        self.ori = self.solver.add_orientation_task(baxter.EE_FRAME, np.eye(3))
        self.ori.configure("orientation", "soft", 1.0)
        self.reg = self.solver.add_regularization_task(c.damping ** 2)
        self._idx = np.array([self.robot.get_joint_v_offset(n) for n in baxter.JOINTS])

    def qdot(self, q, xdot) -> np.ndarray:
        """q̇ that realises the task velocity ``xdot`` (6,) over one tick, within limits."""
        import pinocchio as pin

        Ts = self.params.control.Ts_clik
        xdot = baxter.check_vector(xdot, 6, "xdot", "a 6-D task velocity")
        baxter.set_arm(self.robot, q)
        T = self.robot.get_T_world_frame(baxter.EE_FRAME)
        self.pos.target_world = T[:3, 3] + Ts * xdot[:3]
        self.ori.R_world_frame = pin.exp3(Ts * np.asarray(xdot[3:])) @ T[:3, :3]
        dq = self.solver.solve(False)
        return dq[self._idx] / Ts


# ---------------------------------------------------------------------------- CLIK + Algorithm 1
@dataclass
class ClikState:
    s: float = 0.0
    done: bool = False

    def __post_init__(self) -> None:
        _checks.nonnegative(self.s, "ClikState.s", "m")
        if not isinstance(self.done, (bool, np.bool_)):
            raise ValueError(f"ClikState.done = {self.done!r} is invalid: must be True or False")


class Clik:
    """One 100 Hz CLIK controller along a path (eq. (11)); ``backend`` "numpy" or "placo".

    ``start(path, q)`` sets s = project(p_a) and holds the current gripper orientation;
    ``tick(q, v) -> (qdot, s, done)`` projects the measured pose onto the path (monotone: s never
    goes back), then returns the joint velocity of eq. (11). ``done`` once l − s ≤ ``end_tol``;
    q̇ is then zero.
    """

    def __init__(self, params: Params = DEFAULT, backend: str = "numpy"):
        if backend not in ("numpy", "placo"):
            raise ValueError(f"backend = {backend!r} is invalid: must be 'numpy' or 'placo'")
        self.params = _checks.params(params)
        self.backend = backend
        self._placo = PlacoClik(params) if backend == "placo" else None
        self.path = None
        self.R_d = None
        self.s = 0.0
        self.done = False
        c = params.control
        _check_rho(c.rho1, c.rho2)
        _check_damping(c.damping)
        self._lam2I = c.damping ** 2 * np.eye(6)

    def start(self, path, q) -> float:
        q = baxter.check_q(q)
        self.path = _check_path(path)
        p_a, R_a, _ = _fk_jac(q)
        self.R_d = R_a.copy()
        self.s = path.project(p_a)
        self.done = path.length - self.s <= self.params.planning.end_tol
        return self.s

    def xdot(self, p_a, R_a, v: float) -> np.ndarray:
        """The bracket of eq. (11) at the current s: v(ρ1 t + ρ2 τ) v_phys + K (x − f_t(q))."""
        if self.path is None:
            raise ValueError("Clik.xdot called before Clik.start(path, q): there is no path yet")
        p_a = baxter.check_vector(p_a, 3, "p_a", "the gripper's 3-D position")
        return self._xdot(p_a, _check_R(R_a, "R_a"), v)

    def _xdot(self, p_a, R_a, v: float) -> np.ndarray:
        c = self.params.control
        path, s = self.path, self.s
        if not 0.0 <= v <= 1.0:
            _check_v(v)
        if path.__class__ is _cubic_path():
            return self._xdot_cubic(p_a, R_a, v)
        t = path.tangent(s)
        tau = path.position(min(s + v * c.v_phys * c.Ts_clik, path.length)) - p_a
        n = math.sqrt(tau @ tau)
        tau = tau / n if n >= 1e-9 else t
        out = np.empty(6)
        out[:3] = (v * c.v_phys) * (c.rho1 * t + c.rho2 * tau) + c.K * (path.position(s) - p_a)
        out[3:] = c.K * _pin().log3(self.R_d @ R_a.T)
        return out

    def _project(self, p_a: np.ndarray) -> float:
        """s of the path point nearest the gripper ``p_a``, never behind the last s (monotone).

        On an :class:`hrc.paths.CubicPath` it is warm-started from the last s (issue 29): the same
        safeguarded Newton iteration as ``path.project``, on f(s) = (p(s) - x)·p'(s) = 0 but from the
        last s instead of the best point of a 1 cm table, kept within 2 cm ahead (a tick moves the
        gripper by v_phys Ts = 4 mm at most). It lands on the same local minimum to round-off (the
        iteration stops at steps under 1e-13 m); when it settles at that bound or does not settle,
        the full projection decides. Other paths: their ``project``."""
        path, s0 = self.path, self.s
        if path.__class__ is not _cubic_path():
            return path.project(p_a, s_min=s0)
        lo, hi = s0, min(path.length, s0 + 2.0 * path._coarse_step)
        x0, x1, x2 = p_a.tolist()
        s = s0
        for _ in range(8):
            p, dp, ddp = path._eval(s, 2)
            r0, r1, r2 = p[0] - x0, p[1] - x1, p[2] - x2
            f = r0 * dp[0] + r1 * dp[1] + r2 * dp[2]
            fp = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2] + r0 * ddp[0] + r1 * ddp[1] + r2 * ddp[2]
            s_new = s - f / fp if fp > 1e-12 else (lo if f > 0 else hi)
            s_new = lo if s_new < lo else (hi if s_new > hi else s_new)
            if abs(s_new - s) < 1e-13:
                if fp > 0.0 and (s_new < hi or hi >= path.length):   # a minimum inside the window
                    return float(s_new)
                break                                     # pinned at the far end, or no minimum: look wider
            s = s_new
        return path.project(p_a, s_min=s0)

    def _xdot_cubic(self, p_a, R_a, v: float) -> np.ndarray:
        """:meth:`_xdot` on an :class:`hrc.paths.CubicPath`, in Python floats from its spline
        pieces: the same operations on each coordinate as the numpy expression there (so the same
        numbers, bit for bit) without a dozen 3-vector numpy calls (issue 29)."""
        c, path = self.params.control, self.path
        s = path._scalar(self.s)
        P, (dx, dy, dz), _ = path._eval(s, 1)
        nt = math.sqrt(dx * dx + dy * dy + dz * dz)                          # the unit tangent t
        t0, t1, t2 = dx / nt, dy / nt, dz / nt
        a0, a1, a2 = p_a.tolist()
        ahead = path._eval(path._scalar(min(s + v * c.v_phys * c.Ts_clik, path.length)), 0)[0]
        u0, u1, u2 = ahead[0] - a0, ahead[1] - a1, ahead[2] - a2             # tau, then tau / |tau|
        n = math.sqrt((u0 * u0 + u1 * u1) + u2 * u2)
        u0, u1, u2 = (u0 / n, u1 / n, u2 / n) if n >= 1e-9 else (t0, t1, t2)
        vp, r1, r2, K = v * c.v_phys, c.rho1, c.rho2, c.K
        w0, w1, w2 = _pin().log3(self.R_d @ R_a.T).tolist()
        return np.array((vp * (r1 * t0 + r2 * u0) + K * (P[0] - a0), vp * (r1 * t1 + r2 * u1) + K * (P[1] - a1),
                         vp * (r1 * t2 + r2 * u2) + K * (P[2] - a2), K * w0, K * w1, K * w2))

    def tick(self, q, v: float):
        if self.path is None:
            raise ValueError("Clik.tick called before Clik.start(path, q)")
        if type(v) is not float or not 0.0 <= v <= 1.0:
            _check_v(v)
        q = baxter.check_q(q)
        p_a, R_a, J = _fk_jac(q)
        self.s = self._project(p_a)
        self.done = self.done or self.path.length - self.s <= self.params.planning.end_tol
        if self.done:
            return np.zeros(7), self.s, True
        xd = self._xdot(p_a, R_a, v)
        if self._placo is not None:
            qd = self._placo.qdot(q, xd)
        else:
            qd = _solve(J @ J.T + self._lam2I, xd) @ J
        return qd, self.s, False


@dataclass
class MoveLog:
    """What :func:`move_robot` records at each tick (arrays, one row per tick)."""

    t: np.ndarray
    s: np.ndarray
    v: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    error: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    done: bool

    def __post_init__(self) -> None:
        if not isinstance(self.done, (bool, np.bool_)):
            raise ValueError(f"MoveLog.done = {self.done!r} is invalid: must be True or False")

    @property
    def max_error(self) -> float:
        return float(self.error.max()) if len(self.error) else 0.0


def move_robot(cell, path, v_fn, params: Params = DEFAULT, backend: str = "numpy",
               max_time: float = 30.0) -> MoveLog:
    """Algorithm 1: drive the working arm along ``path`` in ``cell`` (``hrc.cell.sim.CellSim``-like:
    ``arm_q()``, ``step(qdot)``, ``time``) with the path velocity ``v_fn(t, s)`` read each tick.

    Each 100 Hz tick: read q, project the measured gripper position onto the path (s), compute q̇ by
    eq. (11), send it. Stops when the end is reached or after ``max_time`` s. The tracking error is the
    distance from the gripper to the nearest path point.
    """
    if not all(hasattr(cell, k) for k in ("arm_q", "step", "time")):
        raise ValueError(f"cell = {cell!r:.80} is invalid: must be an hrc.cell.sim.CellSim-like (arm_q, step, time)")
    _check_path(path)
    if not callable(v_fn):
        raise ValueError(f"v_fn = {v_fn!r:.80} is invalid: must be a function v_fn(t, s) -> v in [0, 1]")
    max_time = _checks.number(max_time, "max_time", "must be a number of seconds in (0, 3600]", lambda x: 0 < x <= 3600)
    clik = Clik(params, backend)
    q = cell.arm_q()
    clik.start(path, q)
    rows = []
    t0 = cell.time
    while True:
        q = cell.arm_q()
        p_a = fk(q)[:3, 3]
        t = cell.time - t0
        v = float(v_fn(t, clik.s))
        qd, s, done = clik.tick(q, v)
        p_ref = path.position(path.project(p_a))
        rows.append((t, s, v, p_a, p_ref, float(np.linalg.norm(p_a - p_ref)), q.copy()))
        if done or t > max_time:
            sent = np.zeros(7)
            rows[-1] = rows[-1] + (sent,)
            break
        sent = cell.step(qd)
        rows[-1] = rows[-1] + (np.asarray(sent, float),)
    cols = list(zip(*rows))
    return MoveLog(t=np.array(cols[0]), s=np.array(cols[1]), v=np.array(cols[2]), p=np.array(cols[3]),
                   p_ref=np.array(cols[4]), error=np.array(cols[5]), q=np.array(cols[6]),
                   qdot=np.array(cols[7]), done=bool(done))


class KinematicCell:
    """A physics-free stand-in for ``hrc.cell.sim.CellSim`` (perfect velocity tracking, URDF velocity and
    position limits, Euler integration at T_s): for chapters and tests that need no contact."""

    def __init__(self, q=None, params: Params = DEFAULT):
        self.params = _checks.params(params)
        self.q = baxter.NEUTRAL.copy() if q is None else baxter.check_q(q).copy()
        self.time = 0.0
        self._lim = baxter.limits()

    def arm_q(self) -> np.ndarray:
        return self.q.copy()

    def ee_pos(self) -> np.ndarray:
        return fk(self.q)[:3, 3]

    def step(self, qdot_cmd, duration: float | None = None) -> np.ndarray:
        dt = self.params.control.Ts_clik if duration is None else _checks.positive(duration, "duration")
        v = self._lim["velocity"]
        qd = np.clip(baxter.check_q(qdot_cmd, "qdot_cmd"), -v, v)
        q_new = np.clip(self.q + dt * qd, self._lim["lower"], self._lim["upper"])
        qd = (q_new - self.q) / dt
        self.q = q_new
        self.time += dt
        return qd
