"""Model predictive control of the robot's path velocity: the pHRI MPC of eq. (15) and the
trust-constrained MPC of eq. (23) (Section IV-A and IV-C).

Both controllers are cvxpy problems built and compiled once, with every per-tick number a
``cvxpy.Parameter`` (disciplined parametrized programming, DPP), and re-solved at each
10 Hz MPC tick with Clarabel (``params.mpc.solver``): the package's reference formulation,
``backend="cvxpy"``.  ``backend="direct"`` solves the same problems without cvxpy's per-solve
overhead (``get_problem_data`` / ``unpack_results``, ~70 % of a cvxpy solve here): eq. (15) as
the QP of :meth:`PHRIMPC.qp` through OSQP's API, eq. (23) as a hand-built conic QP whose sparsity
pattern is fixed once (:class:`_TrustConic`) through Clarabel's API with data updates.  The
backend defaults to ``params.mpc.backend`` ("direct"); tests hold both to the same plan
(<= 1e-5), status, fallback and slack.  Clarabel runs at ``params.mpc.solver_tol`` (1e-13):
at its default 1e-8 the plans of eq. (23) are only ~1e-3 accurate (the |.| kinks of eqs.
(21)-(22) are weakly active, where an interior point converges like sqrt(tolerance)).

Reading of the paper's weighted norms.  ``||x||_Q`` is read as the quadratic penalty
``Q x^2``.  The progress gap is measured in units of ``params.mpc.S_scale``, so the cost of
eq. (15) is ``sum_k Q ((S_R(k) - S_H(k)) / S_scale)^2 + R (v(k-1) - v_bar_R)^2``, k = 1..N:
the decision ``v(0..N-1)`` drives ``S_R(1..N)`` through eq. (13), and the speed term is paired
with the input that leads to step k.

The robot model, eq. (13), is written with a per-step gain ``g(k) >= 0``::

    S_R(k+1) = S_R(k) + g(k) v(k),   g(k) = Ts v_phys / (2 r l_i)   while the robot moves,
                                      g(k) = 0                       while it picks or places.

(the path is parametrised by arc length, so ``||p'(s)|| = 1``, and the physical speed behind
``v = 1`` is ``params.control.v_phys``).  The caller fills ``g``; :func:`gain_vector` does it for
the usual case (finish the current path at full speed, pause, start the next path).

A failed solve (an exception, NaN, or any status but optimal / optimal_inaccurate, the latter
being Clarabel's reduced-tolerance solution) never returns NaN: the controller falls back to its previous plan
shifted by one step (or to ``v = 0`` if there is none) and reports ``fallback=True`` with the
solver's status.  ``fail_next`` forces one such failure (for tests of the loop).
"""
from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np

from hrc import _checks
from hrc.params import DEFAULT, Params

__all__ = [
    "MPCResult", "PHRIMPC", "TrustMPC", "progress_gain", "gain_vector", "trust_rollout",
    "trust_cost", "nonlinear_trust_solve", "sample_trust_states", "compare_with_nonlinear",
    "human_progress_toy", "closed_loop_toy",
]


# --------------------------------------------------------------------------- helpers

@dataclass(frozen=True)
class MPCResult:
    """One MPC solve: first input ``v``, all ``N`` inputs ``plan``, the solver ``status``,
    wall ``solve_time`` in seconds, whether the result is a ``fallback``, the trust ``slack``
    (0 for eq. (15)) and, for eq. (23), the ``predicted`` trajectories of the model."""

    v: float
    plan: np.ndarray
    status: str
    solve_time: float
    fallback: bool
    slack: float = 0.0
    predicted: dict = field(default_factory=dict, compare=False)


# solver statuses accepted as a solution: Clarabel says "AlmostSolved" (cvxpy: optimal_inaccurate)
# when only its reduced tolerances (~5e-5) are met, still far inside what the loop needs
_OK = ("optimal", "optimal_inaccurate")


class ForcedFailure(RuntimeError):
    """Raised inside a solve when ``fail_next`` is set (a test hook)."""


_number = _checks.number


def _horizon(x, N: int, name: str, nonneg: bool = False) -> np.ndarray:
    """A per-step input over the horizon: N finite values (one number fills all N)."""
    return _checks.vector(x, N, name, f"N = {N} values (one per step of the horizon)", nonneg=nonneg, broadcast=True)


def progress_gain(length: float, params: Params = DEFAULT) -> float:
    """The gain of eq. (13) on a path of ``length`` metres: Ts v_phys / (2 r l_i)."""
    length = _checks.positive(length, "length", "m")
    return params.control.Ts_mpc * params.control.v_phys / (2 * params.task.r * length)


def gain_vector(length: float, remaining: float, params: Params = DEFAULT, *,
                pause_left: float = 0.0, pause: float | None = None,
                next_length: float | None = None, N: int | None = None, final: bool = False) -> np.ndarray:
    """Fill the gains g(0..N-1) of eq. (13) for the horizon.

    The robot is on a path of ``length`` m with ``remaining`` m to go, possibly still pausing
    for ``pause_left`` s (a pick or place under way).  The prediction assumes full speed
    ``v_bar_R`` to the path end (the earliest arrival), then a stop of ``pause`` s (default
    ``params.task.t_pick``) with g = 0, then the next path of ``next_length`` (default the same),
    or, when ``final``, no next path (g = 0 after the stop: the robot is done). Two
    simplifications remain (chapter 04): a partial last step keeps the full gain, and the
    arrival is timed at full speed, so at lower v the predicted stop comes a little early.
    """
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r:.80} is invalid: must be an hrc.params.Params")
    c, m = params.control, params.mpc
    N = m.N if N is None else _checks.integer(N, "N", 1)
    remaining = _checks.nonnegative(remaining, "remaining", "m")
    pause_left = _checks.nonnegative(pause_left, "pause_left", "s")
    pause = params.task.t_pick if pause is None else _checks.nonnegative(pause, "pause", "s")
    g_now, g_next = progress_gain(length, params), progress_gain(next_length or length, params)
    step = c.Ts_mpc * c.v_phys * m.v_bar_R              # metres per step at full speed
    n_pause0 = int(math.ceil(pause_left / c.Ts_mpc - 1e-9))
    n_move = int(math.ceil(remaining / step - 1e-9))
    n_pause = int(math.ceil(pause / c.Ts_mpc - 1e-9))
    g = np.full(N, g_next)
    k = min(n_pause0, N)
    g[:k] = 0.0
    g[k:min(k + n_move, N)] = g_now
    k = min(k + n_move, N)
    g[k:N if final else min(k + n_pause, N)] = 0.0
    return g


