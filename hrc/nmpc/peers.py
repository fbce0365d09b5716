"""The two MPCs set up in do-mpc (CasADi + IPOPT): the tool a reader would pick instead.

They serve ``tests/benchmarks``, the tests and chapter 11 as the speed (and second-method) peers
of :class:`hrc.nmpc.problems.PHRIMPC` and :class:`hrc.nmpc.problems.TrustMPC`. Both share one set-up
(:class:`_DoMPCPeer`): horizon ``params.mpc.N``, step ``Ts_mpc``, IPOPT quiet at ``tol``, no
input-rate penalty, 0 <= v <= v_bar_R, time-varying parameters over the horizon, and a ``solve``
that starts IPOPT from scratch and returns (plan, wall time of ``make_step`` in s).

:class:`DoMPCPHRI` is eq. (15), a QP for IPOPT. :class:`DoMPCTrust` is eq. (23) as the paper states
it, *nonlinear*, not the package's convexification: the model of eqs. (13), (20)–(22) with the true
v_ref(S) (the shipped Fourier series written in CasADi), |x| and max(x, 0) smoothed as
sqrt(x^2 + delta^2) - delta and its half-sum (IPOPT needs derivatives; the same smoothing as
``hrc.nmpc.problems.nonlinear_trust_solve``), P_R held where the gain is 0 (as the trust simulator holds it),
the same horizon, weights and soft constraint T >= T_min. One difference is unavoidable: do-mpc
softens a constraint with one slack per step (penalty on their sum) where ``TrustMPC`` uses one
slack for the whole horizon (penalty on the largest violation); the two agree whenever the
constraint holds or is violated at one step.
"""
from __future__ import annotations

import time

import numpy as np

from .. import _checks
from ..params import DEFAULT, Params

__all__ = ["DoMPCPHRI", "DoMPCTrust"]


def _abs(x, delta):
    import casadi as ca

    return ca.sqrt(x * x + delta * delta) - delta


def _pos(x, delta):
    import casadi as ca

    return 0.5 * (x + ca.sqrt(x * x + delta * delta) - delta)


def _vref_casadi(S):
    """v_ref(S) of ``hrc.trust`` (the shipped Fourier series) as a CasADi expression."""
    import casadi as ca

    from .. import trust

    f = trust.load_v_ref()
    out = f.a0
    for n, (cn, sn) in enumerate(zip(f.cos, f.sin), start=1):
        out = out + cn * ca.cos(2 * np.pi * n * S) + sn * ca.sin(2 * np.pi * n * S)
    return out


class _DoMPCPeer:
    """What both peers share: the controller's settings and bounds, the time-varying parameters
    read from ``self._data`` and the solve from scratch with the plan read out."""

    def _controller(self, model, params: Params, tol: float, lterm, mterm):
        """A do-mpc MPC over ``model``: horizon N, step Ts_mpc, IPOPT quiet at ``tol``, the
        objective (``lterm``, ``mterm``), no input-rate penalty and 0 <= v <= v_bar_R."""
        import do_mpc

        m = params.mpc
        self.N, self.params = m.N, params
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = m.N
        mpc.settings.t_step = params.control.Ts_mpc
        mpc.settings.store_full_solution = True
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                                    "ipopt.tol": tol, "ipopt.acceptable_tol": tol}
        mpc.set_objective(lterm=lterm, mterm=mterm)
        mpc.set_rterm(v=0.0)
        mpc.bounds["lower", "_u", "v"] = 0.0
        mpc.bounds["upper", "_u", "v"] = m.v_bar_R
        return mpc

    def _use_tvp(self, mpc, data: dict) -> None:
        """Time-varying parameters from ``self._data = data`` (arrays by name, updated by ``solve``):
        step k = 0..N takes entry k, or the last one of a shorter array."""
        self._data = data
        tmpl = mpc.get_tvp_template()

        def tvp(_t):
            for k in range(self.N + 1):
                for key, arr in self._data.items():
                    tmpl["_tvp", k, key] = arr[min(k, len(arr) - 1)]
            return tmpl

        mpc.set_tvp_fun(tvp)

    def _horizon(self, x, name: str, nonneg: bool = False) -> np.ndarray:
        """N finite values over the horizon (one number fills all N), as :mod:`hrc.nmpc.problems` takes them."""
        return _checks.vector(x, self.N, name, f"N = {self.N} values (one per step of the horizon)",
                              nonneg=nonneg, broadcast=True)

    def _step(self, x0: np.ndarray):
        """Solve from ``x0`` (IPOPT from scratch): (plan v(0..N-1), wall time of make_step in s)."""
        self.mpc.x0 = x0
        self.mpc.set_initial_guess()
        t0 = time.perf_counter()
        self.mpc.make_step(x0)
        wall = time.perf_counter() - t0
        plan = np.array([float(self.mpc.opt_x_num["_u", k, 0]) for k in range(self.N)])
        return plan, wall


