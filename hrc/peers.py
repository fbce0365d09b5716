"""The trust-constrained MPC of eq. (23) in do-mpc (CasADi + IPOPT): the tool a reader would pick.

This is the *nonlinear* problem as the paper states it, not the package's convexification: the
model of eqs. (13), (20)–(22) with the true v_ref(S) (the shipped Fourier series written in
CasADi), |x| and max(x, 0) smoothed as sqrt(x^2 + delta^2) - delta and its half-sum (IPOPT needs
derivatives; the same smoothing as ``hrc.nmpc.nonlinear_trust_solve``), P_R held where the gain is
0 (as the trust simulator holds it), the same horizon, weights and soft constraint T >= T_min,
solved from scratch by IPOPT. It serves ``tests/benchmarks`` and chapter 11 as the speed peer of
``hrc.nmpc.TrustMPC``. One difference is unavoidable: do-mpc softens a constraint with one slack
per step (penalty on their sum) where ``TrustMPC`` uses one slack for the whole horizon (penalty on
the largest violation); the two agree whenever the constraint holds or is violated at one step.
"""
from __future__ import annotations

import time

import numpy as np

from .params import DEFAULT, Params


def _abs(x, delta):
    import casadi as ca

    return ca.sqrt(x * x + delta * delta) - delta


def _pos(x, delta):
    import casadi as ca

    return 0.5 * (x + ca.sqrt(x * x + delta * delta) - delta)


def _vref_casadi(S):
    """v_ref(S) of ``hrc.trust`` (the shipped Fourier series) as a CasADi expression."""
    import casadi as ca

    from . import trust

    f = trust.load_v_ref()
    out = f.a0
    for n, (cn, sn) in enumerate(zip(f.cos, f.sin), start=1):
        out = out + cn * ca.cos(2 * np.pi * n * S) + sn * ca.sin(2 * np.pi * n * S)
    return out


class DoMPCTrust:
    """Eq. (23) in do-mpc. ``solve`` takes the arguments of :meth:`hrc.nmpc.TrustMPC.solve` and
    returns (plan, wall time of IPOPT's solve in s)."""

    def __init__(self, params: Params = DEFAULT, delta: float = 1e-4, tol: float = 1e-10) -> None:
        import do_mpc

        m, tp = params.mpc, params.trust
        self.N, vb = m.N, m.v_bar_R
        qS = m.Q / m.S_scale ** 2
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
        mpc = do_mpc.controller.MPC(model)
        mpc.settings.n_horizon = self.N
        mpc.settings.t_step = params.control.Ts_mpc
        mpc.settings.store_full_solution = True
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": 0,
                                    "ipopt.tol": tol, "ipopt.acceptable_tol": tol}
        X, U, TV, P = model.x, model.u, model.tvp, model.p           # the symbols after setup
        d = X["S_R"] - TV["S_H"]
        trust_gap = _pos(m.T_bar - X["T"], delta)
        mpc.set_objective(lterm=qS * d ** 2 + m.R * (U["v"] - vb) ** 2 + m.W * trust_gap ** 2,
                          mterm=qS * d ** 2 + m.W * trust_gap ** 2)
        mpc.set_rterm(v=0.0)
        mpc.bounds["lower", "_u", "v"] = 0.0
        mpc.bounds["upper", "_u", "v"] = vb
        # T(k+1) >= T_min for k = 0..N-1, i.e. T(1..N) as in eq. (23); soft, one slack per step
        T_next = P["a"] * X["T"] + P["b"] * X["P_R"] + P["c"] * X["P_H"]
        mpc.set_nl_cons("trust", m.T_min - T_next, ub=0.0, soft_constraint=True,
                        penalty_term_cons=m.slack_penalty)
        tmpl = mpc.get_tvp_template()
        self._data = {k: np.zeros(self.N + 1) for k in ("g", "S_H", "hum", "hold")}

        def tvp(_t):
            for k in range(self.N + 1):
                for key, arr in self._data.items():
                    tmpl["_tvp", k, key] = arr[min(k, self.N)]
            return tmpl

        mpc.set_tvp_fun(tvp)
        ptmpl = mpc.get_p_template(1)
        self._abc = np.zeros(3)

        def pfun(_t):
            ptmpl["_p", 0] = self._abc
            return ptmpl

        mpc.set_p_fun(pfun)
        mpc.setup()
        self.mpc, self.params = mpc, params

    def solve(self, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g):
        from .trust import v_ref

        tp, N = self.params.trust, self.N
        S_Hf = np.concatenate([[S_H0], np.asarray(S_H, dtype=float)])
        g = np.asarray(g, dtype=float)
        self._data["g"] = np.r_[g, 0.0]
        self._data["S_H"] = S_Hf
        self._data["hum"] = np.r_[np.abs(np.asarray(vh, dtype=float) / tp.v_H_bar - v_ref(S_Hf[:N])), 0.0]
        self._data["hold"] = np.r_[(g == 0.0).astype(float), 0.0]
        self._abc = np.array([a, b, c], dtype=float)
        x0 = np.array([[S_R0], [T0], [P_R0], [P_H0]], dtype=float)
        self.mpc.x0 = x0
        self.mpc.set_initial_guess()
        t0 = time.perf_counter()
        self.mpc.make_step(x0)
        wall = time.perf_counter() - t0
        plan = np.array([float(self.mpc.opt_x_num["_u", k, 0]) for k in range(N)])
        return plan, wall