def _polish_box_qp(P: np.ndarray, q: np.ndarray, x0: np.ndarray, ub: float, tol: float = 1e-6,
                   max_iter: int = 30) -> np.ndarray:
    """Refine an approximate minimiser of 1/2 x'Px + q'x, 0 <= x <= ub (P positive definite)
    by a primal-dual active-set iteration started from the bounds ``x0`` nearly touches.
    Returns the exact KKT point, or ``x0`` if the iteration does not settle."""
    x, ok = _box_qp_active_set(P, q, x0, ub, tol, max_iter)
    return x if ok else x0


def _box_qp_active_set(P: np.ndarray, q: np.ndarray, x0: np.ndarray, ub: float, tol: float = 1e-6,
                       max_iter: int = 30) -> tuple[np.ndarray, bool]:
    """Primal-dual active-set iteration for 1/2 x'Px + q'x, 0 <= x <= ub, from the bounds ``x0``
    touches; returns (x, True) at an exact KKT point, (x0, False) if it does not settle."""
    lo, hi = x0 <= tol * ub, x0 >= ub * (1 - tol)
    for _ in range(max_iter):
        free = ~(lo | hi)
        x = np.where(hi, ub, 0.0)
        if free.any():
            rhs = -(q[free] + P[np.ix_(free, ~free)] @ x[~free])
            x[free] = np.linalg.solve(P[np.ix_(free, free)], rhs)
        grad = P @ x + q
        scale = 1e-10 * (1.0 + np.max(np.abs(q)) + np.max(np.abs(P)) * ub)
        out_lo, out_hi = free & (x < 0), free & (x > ub)
        bad_lo, bad_hi = lo & (grad < -scale), hi & (grad > scale)
        if not (out_lo.any() or out_hi.any() or bad_lo.any() or bad_hi.any()):
            return np.clip(x, 0.0, ub), True
        lo = (lo & ~bad_lo) | out_lo
        hi = (hi & ~bad_hi) | out_hi
    return x0, False


class _Fallback:
    """Shared bookkeeping: previous plan, forced failures, fallback results."""

    def __init__(self, N: int, v_bar: float) -> None:
        self.N, self.v_bar = N, v_bar
        self.fail_next: bool | BaseException = False
        self._plan: np.ndarray | None = None
        self.n_fallbacks = 0

    def reset(self) -> None:
        """Forget the previous plan (start of a trial)."""
        self._plan = None

    def _check_forced(self) -> None:
        forced, self.fail_next = self.fail_next, False
        if isinstance(forced, BaseException):
            raise forced
        if forced:
            raise ForcedFailure("forced failure (fail_next)")

    def _accept(self, plan) -> np.ndarray | None:
        if plan is None:
            return None
        plan = np.asarray(plan, dtype=float).reshape(-1)
        if plan.shape != (self.N,) or not np.isfinite(plan).all():
            return None
        return np.clip(plan, 0.0, self.v_bar)

    def _fallback(self, status: str, t0: float) -> MPCResult:
        self.n_fallbacks += 1
        prev = self._accept(self._plan)
        if prev is None:
            plan = np.zeros(self.N)
        else:
            plan = np.concatenate([prev[1:], prev[-1:]])
        self._plan = plan
        return MPCResult(float(plan[0]), plan.copy(), status, time.perf_counter() - t0, True, 0.0)


SOLVERS = ("CLARABEL", "OSQP", "ECOS", "SCS")


def _check_solver(solver: str | None, default: str, backend: str) -> str:
    """The cvxpy solver to use: a name from ``SOLVERS``; the direct backend has its own and takes none."""
    if solver is None:
        return default
    if solver not in SOLVERS:
        raise ValueError(f"solver = {solver!r} is invalid: must be one of {', '.join(SOLVERS)}")
    if backend != "cvxpy":
        raise ValueError(f"solver = {solver!r} is invalid with backend = {backend!r}: only the 'cvxpy' "
                         "backend takes a solver (the direct one drives OSQP / Clarabel itself)")
    return solver


def _clarabel_tols(tol: float) -> dict:
    """Clarabel's termination tolerances from ``params.mpc.solver_tol``."""
    return {"tol_gap_abs": tol, "tol_gap_rel": tol, "tol_feas": tol, "tol_ktratio": min(1e-6, 100 * tol)}


def _solve_kwargs(solver: str, tol: float = 1e-8) -> dict:
    if solver == "CLARABEL":
        return {"solver": cp.CLARABEL, "verbose": False, **_clarabel_tols(tol)}
    if solver == "OSQP":
        # warm_start=False: cvxpy's warm path (osqp.update) fails "Problem data validation" on
        # eq. (23) and OSQP then silently re-solves the previous tick's data
        return {"solver": cp.OSQP, "verbose": False, "eps_abs": 1e-9, "eps_rel": 1e-9,
                "polish": True, "max_iter": 20000, "warm_start": False}
    return {"solver": solver, "verbose": False}


# --------------------------------------------------------------------------- eq. (15)

class _FallbackAPI:
    """The fallback hooks both MPCs share: ``fail_next`` (force a failure), ``n_fallbacks``, ``reset``."""

    @property
    def fail_next(self):
        return self._fb.fail_next

    @fail_next.setter
    def fail_next(self, value) -> None:
        self._fb.fail_next = value

    @property
    def n_fallbacks(self) -> int:
        return self._fb.n_fallbacks

    def reset(self) -> None:
        self._fb.reset()


