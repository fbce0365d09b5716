"""Settings apart from solvers (issue 32): one list of the solvers of eqs. (15) and (23)
(hrc.params.MPC_SOLVERS), each with its options and tolerance (hrc.nmpc.solvers), reachable
through either backend and from the command line of every command that runs trials."""
from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib.util
import io
import json

import numpy as np
import pytest

from hrc import __main__ as cli
from hrc import nmpc
from hrc import params as P
from hrc.nmpc import direct, solvers
from hrc.params import DEFAULT

SOLVERS = solvers.SOLVERS
N = DEFAULT.mpc.N
# The tolerance of "the same plan": the default's plans of eq. (23) are within 1e-5 of the exact
# optimum of each convex pass (tests/test_mpc_bounds.py, the owner's "exact enough"); every solver
# of the list, at its own tolerance, lands within ~1e-6 of it (8.2e-7 the largest difference from
# Clarabel's plan on the 38 passes of a recorded 3 s C3 trial), so two of them agree within 1e-5.
SAME_PLAN = 1e-5


def _with(**mpc) -> P.Params:
    return dataclasses.replace(DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, **mpc))


def _states():
    """Three states of eq. (23): trust well above T_min, one the bound T >= T_min shapes (trust
    falling towards it), and one below it from the start (the soft bound's slack active)."""
    g = np.full(N, nmpc.progress_gain(0.5, DEFAULT))
    base = dict(S_R0=0.10, S_H0=0.15, S_H=0.15 + 0.01 * np.arange(1, N + 1), vh=np.full(N, 0.3),
                a=0.8, b=0.1, c=0.1, g=g)
    return [dict(base, T0=0.80, P_R0=0.90, P_H0=0.90), dict(base, T0=0.60, P_R0=0.40, P_H0=0.50),
            dict(base, T0=0.56, P_R0=0.30, P_H0=0.40)]


@pytest.fixture(scope="module")
def default_plans():
    """The default's (Clarabel, direct) plans of the three states, and every convex pass it solved
    (its QP as :class:`hrc.nmpc.direct._TrustConic` built it, and Clarabel's x)."""
    passes, orig = [], direct._TrustConic.solve

    def recording(self):
        status, x = orig(self)
        A = self._A.copy()
        A.data[:] = self._Adata
        passes.append((self._P.copy(), self._q.copy(), A, self._b.copy(), self.n_eq, self.n_in, self.off, x))
        return status, x

    direct._TrustConic.solve = recording
    try:
        mpc = nmpc.TrustMPC(DEFAULT)            # one controller: each solve starts from the plan before
        plans = [mpc.solve(**s) for s in _states()]
    finally:
        direct._TrustConic.solve = orig
    return plans, passes


def test_one_list_of_installed_solvers_each_with_its_options():
    import cvxpy as cp

    assert SOLVERS == tuple(P.MPC_SOLVERS) and SOLVERS[0] == DEFAULT.mpc.solver == "CLARABEL"
    assert set(SOLVERS) == {"CLARABEL", "OSQP", "HIGHS", "DAQP", "SCS"}
    # independently of our table: cvxpy finds each of them installed here, and each module imports
    assert set(SOLVERS) <= set(cp.installed_solvers())
    for name, spec in P.MPC_SOLVERS.items():
        assert importlib.util.find_spec(spec.module) is not None, name
        assert spec.source.startswith("chosen:") and 0 < spec.tol < 1e-4, name
        opts = solvers.options(name, 1e-7)
        assert 1e-7 in opts.values(), (name, opts)                 # the tolerance reaches its own option names
        assert solvers.options(name, spec.tol) == solvers.OPTIONS[name](spec.tol)
    assert nmpc.SOLVERS is SOLVERS                                   # not written twice
    assert "ECOS" not in SOLVERS and importlib.util.find_spec("ecos") is None   # not installed, not listed


def test_the_default_is_clarabel_at_1e_13_through_its_own_api():
    mpc = nmpc.TrustMPC(DEFAULT)
    assert mpc.backend == "direct" and mpc.solver == "CLARABEL" and mpc._conic._own is None
    assert solvers.tolerance(DEFAULT.mpc) == 1e-13 and DEFAULT.mpc.solver_tol is None
    st = mpc._conic._settings
    assert (st.tol_gap_abs, st.tol_gap_rel, st.tol_feas, st.tol_ktratio) == (1e-13, 1e-13, 1e-13, 100 * 1e-13)


