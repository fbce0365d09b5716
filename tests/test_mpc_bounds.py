"""The loop-count bounds and checks of issue 19 in the MPC modules, the benchmarks and the power curve:
each refused at the boundary (before any loop, trial or solve), each valid value still accepted."""
from __future__ import annotations

import numpy as np
import pytest

from hrc.book import bench, bench_direct
from hrc.nmpc import model as mpc_model
from hrc.nmpc import problems as nmpc
from hrc.nmpc import reference as mpc_reference
from hrc.params import DEFAULT
from hrc.study import power


def test_human_progress_toy_by_hand_and_its_bound():
    # rate 0.25: two steps of 0.25 reach half a product, then a pause of one step, then moving again
    np.testing.assert_array_equal(nmpc.human_progress_toy(3, rate=0.25, pause=1), [0.0, 0.25, 0.5, 0.5])
    with pytest.raises(ValueError, match=r"n_steps = 1000001 is invalid: must be <= MAX_TOY_STEPS = 1000000"):
        nmpc.human_progress_toy(nmpc.MAX_TOY_STEPS + 1)
    with pytest.raises(ValueError, match=r"pause = 0 is invalid"):      # pause 0 would never resume
        nmpc.human_progress_toy(5, pause=0)
    with pytest.raises(ValueError, match=r"n_steps"):
        nmpc.closed_loop_toy(n_steps=10, S_H=[0.0, 0.1])                 # fewer values than steps


def test_sample_trust_states_bound_and_count():
    assert len(mpc_reference.sample_trust_states(3, np.random.default_rng(0))) == 3
    with pytest.raises(ValueError, match=r"n = 100001 is invalid: must be <= MAX_STATES = 100000"):
        mpc_reference.sample_trust_states(mpc_reference.MAX_STATES + 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"rng = 0 is invalid"):
        mpc_reference.sample_trust_states(1, 0)


def test_nonlinear_trust_solve_names_the_missing_keys():
    st = mpc_reference.sample_trust_states(1, np.random.default_rng(1))[0]
    del st["vh"], st["g"]
    with pytest.raises(ValueError, match=r"state = .* is invalid: .*\(missing: vh, g\)"):
        mpc_reference.nonlinear_trust_solve(st)


def test_trust_mpc_refuses_coefficients_outside_the_model():
    mpc, N = nmpc.TrustMPC(DEFAULT), DEFAULT.mpc.N
    st = dict(S_R0=0.0, S_H0=0.0, S_H=np.zeros(N), vh=np.zeros(N), T0=0.8, P_R0=1.0, P_H0=1.0, g=np.zeros(N))
    with pytest.raises(ValueError, match=r"a \+ b \+ c = 1\.2 must be <= 1"):
        mpc.solve(**st, a=0.8, b=0.2, c=0.2)
    with pytest.raises(ValueError, match=r"a = 1\.0 is invalid"):            # a = 1: trust never forgets
        mpc.solve(**st, a=1.0, b=0.0, c=0.0)
    assert not mpc.solve(**st, a=0.8, b=0.1, c=0.1).fallback