class PHRIMPC(_FallbackAPI):
    """The pHRI MPC of eq. (15) subject to eq. (13): the robot's progress S_R follows the
    forecast human progress S_H while v stays close to v_bar_R, 0 <= v <= v_bar_R.

    ``backend="cvxpy"`` solves the DPP problem with ``params.mpc.solver``;
    ``backend="direct"`` builds the same QP in v by hand (:meth:`qp`, no N x N products) and
    solves it exactly by an active-set iteration warm-started from the previous plan, calling
    OSQP's own API (data updates only) when that does not settle; ``backend=None`` takes
    ``params.mpc.backend``.  Both backends finish with an exact active-set polish
    of the box-constrained QP (``polish=True``): an interior-point solution is only accurate
    to about sqrt(tolerance) at a weakly active bound, the polished one to round-off.
    """

    def __init__(self, params: Params = DEFAULT, backend: str | None = None, solver: str | None = None,
                 polish: bool = True) -> None:
        self.polish = polish
        backend = params.mpc.backend if backend is None else backend
        if backend not in ("cvxpy", "direct"):
            raise ValueError(f"backend must be 'cvxpy' or 'direct', got {backend!r}")
        self.params, self.backend = params, backend
        m = params.mpc
        self.N, self.v_bar = m.N, m.v_bar_R
        self.solver = _check_solver(solver, m.solver, backend)
        self.qS = m.Q / m.S_scale ** 2                       # weight on the raw progress gap
        self._fb = _Fallback(self.N, self.v_bar)
        N = self.N
        idx = np.arange(N)
        self._P2qS_C = 2.0 * self.qS * (N - np.maximum.outer(idx, idx)).astype(float)   # for :meth:`_qp`
        self._2R, self._2qS, self._2Rvb = 2.0 * m.R, 2.0 * self.qS, 2.0 * m.R * self.v_bar
        self._S0 = cp.Parameter(name="S_R0")
        self._SH = cp.Parameter(N, name="S_H")
        self._g = cp.Parameter(N, nonneg=True, name="g")
        self.v = cp.Variable(N, name="v")
        self.S_R = self._S0 + cp.cumsum(cp.multiply(self._g, self.v))       # eq. (13), S_R(1..N)
        cost = self.qS * cp.sum_squares(self.S_R - self._SH) + m.R * cp.sum_squares(self.v - self.v_bar)
        self.problem = cp.Problem(cp.Minimize(cost), [self.v >= 0, self.v <= self.v_bar])
        assert self.problem.is_dcp(dpp=True) and self.problem.is_dpp()
        self._kw = _solve_kwargs(self.solver, m.solver_tol)
        if backend == "direct":
            self._direct_setup()

    def qp(self, S_R0: float, S_H, g):
        """The QP in v of eq. (15): cost = 1/2 v'Pv + q'v + const, 0 <= v <= v_bar.

        With M[k, j] = g(j) for j <= k (lower triangle), S_R(1..N) = S_R0 + M v, so
        P = 2 (qS M'M + R I) and q = 2 (qS M'(S_R0 - S_H) - R v_bar 1).
        """
        return self._qp(*self._inputs(S_R0, S_H, g))

    def _qp(self, S_R0: float, S_H: np.ndarray, g: np.ndarray):
        """:meth:`qp` on validated inputs, with (M'M)[i, j] = g(i) g(j) (N - max(i, j)) and
        (M'x)(j) = g(j) sum_{k >= j} x(k) (no N x N products)."""
        P = self._P2qS_C * np.outer(g, g)
        P.flat[:: self.N + 1] += self._2R
        q = self._2qS * g * np.cumsum((S_R0 - S_H)[::-1])[::-1] - self._2Rvb
        return P, q

    def _direct_setup(self) -> None:
        import osqp
        from scipy import sparse

        N = self.N
        iu = np.triu_indices(N)
        order = np.lexsort((iu[0], iu[1]))                   # CSC (column-major) order of the triangle
        self._ord = (iu[0][order], iu[1][order])
        P0 = sparse.csc_matrix((np.ones(len(iu[0])), (iu[0], iu[1])), shape=(N, N))
        P0.sort_indices()
        self._Pcsc = P0                                      # full upper triangle: structure fixed
        self._osqp_mod, self._osqp = osqp, None
        self._A = sparse.eye(N, format="csc")
        self._lu = (np.zeros(N), np.full(N, self.v_bar))

    def _solve_direct(self, S_R0, S_H, g) -> tuple[np.ndarray | None, str]:
        """The QP of :meth:`qp` solved exactly by the active-set iteration warm-started from the
        previous plan shifted by one step (the active set rarely changes between ticks); when it
        does not settle, OSQP's own API (set up once, then P's values and q updated; warm start)
        followed by the same active-set polish."""
        P, q = self._qp(S_R0, S_H, g)
        prev = self._fb._plan
        if prev is not None and len(prev) == self.N:
            x, ok = _box_qp_active_set(P, q, np.concatenate([prev[1:], prev[-1:]]), self.v_bar)
            if ok:
                return x, "optimal"
        Pdata = P[self._ord]
        if self._osqp is None:
            Pm = self._Pcsc.copy()
            Pm.data = Pdata
            self._osqp = self._osqp_mod.OSQP()
            self._osqp.setup(Pm, q, self._A, *self._lu, verbose=False, polish=False, eps_abs=1e-7,
                             eps_rel=1e-7, max_iter=4000, warm_starting=True)
        else:
            self._osqp.update(Px=Pdata, q=q)
        res = self._osqp.solve(raise_error=False)
        status = str(res.info.status)
        status = {"solved": "optimal", "solved inaccurate": "optimal_inaccurate"}.get(status, status)
        return _polish_box_qp(P, q, np.asarray(res.x, dtype=float), self.v_bar), status

    def _inputs(self, S_R0, S_H, g):
        return (_number(S_R0, "S_R0"), _horizon(S_H, self.N, "S_H"), _horizon(g, self.N, "g", nonneg=True))

    def solve(self, S_R0: float, S_H, g) -> MPCResult:
        """Solve eq. (15) from robot progress ``S_R0`` for the human forecast ``S_H`` =
        S_H(1..N) and the gains ``g`` = g(0..N-1) of eq. (13)."""
        S_R0, S_H, g = self._inputs(S_R0, S_H, g)
        t0 = time.perf_counter()
        try:
            self._fb._check_forced()
            if self.backend == "direct":
                plan, status = self._solve_direct(S_R0, S_H, g)
            else:
                self._S0.value, self._SH.value, self._g.value = S_R0, S_H, g
                self.problem.solve(**self._kw)
                plan, status = self.v.value, self.problem.status
                if self.polish and plan is not None and np.isfinite(plan).all():
                    plan = _polish_box_qp(*self._qp(S_R0, S_H, g), np.asarray(plan, dtype=float), self.v_bar)
        except Exception as exc:                               # noqa: BLE001 - any solver failure falls back
            return self._fb._fallback(f"error: {type(exc).__name__}: {exc}", t0)
        plan = self._fb._accept(plan)
        if status not in _OK or plan is None:
            return self._fb._fallback(str(status) if plan is not None else f"{status} (no finite solution)", t0)
        self._fb._plan = plan
        return MPCResult(float(plan[0]), plan.copy(), status, time.perf_counter() - t0, False, 0.0)


# --------------------------------------------------------------------------- eq. (23)

def _default_v_ref() -> Callable:
    from hrc import trust

    return trust.v_ref


def _vref_eval(v_ref: Callable, S: np.ndarray) -> np.ndarray:
    S = np.asarray(S, dtype=float)
    try:
        out = np.asarray(v_ref(S), dtype=float)
        if out.shape == S.shape:
            return out
    except Exception:                                          # noqa: BLE001 - scalar-only v_ref
        pass
    return np.array([float(v_ref(float(s))) for s in S.ravel()]).reshape(S.shape)


def _vref_lin(v_ref: Callable, S: np.ndarray, slope_fn: Callable | None = None, h: float = 1e-5):
    """v_ref and its slope at S (``slope_fn``, else central differences: v_ref is smooth)."""
    val = _vref_eval(v_ref, S)
    if slope_fn is not None:
        return val, _vref_eval(slope_fn, S)
    slope = (_vref_eval(v_ref, S + h) - _vref_eval(v_ref, S - h)) / (2 * h)
    return val, slope


