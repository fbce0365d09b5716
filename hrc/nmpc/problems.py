"""Model predictive control of the robot's path velocity: the pHRI MPC of eq. (15) and the
trust-constrained MPC of eq. (23) (Section IV-A and IV-C).

Both controllers are cvxpy problems built and compiled once, with every per-tick number a
``cvxpy.Parameter`` (disciplined parametrized programming, DPP), and re-solved at each
10 Hz MPC tick with the solver ``params.mpc.solver`` (Clarabel by default): the package's reference
formulation, ``backend="cvxpy"``.  ``backend="direct"`` solves the same problems without cvxpy's
per-solve overhead, built by hand and handed to the solvers' own APIs (:mod:`hrc.nmpc.direct`).  The
backend defaults to ``params.mpc.backend`` ("direct"); tests hold both to the same plan (<= 1e-5),
status, fallback and slack.  Which solvers, their options and tolerances (Clarabel's 1e-13): the
one list of :mod:`hrc.nmpc.solvers`.

Reading of the paper's weighted norms.  ``||x||_Q`` is read as the quadratic penalty
``Q x^2``.  The progress gap is measured in units of ``params.mpc.S_scale``, so the cost of
eq. (15) is ``sum_k Q ((S_R(k) - S_H(k)) / S_scale)^2 + R (v(k-1) - v_bar_R)^2``, k = 1..N:
the decision ``v(0..N-1)`` drives ``S_R(1..N)`` through eq. (13), and the speed term is paired
with the input that leads to step k.

The model of the future, eq. (13) with its per-step gains g(k) (:func:`gain_vector`) and the
trust rollout of eqs. (20)–(22) (:func:`trust_rollout`), is in :mod:`hrc.nmpc.model`; a failed
solve falls back to the previous plan shifted by one step (:mod:`hrc.nmpc.fallback`); the
nonlinear reference solves that check the convexification of eq. (23) are in
:mod:`hrc.nmpc.reference`.  Their public names are importable from here too.
"""
from __future__ import annotations

import dataclasses
import time
import warnings
from collections.abc import Callable

import cvxpy as cp
import numpy as np

from hrc import _checks
from hrc.nmpc import solvers as _solvers
from hrc.nmpc.direct import _BOX, _PHRIDirect, _polish_box_qp, _TrustConic
from hrc.nmpc.fallback import _OK, ForcedFailure, MPCResult, _Fallback, _FallbackAPI
from hrc.nmpc.model import (
    _default_v_ref,
    _horizon,
    _LazyRollout,
    _number,
    _vref_eval,
    _vref_lin,
    gain_vector,
    held_P_R,
    progress_gain,
    trust_cost,
    trust_rollout,
)
from hrc.nmpc.reference import compare_with_nonlinear, nonlinear_trust_solve, sample_trust_states
from hrc.params import DEFAULT, Params
from hrc.trust import check_abc as _check_abc

__all__ = [
    "MPCResult", "PHRIMPC", "TrustMPC", "progress_gain", "gain_vector", "trust_rollout",
    "trust_cost", "nonlinear_trust_solve", "sample_trust_states", "compare_with_nonlinear",
    "human_progress_toy", "closed_loop_toy", "ForcedFailure",
]

SOLVERS = _solvers.SOLVERS
"""The solvers of eqs. (15) and (23): :data:`hrc.nmpc.solvers.SOLVERS` (:data:`hrc.params.MPC_SOLVERS`)."""


def _check_backend(backend: str | None, params: Params) -> str:
    return _solvers.check_backend(params.mpc.backend if backend is None else backend)


def _check_solver(solver: str | None, default: str) -> str:
    """The solver to use: ``default`` (``params.mpc.solver``) or ``solver``, one of :data:`SOLVERS`,
    through either backend."""
    return default if solver is None else _solvers.check(solver)


def _solve_kwargs(solver: str, m) -> dict:
    """cvxpy's keyword arguments for ``solver`` at its tolerance under the settings ``m`` (MPCParams)."""
    return _solvers.cvxpy_options(solver, _solvers.tolerance(m, solver))


# --------------------------------------------------------------------------- eq. (15)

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
        params = _checks.params(params)
        self.polish = polish
        backend = _check_backend(backend, params)
        self.params, self.backend = params, backend
        m = params.mpc
        self.N, self.v_bar = m.N, m.v_bar_R
        self.solver = _check_solver(solver, m.solver)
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
        self._kw = _solve_kwargs(self.solver, m)
        self._direct = _PHRIDirect(N, self.v_bar) if backend == "direct" else None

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

    def _inputs(self, S_R0, S_H, g):
        return (_number(S_R0, "S_R0"), _horizon(S_H, self.N, "S_H"), _horizon(g, self.N, "g", nonneg=True))

    def _solve_cvxpy(self, S_R0, S_H, g):
        self._S0.value, self._SH.value, self._g.value = S_R0, S_H, g
        self.problem.solve(**self._kw)
        plan, status = self.v.value, self.problem.status
        if self.polish and plan is not None and np.isfinite(plan).all():
            plan = _polish_box_qp(*self._qp(S_R0, S_H, g), np.asarray(plan, dtype=float), self.v_bar)
        return plan, status

    def solve(self, S_R0: float, S_H, g) -> MPCResult:
        """Solve eq. (15) from robot progress ``S_R0`` for the human forecast ``S_H`` =
        S_H(1..N) and the gains ``g`` = g(0..N-1) of eq. (13)."""
        S_R0, S_H, g = self._inputs(S_R0, S_H, g)
        t0 = time.perf_counter()
        try:
            self._fb._check_forced()
            if self.backend == "direct":
                plan, status = self._direct.solve(*self._qp(S_R0, S_H, g), self._fb._plan)
            else:
                plan, status = self._solve_cvxpy(S_R0, S_H, g)
        except Exception as exc:                               # noqa: BLE001 - any solver failure falls back
            return self._fb._fallback(f"error: {type(exc).__name__}: {exc}", t0)
        plan, failed = self._fb.finish(status, plan, t0)
        if failed is not None:
            return failed
        return MPCResult(float(plan[0]), plan.copy(), status, time.perf_counter() - t0, False, 0.0)


