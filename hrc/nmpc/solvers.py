"""Which solver runs eqs. (15) and (23), with which options, through which API: the solver
choice kept apart from the MPC's settings (do-mpc's way: its settings, then the solver and a
mapping of solver options).

* The settings: :class:`hrc.params.MPCParams` (horizon N, weights, T_min, ...).
* The solver: one name, ``MPCParams.solver``, among :data:`SOLVERS`, the one list of them
  (:data:`hrc.params.MPC_SOLVERS`: the solvers installed with hrc, each with its Python module,
  its method, its tolerance and why). ``MPCParams.solver_tol`` (None by default) overrides the
  chosen solver's tolerance.
* Its options: :func:`options` maps (solver, tolerance) to the solver's own option names (the
  mapping below: :data:`OPTIONS`), for cvxpy (``backend="cvxpy"``) and for its own API.
* The backend, ``MPCParams.backend``: ``"cvxpy"`` states each problem in cvxpy and hands it to
  the solver; ``"direct"`` (the loop's default) builds eq. (23)'s convex pass by hand once
  (:class:`hrc.nmpc.direct._TrustConic`) and gives its matrices to the solver's own API: Clarabel
  through its data updates (the default, in :mod:`hrc.nmpc.direct`), any other solver of the list
  through :func:`direct_qp` here. Eq. (15)'s direct backend is an exact active-set iteration (OSQP
  only when it does not settle), the same whichever solver is chosen; under ``"cvxpy"`` the
  chosen solver solves eq. (15) too.

Every solver of the list, through either backend, plans within 1e-5 of the default
(``tests/test_solver_settings.py``, on three states of eq. (23), the convex passes they take, and
eq. (15)); measured on the 38 passes of the first 3 s of a C3 trial, within 8.2e-7 of Clarabel's
plans, and over the first 5 s of that trial the speeds v within 1.7e-6 of the default's. The plans
of the default are within 1e-5 of the exact optimum (``tests/test_mpc_bounds.py``), so any of them
is as exact as the package needs. The others cost more per solve than Clarabel's own API (they are
set up afresh at each pass). One exception seen: through cvxpy, HiGHS ended one solve of those 5 s
with kSolveError (whatever the tolerance, presolve on or off); that tick fell back to the shifted
plan, as for any solver fault, and through its own API (the direct backend) HiGHS solved them all.

    hrc trial --participant 3 --condition C3 --mpc-solver OSQP --out out/osqp
"""
from __future__ import annotations

import os
import sys
from collections.abc import Callable

import numpy as np

from hrc.params import MPC_SOLVERS, MPCParams, check_solver

__all__ = ["SOLVERS", "BACKENDS", "OPTIONS", "check", "check_backend", "tolerance", "options", "cvxpy_options",
           "direct_qp", "quiet_highs"]

SOLVERS: tuple[str, ...] = tuple(MPC_SOLVERS)
"""The solvers of eqs. (15) and (23), the default (CLARABEL) first: :data:`hrc.params.MPC_SOLVERS`."""
BACKENDS: tuple[str, ...] = ("direct", "cvxpy")
"""How a problem reaches its solver: hand-built matrices through the solver's own API, or cvxpy."""


def _clarabel(tol: float) -> dict:
    # the gap and feasibility tolerances at tol; the KKT ratio no tighter than 1e-6 (Clarabel's
    # test that the problem is infeasible or unbounded, not a measure of the answer)
    return {"tol_gap_abs": tol, "tol_gap_rel": tol, "tol_feas": tol, "tol_ktratio": min(1e-6, 100 * tol)}


def _osqp(tol: float) -> dict:
    # polish: an exact solve on the active set ADMM found; 20 000 iterations: ADMM converges
    # linearly and needs a few thousand at 1e-9 on eq. (23)
    return {"eps_abs": tol, "eps_rel": tol, "polish": True, "max_iter": 20000}


def _highs(tol: float) -> dict:
    # HiGHS's QP solver is an active-set method: exact on its active set; the tolerances say when
    # a bound or a reduced cost counts as met
    return {"primal_feasibility_tolerance": tol, "dual_feasibility_tolerance": tol}