class DoMPCPHRI(_DoMPCPeer):
    """Eq. (15) set up in do-mpc (CasADi + IPOPT), the tool a reader would pick instead.

    Discrete model S_R(k+1) = S_R(k) + g(k) v(k) with time-varying parameters g and S_H; stage
    cost qS (S_R - S_H)^2 + R (v - v_bar)^2 (the k = 0 gap is a constant), terminal cost
    qS (S_R(N) - S_H(N))^2, no input-rate penalty, 0 <= v <= v_bar.  ``solve`` has the
    signature of :meth:`hrc.nmpc.problems.PHRIMPC.solve` and returns (plan, wall time in s)."""

    def __init__(self, params: Params = DEFAULT, tol: float = 1e-10) -> None:
        import do_mpc

        params = _checks.params(params)
        tol = _checks.positive(tol, "tol")
        m = params.mpc
        self.v_bar = vb = m.v_bar_R
        qS = m.Q / m.S_scale ** 2
        model = do_mpc.model.Model("discrete")
        S = model.set_variable("_x", "S_R")
        v = model.set_variable("_u", "v")
        g = model.set_variable("_tvp", "g")
        SH = model.set_variable("_tvp", "S_H")
        model.set_rhs("S_R", S + g * v)
        model.setup()
        mpc = self._controller(model, params, tol, lterm=qS * (S - SH) ** 2 + m.R * (v - vb) ** 2,
                               mterm=qS * (S - SH) ** 2)
        self._use_tvp(mpc, {"g": np.zeros(m.N), "S_H": np.zeros(m.N + 1)})
        mpc.setup()
        self.mpc = mpc

    def solve(self, S_R0: float, S_H, g):
        """Eq. (15) from ``S_R0`` for the forecast ``S_H`` = S_H(1..N) and gains ``g`` = g(0..N-1) >= 0."""
        S_R0 = _checks.number(S_R0, "S_R0")
        S_H, g = self._horizon(S_H, "S_H"), self._horizon(g, "g", nonneg=True)
        self._data["g"] = g
        self._data["S_H"] = np.concatenate([[S_R0], S_H])
        return self._step(np.array([[float(S_R0)]]))


def _trust_model(params: Params, delta: float):
    """The discrete do-mpc model of eqs. (13), (20)–(22): states S_R, T, P_R, P_H, input v,
    time-varying g, S_H, hum, hold and parameters a, b, c."""
    import do_mpc

    tp, vb = params.trust, params.mpc.v_bar_R
    model = do_mpc.model.Model("discrete")
    S = model.set_variable("_x", "S_R")
    T = model.set_variable("_x", "T")
    PR = model.set_variable("_x", "P_R")
    PH = model.set_variable("_x", "P_H")
    v = model.set_variable("_u", "v")
    g = model.set_variable("_tvp", "g")
    SH = model.set_variable("_tvp", "S_H")
    hum = model.set_variable("_tvp", "hum")          # |v_h / v_bar_H - v_ref(S_H)|, the forecast's term
    hold = model.set_variable("_tvp", "hold")        # 1 where g = 0: P_R held (eq. (22) not evaluated)
    a, b, c = (model.set_variable("_p", name) for name in "abc")
    d = S - SH
    PR_next = tp.P_R_bar - tp.w3 * _abs(d, delta) - tp.w4 * _abs(v / vb - _vref_casadi(S), delta)   # eq. (22)
    PH_next = tp.P_H_bar - tp.w1 * _pos(d, delta) - tp.w2 * hum                                   # eq. (21)
    model.set_rhs("S_R", S + g * v)                                                               # eq. (13)
    model.set_rhs("T", a * T + b * PR + c * PH)                                                   # eq. (20)
    model.set_rhs("P_R", hold * PR + (1 - hold) * PR_next)
    model.set_rhs("P_H", PH_next)
    model.setup()
    return model


