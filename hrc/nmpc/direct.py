"""The direct solver backends of :mod:`hrc.nmpc.problems` (``backend="direct"``, the loop's default).

They solve the very problems the cvxpy formulation states, without cvxpy's per-solve overhead
(``get_problem_data`` / ``unpack_results``, ~70 % of a cvxpy solve here):

* eq. (15) as the box-constrained QP of :meth:`hrc.nmpc.problems.PHRIMPC.qp`, solved exactly by a
  primal-dual active-set iteration warm-started from the previous plan, and through OSQP's own
  API (set up once, then data updates) when that does not settle (:class:`_PHRIDirect`);
* one convex SCP pass of eq. (23) as a hand-built conic QP whose sparsity pattern is fixed once,
  solved through Clarabel's own API with data updates (:class:`_TrustConic`).

Clarabel runs at its tolerance of ``hrc.params.MPC_SOLVERS`` (1e-13): at its default 1e-8 the plans of eq. (23)
are only ~1e-3 accurate (the |.| kinks of eqs. (21)-(22) are weakly active, where an interior
point converges like sqrt(tolerance)).  Its iterative refinement of each KKT solve is switched
off (issue 29): it cost ~40 % of a solve, and without it the plans stay within 5e-6 of the exact
optimum of each convex pass (an active-set solve, DAQP) on the passes of a recorded C3 trial,
as they did with it.  So is its equilibration (the rows are written in comparable units: the
cost's residual variables, eq. (13) in progress, eqs. (20)-(22) in trust units): 20 interior-point
iterations instead of 25, plans as close (1.2e-6 at S_scale = 0.1835, 5.1e-6 at 0.05).
``tests/test_mpc_bounds.py`` holds every plan to 1e-5 of that reference.
"""
from __future__ import annotations

import numpy as np

from hrc.nmpc import solvers
from hrc.nmpc.model import held_P_R
from hrc.params import Params

_SOLVE1 = np.linalg._umath_linalg.solve1
"""The gufunc ``np.linalg.solve`` calls for a vector right-hand side (the same numbers without its
checks and error state: a positive definite P's principal block is never singular)."""

_BOX = 10.0
"""Bound on the auxiliary variables of the trust MPC, far outside any value they can take."""


def _clarabel_tols(tol: float) -> dict:
    """Clarabel's termination tolerances at ``tol`` (:data:`hrc.nmpc.solvers.OPTIONS`)."""
    return solvers.options("CLARABEL", tol)


# --------------------------------------------------------------------------- eq. (15): box QP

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
            Pf = P[free]                                     # the rows, then the columns: P[np.ix_(...)]
            rhs = -(q[free] + Pf[:, ~free] @ x[~free])
            x[free] = _SOLVE1(Pf[:, free], rhs, signature="dd->d")    # np.linalg.solve's LAPACK call, unwrapped
        grad = P @ x + q
        scale = 1e-10 * (1.0 + np.max(np.abs(q)) + np.max(np.abs(P)) * ub)
        out_lo, out_hi = free & (x < 0), free & (x > ub)
        bad_lo, bad_hi = lo & (grad < -scale), hi & (grad > scale)
        if not (out_lo.any() or out_hi.any() or bad_lo.any() or bad_hi.any()):
            return np.clip(x, 0.0, ub), True
        lo = (lo & ~bad_lo) | out_lo
        hi = (hi & ~bad_hi) | out_hi
    return x0, False