_BOX = 10.0
"""Bound on the auxiliary variables of the trust MPC, far outside any value they can take."""


def held_P_R(g) -> np.ndarray:
    """Steps k of the horizon where P_R(k+1) = P_R(k): the robot does not move along its path
    (g(k) = 0 in eq. (13): picking, placing or done), as in the trust simulator."""
    return np.asarray(g, dtype=float) == 0.0


def _abs(x, delta):
    return np.abs(x) if delta is None else np.sqrt(x * x + delta * delta) - delta


def _pos(x, delta):
    return np.maximum(x, 0.0) if delta is None else 0.5 * (x + np.sqrt(x * x + delta * delta) - delta)


def trust_rollout(v, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g, *, params: Params = DEFAULT,
                  v_ref: Callable | None = None, delta: float | None = None) -> dict:
    """Simulate the model of eq. (23) for inputs v(0..N-1): eq. (13) for S_R, eqs. (21)–(22) for
    P_H, P_R and eq. (20) for T.  Returns arrays S_R(0..N), P_R(0..N), P_H(0..N), T(0..N).

    Timing: P(k+1) uses S(k) and v(k); T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1). Where the
    robot is predicted not to move along its path (g(k) = 0: a pick, a place, or done) P_R is held,
    P_R(k+1) = P_R(k), exactly as :class:`hrc.trust.TrustState` holds it.
    ``delta`` smooths |x| as sqrt(x^2 + delta^2) - delta and max(x, 0) likewise (None: exact).
    ``vh`` is the forecast hand speed along the reference line, m/s, for k = 0..N-1.
    """
    v_ref = v_ref or _default_v_ref()
    tp, m = params.trust, params.mpc
    v = np.asarray(v, dtype=float)
    S_Hf = np.concatenate([[S_H0], np.asarray(S_H, dtype=float)])
    S_R = S_R0 + np.concatenate([[0.0], np.cumsum(np.asarray(g) * v)])
    d = S_R[:-1] - S_Hf[:-1]
    P_R = np.concatenate([[P_R0], tp.P_R_bar - tp.w3 * _abs(d, delta)
                          - tp.w4 * _abs(v / m.v_bar_R - _vref_eval(v_ref, S_R[:-1]), delta)])
    for k in np.flatnonzero(held_P_R(g)):               # as TrustState: P_R held while picking/placing
        P_R[k + 1] = P_R[k]
    P_H = np.concatenate([[P_H0], tp.P_H_bar - tp.w1 * _pos(d, delta)
                          - tp.w2 * _abs(np.asarray(vh) / tp.v_H_bar - _vref_eval(v_ref, S_Hf[:-1]), delta)])
    T = np.empty(len(v) + 1)
    T[0] = T0
    for k in range(1, len(v) + 1):
        T[k] = a * T[k - 1] + b * P_R[k - 1] + c * P_H[k - 1]
    return {"S_R": S_R, "S_H": S_Hf, "P_R": P_R, "P_H": P_H, "T": T}


def trust_cost(v, roll: dict, params: Params = DEFAULT, slack: float = 0.0) -> float:
    """The cost of eq. (23) for inputs v and their rollout (same quadratic reading as eq. (15)),
    plus the exact penalty ``slack_penalty * slack`` of the soft trust constraint."""
    m = params.mpc
    gap = roll["S_R"][1:] - roll["S_H"][1:]
    return float(m.Q / m.S_scale ** 2 * np.sum(gap ** 2) + m.R * np.sum((np.asarray(v) - m.v_bar_R) ** 2)
                 + m.W * np.sum(np.maximum(m.T_bar - roll["T"][1:], 0.0) ** 2) + m.slack_penalty * slack)


_CLARABEL_STATUS = {
    "Solved": "optimal", "AlmostSolved": "optimal_inaccurate", "PrimalInfeasible": "infeasible",
    "DualInfeasible": "unbounded", "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "AlmostDualInfeasible": "unbounded_inaccurate", "MaxIterations": "user_limit", "MaxTime": "user_limit",
    "NumericalError": "solver_error", "InsufficientProgress": "solver_error",
}