def test_trust_rollout_checks_its_inputs_and_still_follows_eq20():
    N, g = 3, np.zeros(3)
    # g = 0 everywhere: S_R stays, P_R is held at P_R0 = 1; v_ref not needed for T with b = c = 0
    roll = mpc_model.trust_rollout(np.ones(N), 0.0, 0.0, np.zeros(N), np.zeros(N), 0.5, 1.0, 1.0, 0.5, 0.0, 0.0, g)
    np.testing.assert_allclose(roll["T"], [0.5, 0.25, 0.125, 0.0625])      # T(k) = 0.5 T(k-1)
    np.testing.assert_array_equal(roll["P_R"], [1.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"S_H has shape \(2,\)"):
        mpc_model.trust_rollout(np.ones(N), 0.0, 0.0, np.zeros(2), np.zeros(N), 0.5, 1.0, 1.0, 0.5, 0.0, 0.0, g)
    with pytest.raises(ValueError, match=r"a = nan is invalid"):
        mpc_model.trust_rollout(np.ones(N), 0.0, 0.0, np.zeros(N), np.zeros(N), 0.5, 1.0, 1.0, np.nan, 0.0, 0.0, g)
    with pytest.raises(ValueError, match=r"slack = -1\.0 is invalid"):
        mpc_model.trust_cost(np.ones(N), roll, slack=-1.0)


def test_held_P_R_by_hand():
    np.testing.assert_array_equal(mpc_model.held_P_R([0.0, 0.3, 0.0]), [True, False, True])
    with pytest.raises(ValueError, match=r"g = .* is invalid: must be >= 0"):
        mpc_model.held_P_R([0.1, -0.1])


def test_power_n_rep_bound():
    assert len(power.power_seeds([8], 3)[8]) == 3
    assert power.n_trials([8, 12], 2) == 4 * 20 * 2
    with pytest.raises(ValueError, match=r"n_rep = 100001 is invalid: must be <= MAX_REPLICATES = 100000"):
        power.power_seeds([8], power.MAX_REPLICATES + 1)
    with pytest.raises(ValueError, match=r"n_rep = 1000000000 is invalid"):
        power.power_curve(None, ns=[8], n_rep=10**9, resimulate=True)


@pytest.mark.parametrize("call, pattern", [
    (lambda: bench.phri_inputs(0), r"N = 0 is invalid: must be an integer >= 1"),
    (lambda: bench.trust_inputs(15, n=0), r"n = 0 is invalid"),
    (lambda: bench.mpc_timings(horizons=(15,), repeat=0), r"repeat = 0 is invalid"),
    (lambda: bench.mpc_timings(horizons=()), r"horizons = \[\] is invalid"),
    (lambda: bench.quick_tables(n_states=0), r"n_states = 0 is invalid"),
    (lambda: bench.clik_timings(n_steps=bench.MAX_STEPS + 1), r"n_steps = 1000001 is invalid: must be <= 1000000"),
    (lambda: bench_direct.update_cost(15, repeat=0), r"repeat = 0 is invalid"),
    (lambda: bench_direct.direct_split("eq23", N=21), r"N must be <= N_rec = 20"),
])
def test_bench_checks_come_before_the_recorded_trial(call, pattern):
    """Each of these would record a 15-30 s trial before failing, were it checked after."""
    bench.record_mpc_inputs.cache_clear()
    with pytest.raises(ValueError, match=pattern):
        call()
    assert bench.record_mpc_inputs.cache_info().currsize == 0       # no trial was recorded


# --------------------------------------------------------------------------- issue 29: exact enough
def _recorded_passes(max_time: float = 12.0):
    """Every convex pass of eq. (23) the direct backend solved in the first ``max_time`` s of a C3
    trial of participant 3 (seed 0): (the pass's conic QP, A, b, status, Clarabel's x), as the loop
    solved it (``hrc.book.bench_tick.recorded_passes``; the reference below is computed here)."""
    from hrc.book import bench_tick

    return bench_tick.recorded_passes(max_time, participant=3, seed=0)


def test_trust_plans_within_1e5_of_the_exact_optimum_of_each_pass():
    """The owner's rule of issue 29: every eq. (23) plan of the loop's solver (Clarabel, no
    iterative refinement) is within 1e-5 of the exact optimum of its convex pass, found here by an
    active-set method (DAQP, cold: it ends on an exact vertex of the KKT conditions), on the
    passes of a recorded C3 trial. The reference is checked on its own: feasible to 1e-9 and no
    costlier than Clarabel's point."""
    daqp = pytest.importorskip("daqp")
    passes = _recorded_passes()
    assert len(passes) >= 100                      # 12 s of a C3 trial: 120 MPC ticks, some with two passes
    worst = 0.0
    for conic, A, b, status, x in passes:
        assert status in ("optimal", "optimal_inaccurate") and x is not None    # Solved / AlmostSolved: both accepted by the loop
        n_eq, n_in = conic.n_eq, conic.n_in
        H, f = conic._P.toarray(), conic._q
        sense = np.r_[np.full(n_eq, 5), np.zeros(n_in)].astype(np.int32)       # 5: equality rows
        lower = np.r_[b[:n_eq], np.full(n_in, -1e30)]
        x_ref, _, flag, _ = daqp.solve(H, f, A.toarray(), b, lower, sense, eps_prox=-1.0, primal_tol=1e-10)
        assert flag == 1
        x_ref = np.asarray(x_ref)
        r = A @ x_ref - b
        assert np.max(np.abs(r[:n_eq])) < 1e-9 and np.max(r[n_eq:]) < 1e-9      # the reference is feasible
        cost_ref, cost_x = (0.5 * z @ H @ z + f @ z for z in (x_ref, x))
        assert cost_ref <= cost_x + 1e-9                                        # ... and optimal
        v = slice(conic.off["v"], conic.off["v"] + conic.N)
        worst = max(worst, float(np.max(np.abs(x[v] - x_ref[v]))))
    assert worst < 1e-5, f"a plan is {worst:.2e} from the exact optimum of its pass"


def test_eq23_predictions_are_the_exact_rollout_computed_when_read():
    """TrustMPC's ``predicted`` (a _LazyRollout: T_model at once, the exact rollout on first use)
    holds what trust_rollout gives for the plan and the inputs the solve had, computed here
    independently, even when the caller's arrays change after the solve; reading T_model computes
    nothing; it reads, iterates and pickles as the plain dict it stands for."""
    import pickle

    m = nmpc.TrustMPC(DEFAULT)
    N = m.N
    S_H, vh, g = np.linspace(0.12, 0.4, N), np.full(N, 0.1), np.full(N, 0.02)
    args = (0.1, 0.1, S_H, vh, 0.8, 0.8, 0.8, 0.5, 0.25, 0.25, g)
    res = m.solve(*args)
    want = mpc_model.trust_rollout(res.plan, *args, params=DEFAULT)
    pred = res.predicted
    S_H[:] = 0.0                                             # the caller reuses its arrays
    assert isinstance(pred, dict) and pred and "T" in pred and "nope" not in pred
    assert len(pred["T_model"]) == N + 1 and pred.__dict__["_compute"] is not None     # nothing computed yet
    for key in ("S_R", "S_H", "P_R", "P_H", "T"):
        np.testing.assert_array_equal(pred[key], want[key])
    assert list(pred) == ["S_R", "S_H", "P_R", "P_H", "T", "T_model"]
    assert type(pickle.loads(pickle.dumps(pred))) is dict and pickle.loads(pickle.dumps(pred)).keys() == pred.keys()
    with pytest.raises(KeyError):
        pred["nope"]
    bad = m.solve(0.1, 0.1, S_H, vh, 1.5, 0.8, 0.8, 0.5, 0.25, 0.25, g)     # T0 outside [0, 1]: no rollout
    assert bad.fallback and "T0" in bad.status