# --------------------------------------------------------------------------- eq. (23)

def _trust_parameters(N: int) -> dict:
    """The cvxpy parameters of one SCP pass of eq. (23), by name (none of length 0 when N = 1)."""
    n1 = max(N - 1, 0)
    return {name: cp.Parameter(**kw, name=name) for name, kw in {
        "S_R0": {}, "S_H": {"shape": N + 1}, "g": {"shape": N, "nonneg": True},
        "hum": {"shape": n1, "nonneg": True} if n1 else None,
        "vr0": {"shape": n1} if n1 else None, "vr1": {"shape": n1} if n1 else None,
        "T1": {}, "a": {"nonneg": True}, "b": {"nonneg": True}, "c": {"nonneg": True},
        "hold": {"shape": n1, "nonneg": True} if n1 else None, "keep": {"shape": n1, "nonneg": True} if n1 else None,
        "PR0h": {}}.items()
        if kw is not None}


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
    convex pass through Clarabel's own API (:class:`hrc.nmpc.direct._TrustConic`); ``None`` takes
    ``params.mpc.backend``.
    """

    def __init__(self, params: Params = DEFAULT, v_ref: Callable | None = None, solver: str | None = None,
                 v_ref_slope: Callable | None = None, backend: str | None = None) -> None:
        params = _checks.params(params)
        backend = _check_backend(backend, params)
        self.params, self.backend = params, backend
        if v_ref is None and v_ref_slope is None:
            from hrc import trust

            v_ref, v_ref_slope = trust.v_ref, trust.v_ref_slope
        self._v_ref_slope = v_ref_slope
        m = params.mpc
        self.N, self.v_bar = m.N, m.v_bar_R
        self.solver = _check_solver(solver, m.solver)
        if not callable(v_ref):
            raise ValueError(f"v_ref = {v_ref!r} is invalid: must be a function of the progress S")
        self._v_ref = v_ref
        self._fb = _Fallback(self.N, self.v_bar)
        self.qS = m.Q / m.S_scale ** 2
        self._par = _trust_parameters(self.N)
        self.problem = self._build_problem()
        assert self.problem.is_dcp(dpp=True) and self.problem.is_dpp()
        self._kw = _solve_kwargs(self.solver, m)
        conic = params if self.solver == m.solver else dataclasses.replace(
            params, mpc=dataclasses.replace(m, solver=self.solver))        # the solver asked for, not the params'
        self._conic = _TrustConic(conic) if backend == "direct" else None

    def _build_problem(self) -> cp.Problem:
        """The convex SCP pass as a cvxpy problem over the parameters ``self._par``."""
        m, tp, N, vb, P = self.params.mpc, self.params.trust, self.N, self.v_bar, self._par
        n1 = max(N - 1, 0)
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
        return cp.Problem(cp.Minimize(cost), cons)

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
            self._T_model = xs[o["T"]: o["T"] + N].copy()       # the convex pass's T(1..N) (binding, hrc.trial.speed)
            return status, xs[o["v"]: o["v"] + N], xs[o["S"]: o["S"] + N + 1], xs[o["sig"]]
        if self.N > 1:
            self._par["vr0"].value, self._par["vr1"].value = vr0, vr1
        with warnings.catch_warnings():      # "may be inaccurate": the status says so already
            warnings.filterwarnings("ignore", message="Solution may be inaccurate")
            self.problem.solve(**self._kw)
        plan = self.v.value
        if plan is None:
            return self.problem.status, None, None, 0.0
        self._T_model = np.array(self.T.value, dtype=float)    # the convex pass's T(1..N) (binding, hrc.trial.speed)
        return self.problem.status, plan, self.S_R.value, self.sigma.value

    def _inputs(self, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g):
        N = self.N
        out = dict(S_R0=_number(S_R0, "S_R0"), S_H0=_number(S_H0, "S_H0"), S_H=_horizon(S_H, N, "S_H"),
                   vh=_horizon(vh, N, "vh"), T0=_number(T0, "T0"), P_R0=_number(P_R0, "P_R0"),
                   P_H0=_number(P_H0, "P_H0"), g=_horizon(g, N, "g", nonneg=True))
        # a, b, c >= 0 (the convexification needs them), a < 1 and a + b + c <= 1 (eq. (20) keeps
        # trust in [0, 1]): the model's domain, as hrc.trust.TrustState refuses anything else
        out["a"], out["b"], out["c"] = _check_abc(a, b, c)
        return out

    def _scp(self, x: dict):
        """The SCP passes of one tick: (status, plan, sigma) of the last pass."""
        m, tp, N = self.params.mpc, self.params.trust, self.N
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
        return status, plan, sigma

    def solve(self, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g) -> MPCResult:
        """Solve eq. (23) from the current state.

        ``S_R0``, ``S_H0``: progress now; ``S_H``: forecast S_H(1..N); ``vh``: forecast hand
        speed along the reference line (m/s) for k = 0..N-1; ``T0``, ``P_R0``, ``P_H0``: the last
        trust and performances; ``a, b, c``: the participant's trust coefficients (eq. 20), with
        a, b, c >= 0, a < 1 and a + b + c <= 1 (:func:`hrc.trust.check_abc`);
        ``g``: the gains of eq. (13).  Runs ``params.mpc.scp_iters`` convex passes, each
        linearising v_ref(S_R) along the plan of the pass before (first pass: the previous
        tick's plan shifted, else full speed).  ``slack > 0`` reports an active soft constraint.
        """
        x = self._inputs(S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g)
        t0 = time.perf_counter()
        try:
            self._fb._check_forced()
            status, plan, sigma = self._scp(x)
        except Exception as exc:                               # noqa: BLE001
            return self._fb._fallback(f"error: {type(exc).__name__}: {exc}", t0)
        previous = self._fb._plan
        plan, failed = self._fb.finish(status, plan, t0)
        if failed is not None:
            return failed
        sigma = float(sigma)
        sigma = sigma if sigma > 1e-7 else 0.0
        try:      # a trust out of [0, 1] has no rollout (trust_rollout refuses it): the solve falls back
            _checks.in_range(x["T0"], "T0", 0, 1, "trust")
        except ValueError as exc:
            self._fb._plan = previous          # this tick's plan is no solution: shift the previous one
            return self._fb._fallback(f"error: {exc}", t0)
        # the predictions: T(0..N) of the convex pass the plan solves (hypograph T, v_ref on its
        # tangent), the numbers the constraint T >= T_min - sigma holds on (hrc.trial.speed.constraint_state
        # reads its binding there), and the exact rollout of the plan, computed when first read
        v_plan, S_H, vh, g = plan.copy(), x["S_H"].copy(), x["vh"].copy(), x["g"].copy()   # as they are now
        params, v_ref = self.params, self.v_ref
        roll = _LazyRollout(lambda: trust_rollout(v_plan, x["S_R0"], x["S_H0"], S_H, vh, x["T0"], x["P_R0"], x["P_H0"],
                                                 x["a"], x["b"], x["c"], g, params=params, v_ref=v_ref),
                           np.r_[x["T0"], self._T_model])
        return MPCResult(float(plan[0]), plan.copy(), status, time.perf_counter() - t0, False, sigma, roll)


# --------------------------------------------------------------------------- teaching toy

MAX_TOY_STEPS = 1_000_000
"""Most steps of :func:`human_progress_toy` and :func:`closed_loop_toy` (a step is a Python loop
turn; the closed loop solves an MPC at each, about a millisecond)."""


def _toy_steps(n_steps) -> int:
    return _checks.count(n_steps, "n_steps", 1, MAX_TOY_STEPS, f"MAX_TOY_STEPS = {MAX_TOY_STEPS}")


def human_progress_toy(n_steps: int, rate: float = 0.006, pause: int = 20) -> np.ndarray:
    """A scripted human progress S_H(k), k = 0..n_steps: reach at ``rate`` per step for half a
    product (0.5), pause ``pause`` steps (assembly / fetching), and repeat.  ``n_steps``: an
    integer in [1, MAX_TOY_STEPS]; ``rate`` in (0, 0.5]; ``pause`` an integer >= 1."""
    n_steps = _toy_steps(n_steps)
    rate = _checks.number(rate, "rate", "must lie in (0, 0.5] (progress per step)", lambda x: 0 < x <= 0.5)
    pause = _checks.integer(pause, "pause", 1)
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
    Returns a DataFrame with columns k, t, S_H, S_R, v.  ``n_steps``: an integer in
    [1, MAX_TOY_STEPS]; ``S_H``, when given, at least ``n_steps`` finite progress values."""
    import pandas as pd

    params = _checks.params(params)
    n_steps = _toy_steps(n_steps)
    length = _checks.positive(length, "length", "m")
    if S_H is None:
        S_H = human_progress_toy(n_steps)
    else:
        S_H = np.asarray(S_H)
        if S_H.ndim != 1 or len(S_H) < n_steps:
            raise ValueError(f"S_H has shape {S_H.shape}: expected at least n_steps = {n_steps} progress values")
        S_H = _checks.vector(S_H, len(S_H), "S_H", f"at least n_steps = {n_steps} progress values")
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