class _TrustConic:
    """One convex pass of eq. (23) written by hand as the QP Clarabel takes directly:
    min 1/2 x'Px + q'x  s.t.  A x + s = b,  s in {0}^n_eq x R+^n_in.

    Same convexification as the cvxpy problem of :class:`TrustMPC`, with the |.| and max(., 0)
    terms as epigraph variables.  x stacks v(0..N-1), S_R(0..N), T(1..N), sigma, P_R(1..N-1),
    P_H(1..N-1), u >= |S_R - S_H|, z >= |v/v_bar - v_ref lin|, p >= max(S_R - S_H, 0) (k = 0..N-2)
    y >= max(T_bar - T, 0) (N) and the residuals e, w (N each).  The sparsity pattern is fixed at construction; a tick only
    rewrites the numbers that depend on it: g, the tangent slope of v_ref, a, b, c in A and the
    state, forecast and tangent offsets in b (P and q are constant: the cost is written in the
    residual variables e = S_R - S_H and w = v - v_bar).
    """

    def __init__(self, params: Params) -> None:
        from scipy import sparse

        m, tp = params.mpc, params.trust
        N = self.N = m.N
        n1 = max(N - 1, 0)
        vb = m.v_bar_R
        qS = m.Q / m.S_scale ** 2
        sizes = [("v", N), ("S", N + 1), ("T", N), ("sig", 1), ("PR", n1), ("PH", n1),
                 ("u", n1), ("z", n1), ("p", n1), ("y", N), ("e", N), ("w", N)]
        off, o = {}, 0
        for name, n in sizes:
            off[name] = o
            o += n
        self.off, self.n = off, o
        ix = lambda name, k: off[name] + k                     # noqa: E731
        rows, cols, vals, bvals = [], [], [], []
        slots: dict[str, list[int]] = {}                        # entries of A rewritten each tick
        bslots: dict[str, list[int]] = {}                       # entries of b rewritten each tick
        r = [0]

        def row(entries, bv=0.0, bslot=None):
            for c, val, slot in entries:
                if slot is not None:
                    slots.setdefault(slot, []).append(len(vals))
                rows.append(r[0])
                cols.append(c)
                vals.append(val)
            if bslot is not None:
                bslots.setdefault(bslot, []).append(r[0])
            bvals.append(bv)
            r[0] += 1

        # zero cone: S(0) = S_R0; S(k+1) - S(k) - g(k) v(k) = 0 (eq. 13); T(1) = a T0 + b P_R0 + c P_H0
        row([(ix("S", 0), 1.0, None)], bslot="S_R0")
        for k in range(N):
            row([(ix("S", k + 1), 1.0, None), (ix("S", k), -1.0, None), (ix("v", k), 0.0, "g")])
        row([(ix("T", 0), 1.0, None)], bslot="T1")
        # the cost's residuals as variables, so the objective carries no large cancelling linear
        # term (Clarabel's relative gap then measures the true cost): e = S_R(1..N) - S_H(1..N),
        # w = v - v_bar
        for k in range(N):
            row([(ix("e", k), 1.0, None), (ix("S", k + 1), -1.0, None)], bslot="-SH")
        for k in range(N):
            row([(ix("w", k), 1.0, None), (ix("v", k), -1.0, None)], -vb)
        self.n_eq = r[0]
        # nonnegative cone (A x <= b)
        for k in range(N):
            row([(ix("v", k), -1.0, None)])
            row([(ix("v", k), 1.0, None)], vb)
            row([(ix("T", k), -1.0, None), (ix("sig", 0), -1.0, None)], -m.T_min)     # T >= T_min - sigma
            row([(ix("y", k), -1.0, None), (ix("T", k), -1.0, None)], -m.T_bar)       # y >= T_bar - T
            row([(ix("y", k), -1.0, None)])                                           # y >= 0
        row([(ix("sig", 0), -1.0, None)])
        for k in range(n1):
            S_k, v_k = ix("S", k), ix("v", k)
            row([(S_k, 1.0, None), (ix("u", k), -1.0, None)], bslot="SH+")           # u >= d
            row([(S_k, -1.0, None), (ix("u", k), -1.0, None)], bslot="SH-")          # u >= -d
            row([(v_k, 1.0 / vb, None), (S_k, 0.0, "-vr1"), (ix("z", k), -1.0, None)], bslot="vr0+")
            row([(v_k, -1.0 / vb, None), (S_k, 0.0, "+vr1"), (ix("z", k), -1.0, None)], bslot="vr0-")
            row([(S_k, 1.0, None), (ix("p", k), -1.0, None)], bslot="SH+")           # p >= d
            row([(ix("p", k), -1.0, None)])                                           # p >= 0
            held = [(ix("PR", k - 1), 0.0, "-hold")] if k else []                     # P_R held at g = 0
            row([(ix("PR", k), 1.0, None), *held, (ix("u", k), tp.w3, "w3keep"), (ix("z", k), tp.w4, "w4keep")],
                tp.P_R_bar, bslot="PR")                                               # eq. (22)
            row([(ix("PH", k), 1.0, None), (ix("p", k), tp.w1, None)], bslot="PH")    # eq. (21)
            row([(ix("T", k + 1), 1.0, None), (ix("T", k), 0.0, "-a"), (ix("PR", k), 0.0, "-b"),
                 (ix("PH", k), 0.0, "-c")])                                           # eq. (20)
            # boxes far outside any reachable value: while P_R is held no term pins the epigraph
            # variables u, z, and an interior point method needs a bounded optimal set
            row([(ix("u", k), 1.0, None)], _BOX)
            row([(ix("z", k), 1.0, None)], _BOX)
        self.n_in = r[0] - self.n_eq
        rows, cols, vals = np.array(rows), np.array(cols), np.array(vals, dtype=float)
        order = np.lexsort((rows, cols))                        # CSC order: by column, then row
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        self._A = sparse.csc_matrix((vals[order], (rows[order], cols[order])), shape=(r[0], o))
        self._A.sort_indices()
        # the csc constructor keeps the COO order when it is already sorted, duplicates absent
        assert self._A.nnz == len(vals) and np.array_equal(self._A.indices, rows[order])
        self._Adata = self._A.data.copy()
        self._slot = {k: inv[np.array(v)] for k, v in slots.items()}
        self._b0 = np.array(bvals, dtype=float)
        self._bslot = {k: np.array(v) for k, v in bslots.items()}
        self._b = self._b0.copy()
        # cost (constant): qS e^2 + R w^2 + W y^2 + slack_penalty sigma
        diag = np.zeros(o)
        diag[off["e"]: off["e"] + N] = 2 * qS
        diag[off["w"]: off["w"] + N] = 2 * m.R
        diag[off["y"]: off["y"] + N] = 2 * m.W
        self._P = sparse.diags(diag, format="csc")
        self._q0 = np.zeros(o)
        self._q0[off["sig"]] = m.slack_penalty
        self._qS, self._P_H_bar, self._w2 = qS, tp.P_H_bar, tp.w2
        self._P_R_bar, self._w3, self._w4 = tp.P_R_bar, tp.w3, tp.w4
        self._q = self._q0.copy()
        import clarabel

        self._clarabel = clarabel
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False                              # keep the pattern: data updates allowed
        for k, val in _clarabel_tols(m.solver_tol).items():
            setattr(st, k, val)
        self._settings = st
        self._cones = [clarabel.ZeroConeT(self.n_eq), clarabel.NonnegativeConeT(self.n_in)]
        self._solver = None

    def set_tick(self, S_R0, S_Hf, g, T1, a, b, c, hum, P_R0) -> None:
        """The numbers fixed for the whole tick (all SCP passes)."""
        n1 = max(self.N - 1, 0)
        A, sl, bb, bs = self._Adata, self._slot, self._b, self._bslot
        A[sl["g"]] = -g
        if n1:
            A[sl["-a"]], A[sl["-b"]], A[sl["-c"]] = -a, -b, -c
            hold = held_P_R(g)[:n1].astype(float)
            keep = 1.0 - hold
            if n1 > 1:
                A[sl["-hold"]] = -hold[1:]
            A[sl["w3keep"]], A[sl["w4keep"]] = self._w3 * keep, self._w4 * keep
            bb[bs["PR"]] = keep * self._P_R_bar
            bb[bs["PR"][0]] += hold[0] * P_R0
            sh = S_Hf[:n1]
            bb[bs["SH+"]] = np.repeat(sh, 2)                     # rows u >= d and p >= d, per k
            bb[bs["SH-"]] = -sh
            bb[bs["PH"]] = self._P_H_bar - self._w2 * hum
        bb[bs["S_R0"]] = S_R0
        bb[bs["T1"]] = T1
        bb[bs["-SH"]] = -S_Hf[1:]

    def set_tangent(self, vr0, vr1) -> None:
        """The tangent of v_ref(S_R) of this SCP pass: v_ref ~ vr0 + vr1 S_R."""
        if self.N > 1:
            self._Adata[self._slot["-vr1"]] = -vr1
            self._Adata[self._slot["+vr1"]] = vr1
            self._b[self._bslot["vr0+"]] = vr0
            self._b[self._bslot["vr0-"]] = -vr0

    def solve(self):
        """Solve with Clarabel's own API; returns (status, x or None)."""
        A = self._A
        A.data[:] = self._Adata
        if self._solver is None:
            self._solver = self._clarabel.DefaultSolver(self._P, self._q, A, self._b, self._cones, self._settings)
        else:
            self._solver.update(b=self._b, A=self._Adata)
        sol = self._solver.solve()
        status = _CLARABEL_STATUS.get(str(sol.status), str(sol.status))
        x = np.asarray(sol.x, dtype=float)
        return status, (x if x.shape == (self.n,) and np.isfinite(x).all() else None)