class _PHRIDirect:
    """Eq. (15)'s QP 1/2 v'Pv + q'v, 0 <= v <= v_bar, solved without cvxpy: the active-set
    iteration from the previous plan, else OSQP's own API (P's upper triangle: pattern fixed)."""

    def __init__(self, N: int, v_bar: float) -> None:
        import osqp
        from scipy import sparse

        self.N, self.v_bar = N, v_bar
        iu = np.triu_indices(N)
        order = np.lexsort((iu[0], iu[1]))                   # CSC (column-major) order of the triangle
        self._ord = (iu[0][order], iu[1][order])
        P0 = sparse.csc_matrix((np.ones(len(iu[0])), (iu[0], iu[1])), shape=(N, N))
        P0.sort_indices()
        self._Pcsc = P0                                      # full upper triangle: structure fixed
        self._osqp_mod, self._osqp = osqp, None
        self._A = sparse.eye(N, format="csc")
        self._lu = (np.zeros(N), np.full(N, self.v_bar))

    def solve(self, P: np.ndarray, q: np.ndarray, prev: np.ndarray | None) -> tuple[np.ndarray | None, str]:
        """The QP solved exactly by the active-set iteration warm-started from the previous plan
        ``prev`` shifted by one step (the active set rarely changes between ticks); when it
        does not settle, OSQP's own API (set up once, then P's values and q updated; warm start)
        followed by the same active-set polish."""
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


# --------------------------------------------------------------------------- eq. (23): conic QP

_CLARABEL_STATUS = {
    "Solved": "optimal", "AlmostSolved": "optimal_inaccurate", "PrimalInfeasible": "infeasible",
    "DualInfeasible": "unbounded", "AlmostPrimalInfeasible": "infeasible_inaccurate",
    "AlmostDualInfeasible": "unbounded_inaccurate", "MaxIterations": "user_limit", "MaxTime": "user_limit",
    "NumericalError": "solver_error", "InsufficientProgress": "solver_error",
}


class _Rows:
    """The rows of A x + s = b in the order they are written, with the entries of A (``slots``)
    and of b (``bslots``) a tick rewrites, by name."""

    def __init__(self, off: dict) -> None:
        self.off = off
        self.rows, self.cols, self.vals, self.bvals = [], [], [], []
        self.slots: dict[str, list[int]] = {}
        self.bslots: dict[str, list[int]] = {}
        self.n = 0

    def ix(self, name: str, k: int) -> int:
        return self.off[name] + k

    def row(self, entries, bv=0.0, bslot=None) -> None:
        for c, val, slot in entries:
            if slot is not None:
                self.slots.setdefault(slot, []).append(len(self.vals))
            self.rows.append(self.n)
            self.cols.append(c)
            self.vals.append(val)
        if bslot is not None:
            self.bslots.setdefault(bslot, []).append(self.n)
        self.bvals.append(bv)
        self.n += 1


def _equality_rows(R: _Rows, N: int, vb: float) -> None:
    """The zero cone: S(0) = S_R0; S(k+1) - S(k) - g(k) v(k) = 0 (eq. 13); T(1) = a T0 + b P_R0
    + c P_H0; and the cost's residuals as variables, so the objective carries no large cancelling
    linear term (Clarabel's relative gap then measures the true cost): e = S_R(1..N) - S_H(1..N),
    w = v - v_bar."""
    ix, row = R.ix, R.row
    row([(ix("S", 0), 1.0, None)], bslot="S_R0")
    for k in range(N):
        row([(ix("S", k + 1), 1.0, None), (ix("S", k), -1.0, None), (ix("v", k), 0.0, "g")])
    row([(ix("T", 0), 1.0, None)], bslot="T1")
    for k in range(N):
        row([(ix("e", k), 1.0, None), (ix("S", k + 1), -1.0, None)], bslot="-SH")
    for k in range(N):
        row([(ix("w", k), 1.0, None), (ix("v", k), -1.0, None)], -vb)


def _inequality_rows(R: _Rows, params: Params) -> None:
    """The nonnegative cone (A x <= b): bounds, the soft trust bound, the epigraphs of |.| and
    max(., 0), and the hypographs of eqs. (20)-(22)."""
    m, tp = params.mpc, params.trust
    N, vb, ix, row = m.N, m.v_bar_R, R.ix, R.row
    for k in range(N):
        row([(ix("v", k), -1.0, None)])
        row([(ix("v", k), 1.0, None)], vb)
        row([(ix("T", k), -1.0, None), (ix("sig", 0), -1.0, None)], -m.T_min)     # T >= T_min - sigma
        row([(ix("y", k), -1.0, None), (ix("T", k), -1.0, None)], -m.T_bar)       # y >= T_bar - T
        row([(ix("y", k), -1.0, None)])                                           # y >= 0
    row([(ix("sig", 0), -1.0, None)])
    for k in range(max(N - 1, 0)):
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