@pytest.mark.parametrize("name", SOLVERS)
def test_each_solver_agrees_with_the_default_on_eq_23(name, default_plans):
    plans, passes = default_plans
    assert all(p.status == "optimal" and not p.fallback for p in plans)
    assert plans[0].slack == 0.0 and plans[2].slack > 0.0           # the soft bound active in the last
    for backend in solvers.BACKENDS:
        mpc = nmpc.TrustMPC(_with(solver=name, backend=backend))
        assert mpc.solver == name and mpc.backend == backend
        if backend == "direct":
            assert (mpc._conic._own is None) == (name == "CLARABEL")
            if name != "CLARABEL":
                assert mpc._conic._own.solver == name
        for state, ref in zip(_states(), plans):
            got = mpc.solve(**state)
            assert got.status in ("optimal", "optimal_inaccurate") and not got.fallback, (name, backend, got.status)
            assert np.max(np.abs(got.plan - ref.plan)) <= SAME_PLAN, (name, backend)
    if name != "CLARABEL":                                          # each recorded pass through its own API
        qp = solvers.direct_qp(name, solvers.tolerance(_with(solver=name).mpc))
        for Pm, q, A, b, n_eq, n_in, off, x in passes:
            status, y = qp.solve(Pm, q, A, b, n_eq, n_in)
            v = slice(off["v"], off["v"] + N)
            assert status == "optimal" and np.max(np.abs(y[v] - x[v])) <= SAME_PLAN, name


@pytest.mark.parametrize("name", SOLVERS)
def test_each_solver_agrees_with_the_default_on_eq_15(name):
    g = np.full(N, nmpc.progress_gain(0.5, DEFAULT))
    S_H = 0.15 + 0.012 * np.arange(1, N + 1)
    ref = nmpc.PHRIMPC(DEFAULT).solve(0.1, S_H, g)                  # exact: the active-set iteration
    got = nmpc.PHRIMPC(_with(solver=name, backend="cvxpy"), polish=False).solve(0.1, S_H, g)
    assert got.status == "optimal" and np.max(np.abs(got.plan - ref.plan)) <= SAME_PLAN


def test_the_solver_tolerance():
    assert [solvers.tolerance(_with(solver=n).mpc) for n in SOLVERS] == [P.MPC_SOLVERS[n].tol for n in SOLVERS]
    assert solvers.tolerance(_with(solver="OSQP", solver_tol=1e-7).mpc) == 1e-7
    for p in (_with(solver_tol=1e-8), DEFAULT):                      # a number or null through params.json
        assert P.Params.from_json(p.to_json()) == p
    assert json.loads(DEFAULT.to_json())["mpc"]["solver_tol"] is None
    for bad in (1e-3, 0.0, -1e-9, float("nan"), True, "1e-9"):
        with pytest.raises(ValueError, match=r"MPCParams\.solver_tol"):
            P.MPCParams(solver_tol=bad)
    with pytest.raises(ValueError, match=r"mpc\.solver_tol = 'x' is invalid: must be a number or null"):
        P.Params.from_json('{"mpc": {"solver_tol": "x"}}')


CHOICES = r"must be one of CLARABEL, OSQP, HIGHS, DAQP, SCS"


@pytest.mark.parametrize("bad", ["ECOS", "no-such-solver", "", "clarabel ", 3])
def test_an_unknown_or_uninstalled_solver_is_refused_naming_the_choices(bad):
    with pytest.raises(ValueError, match=r"MPCParams\.solver = .* is invalid: (must be a string|" + CHOICES + ")"):
        P.MPCParams(solver=bad)
    with pytest.raises(ValueError, match=r"solver"):
        nmpc.TrustMPC(DEFAULT, solver=bad)
    with pytest.raises(ValueError, match=r"solver"):
        nmpc.PHRIMPC(DEFAULT, solver=bad, backend="cvxpy")