class TrustMPC(_FallbackAPI):
    """The trust-constrained MPC of eq. (23) subject to eqs. (13), (14), (20)–(22) and
    T(i) >= T_min, convexified and solved by sequential convex programming.

    Convexification (a, b, c >= 0):

    * P_R(k+1) = P_R_bar - w3 |S_R(k) - S_H(k)| - w4 |v(k)/v_bar_R - v_ref(S_R(k))| is concave
      once v_ref(S_R) is replaced by its tangent along the previous plan (affine in S_R);
    * P_H(k+1) = P_H_bar - w1 max(S_R(k) - S_H(k), 0) - w2 |v_h(k)/v_bar_H - v_ref(S_H(k))| is
      concave in S_R (the second term depends on the forecast only);
    * T(k) = a T(k-1) + b P_R(k-1) + c P_H(k-1) is a nonnegative combination of concave
      functions, hence concave: T >= T_min is convex.  T, P_R, P_H enter as hypograph variables
      (T(k+1) <= a T(k) + b P_R(k) + c P_H(k), P <= its concave expression); since the cost
      decreases in T and a, b, c >= 0, the bounds are tight where they matter, and a hypograph
      T that meets T_min implies the true T does.
    * the trust term W (T_bar - T)^2 is written W pos(T_bar - T)^2: convex and nonincreasing.
    * soft constraint T >= T_min - sigma, sigma >= 0, with the exact penalty slack_penalty sigma.

    ``v_ref`` defaults to :func:`hrc.trust.v_ref` (slope :func:`hrc.trust.v_ref_slope`); another
    smooth callable may be passed (its slope is then taken by central differences).

    ``backend="cvxpy"`` solves each SCP pass as the cvxpy DPP problem (``self.problem``, always
    built: it is the formulation the chapters show); ``backend="direct"`` solves the identical
    convex pass through Clarabel's own API (:class:`_TrustConic`); ``None`` takes
    ``params.mpc.backend``.
    """

    def __init__(self, params: Params = DEFAULT, v_ref: Callable | None = None, solver: str | None = None,
                 v_ref_slope: Callable | None = None, backend: str | None = None) -> None:
        backend = params.mpc.backend if backend is None else backend
        if backend not in ("cvxpy", "direct"):
            raise ValueError(f"backend must be 'cvxpy' or 'direct', got {backend!r}")
        self.params, self.backend = params, backend
        if v_ref is None and v_ref_slope is None:
            from hrc import trust

            v_ref, v_ref_slope = trust.v_ref, trust.v_ref_slope
        self._v_ref_slope = v_ref_slope
        m, tp = params.mpc, params.trust
        self.N, self.v_bar = N, vb = m.N, m.v_bar_R
        self.solver = _check_solver(solver, m.solver, backend)
        if not callable(v_ref):
            raise ValueError(f"v_ref = {v_ref!r} is invalid: must be a function of the progress S")
        self._v_ref = v_ref
        self._fb = _Fallback(N, vb)
        self.qS = m.Q / m.S_scale ** 2
        n1 = max(N - 1, 0)
        P = {name: cp.Parameter(**kw, name=name) for name, kw in {
            "S_R0": {}, "S_H": {"shape": N + 1}, "g": {"shape": N, "nonneg": True},
            "hum": {"shape": n1, "nonneg": True} if n1 else None,
            "vr0": {"shape": n1} if n1 else None, "vr1": {"shape": n1} if n1 else None,
            "T1": {}, "a": {"nonneg": True}, "b": {"nonneg": True}, "c": {"nonneg": True},
            "hold": {"shape": n1, "nonneg": True} if n1 else None, "keep": {"shape": n1, "nonneg": True} if n1 else None,
            "PR0h": {}}.items()
            if kw is not None}
        self._par = P
        self.v = v = cp.Variable(N, name="v")
        self.S_R = S = cp.Variable(N + 1, name="S_R")             # S_R(0..N)
        self.T = T = cp.Variable(N, name="T")                     # T(1..N)
        self.sigma = sigma = cp.Variable(nonneg=True, name="sigma")
        cons = [v >= 0, v <= vb, S[0] == P["S_R0"], S[1:] == S[:-1] + cp.multiply(P["g"], v),   # eq. (13)
                T[0] == P["T1"], T >= m.T_min - sigma]
        if n1:
            self.P_R = PR = cp.Variable(n1, name="P_R")           # P_R(1..N-1)
            self.P_H = PH = cp.Variable(n1, name="P_H")           # P_H(1..N-1)
            d = S[:n1] - P["S_H"][:n1]
            PR0 = cp.reshape(P["PR0h"], (1,), order="C")
            PR_prev = cp.hstack([PR0, cp.multiply(P["hold"][1:], PR[:-1])]) if n1 > 1 else PR0
            U, Z = cp.Variable(n1, name="abs_gap"), cp.Variable(n1, name="abs_speed")   # epigraphs of |.|
            cons += [
                U >= cp.abs(d), Z >= cp.abs(v[:n1] / vb - P["vr0"] - cp.multiply(P["vr1"], S[:n1])),
                U <= _BOX, Z <= _BOX,                                                 # as in _TrustConic
                PR <= PR_prev + cp.multiply(P["keep"], tp.P_R_bar - tp.w3 * U - tp.w4 * Z),   # eq. (22), held at g = 0
                PH <= tp.P_H_bar - tp.w1 * cp.pos(d) - tp.w2 * P["hum"],                       # eq. (21)
                T[1:] <= P["a"] * T[:-1] + P["b"] * PR + P["c"] * PH,                          # eq. (20)
            ]
        cost = (self.qS * cp.sum_squares(S[1:] - P["S_H"][1:]) + m.R * cp.sum_squares(v - vb)
                + m.W * cp.sum(cp.square(cp.pos(m.T_bar - T))) + m.slack_penalty * sigma)
        self.problem = cp.Problem(cp.Minimize(cost), cons)
        assert self.problem.is_dcp(dpp=True) and self.problem.is_dpp()
        self._kw = _solve_kwargs(self.solver, m.solver_tol)
        self._conic = _TrustConic(params) if backend == "direct" else None

    @property
    def v_ref(self) -> Callable:
        if self._v_ref is None:
            self._v_ref = _default_v_ref()
        return self._v_ref

    def _set_tick(self, x: dict, S_Hf: np.ndarray, T1: float, hum: np.ndarray) -> None:
        """Load the numbers fixed for the whole tick into the backend."""
        if self._conic is not None:
            self._conic.set_tick(x["S_R0"], S_Hf, x["g"], T1, x["a"], x["b"], x["c"], hum, x["P_R0"])
            return
        P = self._par
        P["S_R0"].value, P["S_H"].value, P["g"].value, P["T1"].value = x["S_R0"], S_Hf, x["g"], T1
        P["a"].value, P["b"].value, P["c"].value = x["a"], x["b"], x["c"]
        hold = held_P_R(x["g"])
        P["PR0h"].value = x["P_R0"] if hold[0] else 0.0
        if self.N > 1:
            P["hum"].value = hum
            P["hold"].value = hold[:self.N - 1].astype(float)
            P["keep"].value = 1.0 - P["hold"].value

    def _pass(self, vr0: np.ndarray, vr1: np.ndarray):
        """One convex SCP pass with the tangent v_ref ~ vr0 + vr1 S_R: (status, v, S_R, sigma)."""
        if self._conic is not None:
            cz = self._conic
            cz.set_tangent(vr0, vr1)
            status, xs = cz.solve()
            if xs is None:
                return status, None, None, 0.0
            o, N = cz.off, self.N
            return status, xs[o["v"]: o["v"] + N], xs[o["S"]: o["S"] + N + 1], xs[o["sig"]]
        if self.N > 1:
            self._par["vr0"].value, self._par["vr1"].value = vr0, vr1
        with warnings.catch_warnings():      # "may be inaccurate": the status says so already
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            self.problem.solve(**self._kw)
        plan = self.v.value
        if plan is None:
            return self.problem.status, None, None, 0.0
        return self.problem.status, plan, self.S_R.value, self.sigma.value

    def _inputs(self, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g):
        N = self.N
        out = dict(S_R0=_number(S_R0, "S_R0"), S_H0=_number(S_H0, "S_H0"), S_H=_horizon(S_H, N, "S_H"),
                   vh=_horizon(vh, N, "vh"), T0=_number(T0, "T0"), P_R0=_number(P_R0, "P_R0"),
                   P_H0=_number(P_H0, "P_H0"), a=_number(a, "a"), b=_number(b, "b"), c=_number(c, "c"),
                   g=_horizon(g, N, "g", nonneg=True))
        for n in ("a", "b", "c"):
            if out[n] < 0:
                raise ValueError(f"{n} must be >= 0 for the convexified trust constraint, got {out[n]}")
        return out

    def solve(self, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g) -> MPCResult:
        """Solve eq. (23) from the current state.

        ``S_R0``, ``S_H0``: progress now; ``S_H``: forecast S_H(1..N); ``vh``: forecast hand
        speed along the reference line (m/s) for k = 0..N-1; ``T0``, ``P_R0``, ``P_H0``: the last
        trust and performances; ``a, b, c >= 0``: the participant's trust coefficients (eq. 20);
        ``g``: the gains of eq. (13).  Runs ``params.mpc.scp_iters`` convex passes, each
        linearising v_ref(S_R) along the plan of the pass before (first pass: the previous
        tick's plan shifted, else full speed).  ``slack > 0`` reports an active soft constraint.
        """
        x = self._inputs(S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g)
        m, tp, N = self.params.mpc, self.params.trust, self.N
        t0 = time.perf_counter()
        try:
            self._fb._check_forced()
            S_Hf = np.concatenate([[x["S_H0"]], x["S_H"]])
            T1 = x["a"] * x["T0"] + x["b"] * x["P_R0"] + x["c"] * x["P_H0"]
            prev = self._fb._accept(self._fb._plan)
            guess = np.concatenate([prev[1:], prev[-1:]]) if prev is not None else np.full(N, self.v_bar)
            S_bar = x["S_R0"] + np.concatenate([[0.0], np.cumsum(x["g"] * guess)])[:N]
            hum = (np.abs(x["vh"][:N - 1] / tp.v_H_bar - _vref_eval(self.v_ref, S_Hf[:N - 1]))
                   if N > 1 else np.zeros(0))
            self._set_tick(x, S_Hf, T1, hum)
            status, plan, sigma = "not solved", None, 0.0
            for _ in range(m.scp_iters):
                if N > 1:
                    val, slope = _vref_lin(self.v_ref, S_bar[:N - 1], self._v_ref_slope)
                    vr0, vr1 = val - slope * S_bar[:N - 1], slope
                else:
                    vr0 = vr1 = np.zeros(0)
                status, plan, S_all, sigma = self._pass(vr0, vr1)
                if status not in _OK or plan is None:
                    break
                S_new = np.asarray(S_all)[:N]
                done = np.max(np.abs(S_new - S_bar)) < 1e-6      # tangent point settled
                S_bar = S_new
                if done:
                    break
        except Exception as exc:                               # noqa: BLE001
            return self._fb._fallback(f"error: {type(exc).__name__}: {exc}", t0)
        plan = self._fb._accept(plan)
        if status not in _OK or plan is None:
            return self._fb._fallback(str(status) if plan is not None else f"{status} (no finite solution)", t0)
        self._fb._plan = plan
        sigma = float(sigma)
        sigma = sigma if sigma > 1e-7 else 0.0
        roll = trust_rollout(plan, x["S_R0"], x["S_H0"], x["S_H"], x["vh"], x["T0"], x["P_R0"], x["P_H0"],
                             x["a"], x["b"], x["c"], x["g"], params=self.params, v_ref=self.v_ref)
        return MPCResult(float(plan[0]), plan.copy(), status, time.perf_counter() - t0, False, sigma, roll)