def _partial(ix: np.ndarray, full: np.ndarray):
    """A Clarabel data update of the entries ``ix`` of ``full``: ``(indices, values)``, or all of
    ``full`` for a single index (clarabel 0.11 refuses a one-element index array: "Data
    formatting error"; the full update stores the same numbers)."""
    return (ix, full[ix]) if len(ix) > 1 else full


class _TrustConic:
    """One convex pass of eq. (23) written by hand as the QP Clarabel takes directly:
    min 1/2 x'Px + q'x  s.t.  A x + s = b,  s in {0}^n_eq x R+^n_in.

    Same convexification as the cvxpy problem of :class:`hrc.nmpc.problems.TrustMPC`, with the |.| and
    max(., 0) terms as epigraph variables.  x stacks v(0..N-1), S_R(0..N), T(1..N), sigma,
    P_R(1..N-1), P_H(1..N-1), u >= |S_R - S_H|, z >= |v/v_bar - v_ref lin|, p >= max(S_R - S_H, 0)
    (k = 0..N-2) y >= max(T_bar - T, 0) (N) and the residuals e, w (N each).  The sparsity pattern
    is fixed at construction; a tick only rewrites the numbers that depend on it: g, the tangent
    slope of v_ref, a, b, c in A and the state, forecast and tangent offsets in b (P and q are
    constant: the cost is written in the residual variables e = S_R - S_H and w = v - v_bar).
    """

    def __init__(self, params: Params) -> None:
        m, tp = params.mpc, params.trust
        N = self.N = m.N
        self._layout(N)
        R = _Rows(self.off)
        _equality_rows(R, N, m.v_bar_R)
        self.n_eq = R.n
        _inequality_rows(R, params)
        self.n_in = R.n - self.n_eq
        self._assemble(R)
        self._cost(params)
        self._P_H_bar, self._w2 = tp.P_H_bar, tp.w2
        self._P_R_bar, self._w3, self._w4 = tp.P_R_bar, tp.w3, tp.w4
        # the solver seam (hrc.nmpc.solvers): Clarabel through its data updates (below), any other
        # solver of the list through its own API
        self._own = None if m.solver == "CLARABEL" else solvers.direct_qp(m.solver, solvers.tolerance(m))
        if self._own is None:
            self._clarabel_setup(solvers.tolerance(m))

    def _layout(self, N: int) -> None:
        """Offsets of the blocks of x (``off``) and its length ``n``."""
        n1 = max(N - 1, 0)
        sizes = [("v", N), ("S", N + 1), ("T", N), ("sig", 1), ("PR", n1), ("PH", n1),
                 ("u", n1), ("z", n1), ("p", n1), ("y", N), ("e", N), ("w", N)]
        off, o = {}, 0
        for name, n in sizes:
            off[name] = o
            o += n
        self.off, self.n = off, o

    def _assemble(self, R: _Rows) -> None:
        """A in CSC form, the positions of its rewritten entries in ``A.data``, and b."""
        from scipy import sparse

        rows, cols, vals = np.array(R.rows), np.array(R.cols), np.array(R.vals, dtype=float)
        order = np.lexsort((rows, cols))                        # CSC order: by column, then row
        inv = np.empty_like(order)
        inv[order] = np.arange(len(order))
        self._A = sparse.csc_matrix((vals[order], (rows[order], cols[order])), shape=(R.n, self.n))
        self._A.sort_indices()
        # the csc constructor keeps the COO order when it is already sorted, duplicates absent
        assert self._A.nnz == len(vals) and np.array_equal(self._A.indices, rows[order])
        self._Adata = self._A.data.copy()
        self._slot = {k: inv[np.array(v)] for k, v in R.slots.items()}
        self._b0 = np.array(R.bvals, dtype=float)
        self._bslot = {k: np.array(v) for k, v in R.bslots.items()}
        self._b = self._b0.copy()
        self._partial_indices()

    def _partial_indices(self) -> None:
        """The entries of A.data and b a tick (``set_tick``) or a pass (``set_tangent``) rewrites,
        for the partial data updates of :meth:`solve`."""
        def cat(d, keys):
            parts = [np.asarray(d[k], dtype=np.int64).ravel() for k in keys if k in d]
            return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)

        a_tan, b_tan = ("-vr1", "+vr1"), ("vr0+", "vr0-")
        a_tick = cat(self._slot, [k for k in self._slot if k not in a_tan])
        b_tick = cat(self._bslot, [k for k in self._bslot if k not in b_tan])
        a_t, b_t = cat(self._slot, a_tan), cat(self._bslot, b_tan)
        self._upd_tan = (a_t, b_t)
        self._upd_tick = (np.unique(np.concatenate([a_tick, a_t])), np.unique(np.concatenate([b_tick, b_t])))
        self._tick_dirty = True

    def _cost(self, params: Params) -> None:
        """The constant cost qS e^2 + R w^2 + W y^2 + slack_penalty sigma as (P, q)."""
        from scipy import sparse

        m, off, N = params.mpc, self.off, self.N
        qS = m.Q / m.S_scale ** 2
        diag = np.zeros(self.n)
        diag[off["e"]: off["e"] + N] = 2 * qS
        diag[off["w"]: off["w"] + N] = 2 * m.R
        diag[off["y"]: off["y"] + N] = 2 * m.W
        self._P = sparse.diags(diag, format="csc")
        self._q0 = np.zeros(self.n)
        self._q0[off["sig"]] = m.slack_penalty
        self._qS = qS
        self._q = self._q0.copy()

    def _clarabel_setup(self, tol: float) -> None:
        import clarabel

        self._clarabel = clarabel
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False                              # keep the pattern: data updates allowed
        st.iterative_refinement_enable = False                  # ~40 % of a solve; plans stay < 1e-5 of exact
        st.equilibrate_enable = False                           # the rows are scaled by hand: 20 iterations, not 25
        for k, val in _clarabel_tols(tol).items():
            setattr(st, k, val)
        self._settings = st
        self._cones = [clarabel.ZeroConeT(self.n_eq), clarabel.NonnegativeConeT(self.n_in)]
        self._solver, self._full_update = None, True

    def set_tick(self, S_R0, S_Hf, g, T1, a, b, c, hum, P_R0) -> None:
        """The numbers fixed for the whole tick (all SCP passes)."""
        n1 = max(self.N - 1, 0)
        self._tick_dirty = True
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
        """Solve with Clarabel's own API; returns (status, x or None).

        The first solve sets Clarabel up; the next one updates all of A and b, and every later
        one only the entries :meth:`set_tick` / :meth:`set_tangent` write (a partial update,
        ``(indices, values)``).  Bit-identical to full updates: Clarabel keeps the scaling of its
        set-up and stores each updated entry as value x that scaling, so an entry rewritten with
        the value it had is stored as it was (only the first update rescales every entry).
        Another solver (``self._own``) gets the pass's matrices as they are, set up afresh."""
        if self._own is not None:
            A = self._A.copy()
            A.data[:] = self._Adata
            return self._own.solve(self._P, self._q, A, self._b, self.n_eq, self.n_in)
        if self._solver is None:
            A = self._A
            A.data[:] = self._Adata
            self._solver = self._clarabel.DefaultSolver(self._P, self._q, A, self._b, self._cones, self._settings)
            self._full_update = True
        elif self._full_update:
            self._solver.update(b=self._b, A=self._Adata)
            self._full_update = False
        else:
            ia, ib = self._upd_tick if self._tick_dirty else self._upd_tan
            upd = {k: _partial(ix, full) for k, ix, full in (("A", ia, self._Adata), ("b", ib, self._b)) if len(ix)}
            if upd:
                self._solver.update(**upd)
        self._tick_dirty = False
        sol = self._solver.solve()
        status = _CLARABEL_STATUS.get(str(sol.status), str(sol.status))
        x = np.asarray(sol.x, dtype=float)
        return status, (x if x.shape == (self.n,) and np.isfinite(x).all() else None)