def test_a_listed_solver_that_is_not_installed_says_so(monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(P, "_installed", {})                         # forget what was found
    monkeypatch.setattr(importlib.util, "find_spec", lambda m, *a: None if m == "highspy" else real(m, *a))
    with pytest.raises(ValueError, match=r"MPCParams\.solver = 'HIGHS' is invalid: its module highspy is not "
                                         r"installed \(pip install highspy\)"):
        P.MPCParams(solver="HIGHS")
    assert P.MPCParams(solver="OSQP").solver == "OSQP"


def test_a_bad_backend_names_the_choices():
    with pytest.raises(ValueError, match=r"MPCParams\.backend = 'gpu' is invalid: must be 'direct' or 'cvxpy'"):
        P.MPCParams(backend="gpu")
    with pytest.raises(ValueError, match=r"backend = 'gpu' is invalid: must be one of direct, cvxpy"):
        nmpc.TrustMPC(DEFAULT, backend="gpu")


# --------------------------------------------------------------------------- the command line
TRIAL_COMMANDS = ("trial", "study", "calibrate", "power", "play")


def _sub(name: str) -> argparse.ArgumentParser:
    (action,) = [a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction)]
    return action.choices[name]


def _required(name: str) -> list[str]:
    return {"trial": ["--participant", "0", "--condition", "C3", "--out", "o"], "study": ["--out", "o"],
            "calibrate": [], "power": ["--out", "o"], "play": ["--condition", "C3", "--out", "o"]}[name]


@pytest.mark.parametrize("name", TRIAL_COMMANDS)
def test_every_trial_command_takes_params_and_mpc_solver(name, tmp_path):
    sub = _sub(name)
    options = {o for a in sub._actions for o in a.option_strings}
    assert {"--params", "--mpc-solver"} <= options, name
    help_text = " ".join(sub.format_help().split())
    assert "CLARABEL, OSQP, HIGHS, DAQP, SCS" in help_text
    f = tmp_path / "p.json"
    f.write_text('{"mpc": {"N": 12, "solver": "OSQP"}}')
    args = sub.parse_args([*_required(name), "--params", str(f), "--mpc-solver", "highs"])
    got = cli.settings(args)
    assert got.mpc.N == 12 and got.mpc.solver == "HIGHS"              # the file, then the flag over it
    args = sub.parse_args([*_required(name), "--params", str(f)])
    assert cli.settings(args).mpc.solver == "OSQP"
    assert cli.settings(sub.parse_args(_required(name))) == DEFAULT
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit):
        sub.parse_args([*_required(name), "--mpc-solver", "ECOS"])
    assert "--mpc-solver" in err.getvalue() and "CLARABEL, OSQP, HIGHS, DAQP, SCS" in err.getvalue()


class _Stop(Exception):
    pass


@pytest.mark.parametrize("argv, target", [
    (["study", "--out", "{tmp}/o"], "hrc.study.design.run_study"),
    (["calibrate", "--model", "{tmp}/m.json"], "hrc.study.design.run_study"),
    (["power", "--workers", "1", "--out", "{tmp}/o"], "hrc.study.power.power_curve")])
def test_study_calibrate_power_run_their_trials_under_the_settings(argv, target, tmp_path, monkeypatch):
    seen = {}

    def stop(*a, **kw):
        seen.update(kw)
        raise _Stop

    monkeypatch.setattr(target, stop)
    f = tmp_path / "p.json"
    f.write_text('{"mpc": {"N": 12}}')
    with pytest.raises(_Stop):
        cli.main([a.format(tmp=tmp_path) for a in argv] + ["--params", str(f), "--mpc-solver", "DAQP"])
    assert seen["params"].mpc.solver == "DAQP" and seen["params"].mpc.N == 12


def test_a_trial_with_mpc_solver_osqp_runs_and_records_osqp(tmp_path, monkeypatch):
    calls = []
    orig = solvers._QP.solve

    def spy(self, *a):
        calls.append(self.solver)
        return orig(self, *a)

    monkeypatch.setattr(solvers._QP, "solve", spy)
    out = tmp_path / "t"
    with contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["trial", "--participant", "0", "--population", "2", "--condition", "C3",
                         "--max-time", "0.5", "--mpc-solver", "OSQP", "--out", str(out)])
    assert code == 0
    assert calls and set(calls) == {"OSQP"}                          # eq. (23)'s passes went to OSQP
    assert json.loads((out / "params.json").read_text())["mpc"]["solver"] == "OSQP"
    assert json.loads((out / "run.json").read_text())["mpc_solver"] == "OSQP"