# --------------------------------------------------------------------------- nonlinear reference

def nonlinear_trust_solve(state: dict, params: Params = DEFAULT, v_ref: Callable | None = None,
                          delta: float = 1e-4, x0s=None) -> dict:
    """Reference solve of the original eq. (23) with scipy's SLSQP on the smoothed model.

    Decision (v(0..N-1), sigma): the same soft constraint T(k) >= T_min - sigma (k = 1..N),
    sigma >= 0 with the same exact penalty, so both solvers face the same problem.  |x| and
    max(x, 0) are smoothed with ``delta`` (see :func:`trust_rollout`); v_ref is used exactly.
    Multi-start from each of ``x0s`` (default: full speed and half speed); best is kept.
    """
    from scipy.optimize import minimize

    v_ref = v_ref or _default_v_ref()
    m = params.mpc
    N = len(state["S_H"])
    keys = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")
    args = [state[k] for k in keys]

    def roll(z):
        return trust_rollout(z[:N], *args, params=params, v_ref=v_ref, delta=delta)

    def fun(z):
        return trust_cost(z[:N], roll(z), params, slack=z[N])

    def con(z):
        return roll(z)["T"][1:] - (m.T_min - z[N])

    bounds = [(0.0, m.v_bar_R)] * N + [(0.0, None)]
    starts = x0s if x0s is not None else [np.full(N, m.v_bar_R), np.full(N, 0.5 * m.v_bar_R)]
    best, t0 = None, time.perf_counter()
    for x0 in starts:
        r0 = roll(np.concatenate([x0, [0.0]]))
        z0 = np.concatenate([x0, [max(0.0, float(np.max(m.T_min - r0["T"][1:])))]])
        res = minimize(fun, z0, method="SLSQP", bounds=bounds, constraints=[{"type": "ineq", "fun": con}],
                       options={"maxiter": 300, "ftol": 1e-10})
        z = np.clip(res.x, [b[0] for b in bounds], [b[1] if b[1] is not None else np.inf for b in bounds])
        if best is None or fun(z) < best[1]:
            best = (z, fun(z), res)
    z, _, res = best
    return {"v": z[:N], "slack": float(z[N]), "success": bool(res.success), "message": res.message,
            "time": time.perf_counter() - t0}