def _daqp(tol: float) -> dict:
    # an exact dual active-set method; eps_prox < 0: its automatic proximal regularisation, for
    # eq. (23)'s semidefinite cost (v, S_R, T carry no quadratic weight of their own)
    return {"primal_tol": tol, "eps_prox": -1.0}


def _scs(tol: float) -> dict:
    # first-order (ADMM) like OSQP, on the conic form Clarabel takes
    return {"eps_abs": tol, "eps_rel": tol, "max_iters": 100000}


OPTIONS: dict[str, Callable[[float], dict]] = {
    "CLARABEL": _clarabel, "OSQP": _osqp, "HIGHS": _highs, "DAQP": _daqp, "SCS": _scs,
}
"""Each solver's options at a tolerance: ``OPTIONS[name](tol)``, in the solver's own option names
(what cvxpy passes on, and what :func:`direct_qp` sets)."""
assert set(OPTIONS) == set(SOLVERS), "a solver of hrc.params.MPC_SOLVERS needs its options here"


def check(solver) -> str:
    """``solver`` if it is one of :data:`SOLVERS` and installed; ValueError naming the choices
    otherwise (the one check of a name, :func:`hrc.params.check_solver`)."""
    return check_solver(solver, "solver")


def check_backend(backend) -> str:
    """``backend`` if it is one of :data:`BACKENDS`; ValueError naming them otherwise."""
    if not (isinstance(backend, str) and backend in BACKENDS):
        raise ValueError(f"backend = {backend!r:.40} is invalid: must be one of {', '.join(BACKENDS)}")
    return backend


def tolerance(mpc: MPCParams, solver: str | None = None) -> float:
    """The tolerance ``solver`` (default ``mpc.solver``) runs at: ``mpc.solver_tol`` when set, else
    the solver's own of :data:`hrc.params.MPC_SOLVERS`."""
    if not isinstance(mpc, MPCParams):
        raise ValueError(f"mpc = {mpc!r:.60} is invalid: must be an hrc.params.MPCParams (params.mpc)")
    name = mpc.solver if solver is None else check(solver)
    return MPC_SOLVERS[name].tol if mpc.solver_tol is None else mpc.solver_tol


def options(solver: str, tol: float) -> dict:
    """The options of ``solver`` at ``tol`` (:data:`OPTIONS`)."""
    check(solver)
    if not (isinstance(tol, (int, float)) and not isinstance(tol, bool) and 0.0 < tol < 1e-4):
        raise ValueError(f"tol = {tol!r:.40} is invalid: must be a number in (0, 1e-4)")
    return OPTIONS[solver](float(tol))


def cvxpy_options(solver: str, tol: float) -> dict:
    """The keyword arguments of ``cvxpy.Problem.solve`` for ``solver`` at ``tol``."""
    kw = {"solver": solver, "verbose": False, **options(solver, tol)}
    if solver == "HIGHS":
        quiet_highs()                 # its banner printed (to nowhere) once, before cvxpy makes its own
    if solver == "OSQP":
        # cvxpy's warm path (osqp.update) fails "Problem data validation" on eq. (23) and OSQP
        # then silently re-solves the previous tick's data
        kw["warm_start"] = False
    return kw


# --------------------------------------------------------------------------- own APIs

_STATUS = {"solved": "optimal", "solved inaccurate": "optimal_inaccurate", "Optimal": "optimal",
           "infeasible": "infeasible", "primal infeasible": "infeasible", "Infeasible": "infeasible"}