class DoMPCTrust(_DoMPCPeer):
    """Eq. (23) in do-mpc. ``solve`` takes the arguments of :meth:`hrc.nmpc.problems.TrustMPC.solve` and
    returns (plan, wall time of IPOPT's solve in s)."""

    def __init__(self, params: Params = DEFAULT, delta: float = 1e-4, tol: float = 1e-10) -> None:
        params = _checks.params(params)
        delta, tol = _checks.positive(delta, "delta"), _checks.positive(tol, "tol")
        m = params.mpc
        qS = m.Q / m.S_scale ** 2
        model = _trust_model(params, delta)
        X, U, TV, P = model.x, model.u, model.tvp, model.p           # the symbols after setup
        d = X["S_R"] - TV["S_H"]
        trust_gap = _pos(m.T_bar - X["T"], delta)
        mpc = self._controller(model, params, tol,
                               lterm=qS * d ** 2 + m.R * (U["v"] - m.v_bar_R) ** 2 + m.W * trust_gap ** 2,
                               mterm=qS * d ** 2 + m.W * trust_gap ** 2)
        # T(k+1) >= T_min for k = 0..N-1, i.e. T(1..N) as in eq. (23); soft, one slack per step
        T_next = P["a"] * X["T"] + P["b"] * X["P_R"] + P["c"] * X["P_H"]
        mpc.set_nl_cons("trust", m.T_min - T_next, ub=0.0, soft_constraint=True,
                        penalty_term_cons=m.slack_penalty)
        self._use_tvp(mpc, {k: np.zeros(self.N + 1) for k in ("g", "S_H", "hum", "hold")})
        ptmpl = mpc.get_p_template(1)
        self._abc = np.zeros(3)

        def pfun(_t):
            ptmpl["_p", 0] = self._abc
            return ptmpl

        mpc.set_p_fun(pfun)
        mpc.setup()
        self.mpc = mpc

    def solve(self, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g):
        """Eq. (23) from the state of :meth:`hrc.nmpc.problems.TrustMPC.solve`, checked as there."""
        from ..trust import check_abc, v_ref

        S_R0, S_H0, T0, P_R0, P_H0 = (_checks.number(x, n) for x, n in (
            (S_R0, "S_R0"), (S_H0, "S_H0"), (T0, "T0"), (P_R0, "P_R0"), (P_H0, "P_H0")))
        S_H, vh, g = self._horizon(S_H, "S_H"), self._horizon(vh, "vh"), self._horizon(g, "g", nonneg=True)
        a, b, c = check_abc(a, b, c)
        tp, N = self.params.trust, self.N
        S_Hf = np.concatenate([[S_H0], S_H])
        self._data["g"] = np.r_[g, 0.0]
        self._data["S_H"] = S_Hf
        self._data["hum"] = np.r_[np.abs(vh / tp.v_H_bar - v_ref(S_Hf[:N])), 0.0]
        self._data["hold"] = np.r_[(g == 0.0).astype(float), 0.0]
        self._abc = np.array([a, b, c], dtype=float)
        return self._step(np.array([[S_R0], [T0], [P_R0], [P_H0]], dtype=float))