def sample_trust_states(n: int, rng: np.random.Generator, params: Params = DEFAULT) -> list[dict]:
    """``n`` random states of the trust MPC: progress gap, human pace, trust, performances,
    trust coefficients with a + b + c = 1, and gains with a pick/place pause in the horizon."""
    if not isinstance(rng, np.random.Generator):
        raise ValueError("rng must be a numpy.random.Generator")
    N, c = params.mpc.N, params.control
    l_h = 0.5                                             # metres: a typical human reference line
    out = []
    for _ in range(n):
        S_R0 = rng.uniform(0.0, 2.5)
        S_H0 = max(0.0, S_R0 + rng.uniform(-0.3, 0.3))
        rate = rng.uniform(0.0, 0.04)                     # human progress per MPC step
        S_H = S_H0 + rate * np.arange(1, N + 1)
        vh = np.full(N, rate * 2 * params.task.h * l_h / c.Ts_mpc) * rng.uniform(0.8, 1.2, N)
        a = rng.uniform(0.5, 0.9)
        u = rng.uniform()
        length = rng.uniform(0.6, 1.0)
        g = gain_vector(length, rng.uniform(0.0, length), params, pause_left=rng.choice([0.0, 0.0, 0.5]), N=N)
        out.append(dict(S_R0=S_R0, S_H0=S_H0, S_H=S_H, vh=vh, T0=rng.uniform(0.3, 1.0),
                        P_R0=rng.uniform(0.4, 1.0), P_H0=rng.uniform(0.4, 1.0),
                        a=a, b=(1 - a) * u, c=(1 - a) * (1 - u), g=g))
    return out


def compare_with_nonlinear(n_states: int = 100, seed: int = 0, params: Params = DEFAULT,
                           v_ref: Callable | None = None, delta: float = 1e-4):
    """Convexified SCP solve (:class:`TrustMPC`) against the SLSQP reference at ``n_states``
    sampled states.  Both solutions are scored on the exact (unsmoothed) model of eq. (23):
    ``J_*`` the cost including the slack penalty, ``viol_*`` the largest violation of
    T(k) >= T_min, ``gap`` = J_cvx - J_nlp and ``rel_gap`` = gap / max(|J_nlp|, 1e-9).
    Returns a pandas DataFrame, one row per state."""
    import pandas as pd

    rng = np.random.default_rng(seed)
    mpc = TrustMPC(params, v_ref=v_ref)
    v_ref = mpc.v_ref
    keys = ("S_R0", "S_H0", "S_H", "vh", "T0", "P_R0", "P_H0", "a", "b", "c", "g")
    rows = []
    for i, st in enumerate(sample_trust_states(n_states, rng, params)):
        mpc.reset()
        res = mpc.solve(**st)
        nl = nonlinear_trust_solve(st, params, v_ref, delta, x0s=[np.full(mpc.N, mpc.v_bar), res.plan])
        row = {"state": i, "T0": st["T0"], "gap_S0": st["S_R0"] - st["S_H0"]}
        for tag, v, _slack, t in (("cvx", res.plan, res.slack, res.solve_time), ("nlp", nl["v"], nl["slack"], nl["time"])):
            r = trust_rollout(v, *[st[k] for k in keys], params=params, v_ref=v_ref)
            viol = float(max(0.0, np.max(params.mpc.T_min - r["T"][1:])))
            row[f"J_{tag}"] = trust_cost(v, r, params, slack=viol)
            row[f"viol_{tag}"] = viol
            row[f"time_{tag}"] = t
            row[f"v0_{tag}"] = float(v[0])
        row["fallback_cvx"] = res.fallback
        row["success_nlp"] = nl["success"]
        row["gap"] = row["J_cvx"] - row["J_nlp"]
        row["rel_gap"] = row["gap"] / max(abs(row["J_nlp"]), 1e-9)
        rows.append(row)
    return pd.DataFrame(rows)


# --------------------------------------------------------------------------- teaching toy

def human_progress_toy(n_steps: int, rate: float = 0.006, pause: int = 20) -> np.ndarray:
    """A scripted human progress S_H(k), k = 0..n_steps: reach at ``rate`` per step for half a
    product (0.5), pause ``pause`` steps (assembly / fetching), and repeat."""
    S, out, moving, left = 0.0, [0.0], True, int(round(0.5 / rate))
    while len(out) <= n_steps:
        if moving:
            S += rate
        left -= 1
        if left == 0:
            moving, left = (False, pause) if moving else (True, int(round(0.5 / rate)))
        out.append(S)
    return np.array(out[: n_steps + 1])


def closed_loop_toy(params: Params = DEFAULT, n_steps: int = 120, length: float = 0.8, S_H=None):
    """The pHRI MPC of eq. (15) in a loop against a scripted human (no physics, no pauses of the
    robot): each tick the forecast extrapolates S_H at its last rate (what the RLS forecast does
    for a hand at constant velocity), the first input is applied through eq. (13).
    Returns a DataFrame with columns k, t, S_H, S_R, v."""
    import pandas as pd

    S_H = human_progress_toy(n_steps) if S_H is None else np.asarray(S_H, dtype=float)
    mpc = PHRIMPC(params)
    N, Ts = mpc.N, params.control.Ts_mpc
    g = np.full(N, progress_gain(length, params))
    S_R, rows = 0.0, []
    for k in range(n_steps):
        rate = S_H[k] - S_H[k - 1] if k else 0.0
        res = mpc.solve(S_R, S_H[k] + rate * np.arange(1, N + 1), g)
        rows.append({"k": k, "t": k * Ts, "S_H": S_H[k], "S_R": S_R, "v": res.v})
        S_R += g[0] * res.v
    return pd.DataFrame(rows)