class _QP:
    """min 1/2 x'Px + q'x subject to A x + s = b, s in {0}^n_eq x R+^n_in (Clarabel's form, the
    one :class:`hrc.nmpc.direct._TrustConic` builds) through a solver's own API, set up afresh at
    each solve. ``solve`` returns (status, x or None) with cvxpy's status names."""

    def __init__(self, solver: str, tol: float) -> None:
        self.solver, self.opts = solver, options(solver, tol)

    def solve(self, P, q, A, b, n_eq: int, n_in: int):
        status, x = getattr(self, f"_{self.solver.lower()}")(P.tocsc(), np.asarray(q, float), A.tocsc(),
                                                             np.asarray(b, float), n_eq, n_in)
        x = None if x is None else np.asarray(x, dtype=float)
        ok = x is not None and x.shape == (A.shape[1],) and np.isfinite(x).all()
        return _STATUS.get(status, status), (x if ok else None)

    def _osqp(self, P, q, A, b, n_eq, n_in):
        import osqp
        from scipy import sparse

        m = osqp.OSQP()
        m.setup(sparse.triu(P, format="csc"), q, A, np.r_[b[:n_eq], np.full(n_in, -np.inf)], b,
                verbose=False, **self.opts)
        res = m.solve(raise_error=False)
        return str(res.info.status), res.x

    def _scs(self, P, q, A, b, n_eq, n_in):
        import scs
        from scipy import sparse

        res = scs.SCS({"P": sparse.triu(P, format="csc"), "A": A, "b": b, "c": q}, {"z": n_eq, "l": n_in},
                      verbose=False, **self.opts).solve()
        return str(res["info"]["status"]), res["x"]

    def _daqp(self, P, q, A, b, n_eq, n_in):
        import daqp

        sense = np.r_[np.full(n_eq, 5), np.zeros(n_in)].astype(np.int32)      # 5: an equality row
        lower = np.r_[b[:n_eq], np.full(n_in, -1e30)]
        x, _, flag, _ = daqp.solve(P.toarray(), q, A.toarray(), b, lower, sense, **self.opts)
        return ("optimal" if flag == 1 else f"daqp exit flag {flag}"), x

    def _highs(self, P, q, A, b, n_eq, n_in):
        import highspy as hp
        from scipy import sparse

        n, m, inf = A.shape[1], A.shape[0], hp.kHighsInf
        lp = hp.HighsLp()
        lp.num_col_, lp.num_row_ = n, m
        lp.col_cost_, lp.col_lower_, lp.col_upper_ = q, np.full(n, -inf), np.full(n, inf)
        lp.row_lower_, lp.row_upper_ = np.r_[b[:n_eq], np.full(n_in, -inf)], b
        lp.a_matrix_.format_ = hp.MatrixFormat.kColwise
        lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = A.indptr, A.indices, A.data
        lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = n, m
        H = sparse.tril(P, format="csc")
        hess = hp.HighsHessian()
        hess.dim_, hess.format_ = n, hp.HessianFormat.kTriangular
        hess.start_, hess.index_, hess.value_ = H.indptr, H.indices, H.data
        model = hp.HighsModel()
        model.lp_, model.hessian_ = lp, hess
        h = quiet_highs()
        for k, v in self.opts.items():
            h.setOptionValue(k, v)
        h.passModel(model)
        h.run()
        return h.modelStatusToString(h.getModelStatus()), h.getSolution().col_value


def quiet_highs():
    """A silent ``highspy.Highs``. Its first construction in a process prints a banner on the C
    stdout (``output_flag`` can only be switched off after), which would land in the middle of
    ``hrc trial``'s JSON: that one goes to /dev/null; later ones (cvxpy's too) print nothing."""
    import highspy

    if not _HIGHS_QUIET:
        sys.stdout.flush()
        saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, 1)
            h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
            os.close(null)
        _HIGHS_QUIET.append(True)
    else:
        h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


_HIGHS_QUIET: list = []


def direct_qp(solver: str, tol: float) -> _QP:
    """Eq. (23)'s hand-built convex pass through ``solver``'s own API at ``tol`` (any solver of
    :data:`SOLVERS` but CLARABEL, which :mod:`hrc.nmpc.direct` drives itself with data updates)."""
    if solver == "CLARABEL" or solver not in SOLVERS:
        raise ValueError(f"solver = {solver!r} is invalid here: must be one of {', '.join(SOLVERS[1:])} "
                         "(CLARABEL is hrc.nmpc.direct's own)")
    return _QP(solver, tol)
