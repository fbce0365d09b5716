"""Trust model: eqs. (20)-(22) against hand-computed values, v_ref(S) properties."""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrc import trust
from hrc.params import DEFAULT, TrustParams
from hrc.trust import TrustState, human_performance, robot_performance, trust_step, v_ref, v_ref_slope

TP = DEFAULT.trust  # w1 = w2 = w3 = w4 = 0.5, P_bar = 1, v_H_bar = 1 m/s


# ---------------------------------------------------------------- eq. (21)
def test_human_performance_by_hand():
    # robot leads by 0.2: 1 - 0.5*0.2 - 0.5*|0.5 - 0.3| = 0.8
    assert human_performance(0.6, 0.4, 0.5, 0.3, TP) == pytest.approx(0.8, abs=1e-12)
    # human leads: the lag term is switched off by H: 1 - 0.5*0.2 = 0.9
    assert human_performance(0.4, 0.6, 0.5, 0.3, TP) == pytest.approx(0.9, abs=1e-12)
    # other weights and v_H_bar = 2 m/s: 1 - 0.3*0.5 - 0.7*|1.0/2 - 0.4| = 0.78
    tp = TrustParams(w1=0.3, w2=0.7, v_H_bar=2.0)
    assert human_performance(0.7, 0.2, 1.0, 0.4, tp) == pytest.approx(0.78, abs=1e-12)


def test_heaviside_switch_at_equal_progress():
    S_H, vh, vr = 0.5, 0.2, 0.2                       # speed term 0
    at = human_performance(S_H, S_H, vh, vr, TP)
    assert at == 1.0                                  # H(0) = 0 and the gap is 0 anyway
    eps = 1e-4
    right = human_performance(S_H + eps, S_H, vh, vr, TP)   # robot just ahead: slope -w1
    left = human_performance(S_H - eps, S_H, vh, vr, TP)    # robot just behind: slope 0
    assert (right - at) / eps == pytest.approx(-TP.w1, abs=1e-9)
    assert left == at
    # vectorised across the switch
    got = human_performance(np.array([0.3, 0.5, 0.7]), 0.5, vh, vr, TP)
    np.testing.assert_allclose(got, [1.0, 1.0, 0.9], atol=1e-12)


# ---------------------------------------------------------------- eq. (22)
def test_robot_performance_by_hand():
    # |S_R - S_H| counts both ways: 1 - 0.5*0.2 - 0.5*|0.5 - 0.3| = 0.8
    assert robot_performance(0.6, 0.4, 0.5, 0.3, TP) == pytest.approx(0.8, abs=1e-12)
    assert robot_performance(0.4, 0.6, 0.5, 0.3, TP) == pytest.approx(0.8, abs=1e-12)
    # v_bar_R = 2: 1 - 0.5*0 - 0.5*|1.0/2 - 0.9| = 0.8
    assert robot_performance(1.0, 1.0, 1.0, 0.9, TP, v_bar_R=2.0) == pytest.approx(0.8, abs=1e-12)
    tp = TrustParams(w3=0.8, w4=0.2)
    # 1 - 0.8*0.25 - 0.2*|0 - 0.5| = 0.7
    assert robot_performance(0.25, 0.5, 0.0, 0.5, tp) == pytest.approx(0.7, abs=1e-12)


@pytest.mark.parametrize("fn", [human_performance, robot_performance])
def test_performance_rejects_nan(fn):
    with pytest.raises(ValueError, match="must be finite"):
        fn(np.nan, 0.2, 0.3, 0.4, TP)


# ---------------------------------------------------------------- eq. (20)
def test_trust_step_by_hand():
    # 0.8*0.8 + 0.1*0.5 + 0.1*1.0 = 0.79
    assert trust_step(0.8, 0.5, 1.0, 0.8, 0.1, 0.1) == pytest.approx(0.79, abs=1e-12)
    np.testing.assert_allclose(trust_step(np.array([0.0, 1.0]), 1.0, 0.0, 0.5, 0.2, 0.3), [0.2, 0.7])
    with pytest.raises(ValueError, match="T_prev"):
        trust_step(np.nan, 0.5, 0.5, 0.8, 0.1, 0.1)
    with pytest.raises(ValueError, match="a = "):
        trust_step(0.5, 0.5, 0.5, float("nan"), 0.1, 0.1)


def test_trust_recursion_matches_closed_form():
    # constant performances p_R, p_H: T(k) = a^k T0 + (1 - a^k)/(1 - a) (b p_R + c p_H)
    a, b, c, T0, pR, pH = 0.7, 0.2, 0.05, 0.3, 0.9, 0.6
    T = T0
    for k in range(1, 40):
        T = trust_step(T, pR, pH, a, b, c)
        assert T == pytest.approx(a**k * T0 + (1 - a**k) / (1 - a) * (b * pR + c * pH), abs=1e-12)


def test_trust_state_indexing_and_average():
    p = dataclasses.replace(DEFAULT, paths=dataclasses.replace(DEFAULT.paths, avg_window=3))
    st_ = TrustState(p)
    a, b, c, T0 = TP.a, TP.b, TP.c, TP.T0
    # T(1) uses P(0) = P_bar = 1, whatever the tick-0 inputs: 0.8*0.8 + 0.1 + 0.1 = 0.84
    assert st_.update(0.6, 0.4, 0.5, 0.3) == pytest.approx(0.84, abs=1e-12)
    PR1 = 1 - 0.5 * 0.2 - 0.5 * abs(0.5 - v_ref(0.6))
    PH1 = 1 - 0.5 * 0.2 - 0.5 * abs(0.3 - v_ref(0.4))
    assert (st_.P_R, st_.P_H) == pytest.approx((PR1, PH1), abs=1e-12)
    T2 = a * 0.84 + b * PR1 + c * PH1
    assert st_.update(0.6, 0.6, 0.0, 0.0) == pytest.approx(T2, abs=1e-12)
    assert st_.T_avg == pytest.approx((T0 + 0.84 + T2) / 3, abs=1e-12)
    st_.update(0.6, 0.6, 0.0, 0.0)
    assert st_.T_avg == pytest.approx((0.84 + T2 + st_.T) / 3, abs=1e-12)   # window of 3
    with pytest.raises(ValueError, match="a < 1"):
        TrustState(DEFAULT, a=1.0)


# ---------------------------------------------------------------- v_ref(S)
def test_v_ref_in_unit_interval_and_periodic():
    S = np.linspace(0, 3, 3001)
    v = v_ref(S)
    assert v.shape == S.shape and v.min() >= 0.0 and v.max() <= 1.0
    np.testing.assert_allclose(v_ref(S + 1.0), v, atol=1e-12)
    np.testing.assert_allclose(v_ref(S + 7.0), v, atol=1e-9)
    assert isinstance(v_ref(0.3), float)
    with pytest.raises(ValueError, match="S must be finite"):
        v_ref([0.1, np.nan])


def test_v_ref_smooth_slope_matches_finite_difference():
    S = np.linspace(0, 1, 101)
    h = 1e-6
    fd = (v_ref(S + h) - v_ref(S - h)) / (2 * h)
    np.testing.assert_allclose(v_ref_slope(S), fd, atol=1e-6)
    # smooth: the slope itself is continuous (second differences small on a fine grid)
    g = np.linspace(0, 1, 20001)
    assert np.max(np.abs(np.diff(v_ref_slope(g)))) < 0.05


@settings(max_examples=200, deadline=None)
@given(st.floats(min_value=0.0, max_value=50.0))
def test_v_ref_property_range(S):
    v = v_ref(S)
    assert 0.0 <= v <= 1.0
    assert v == pytest.approx(v_ref(S % 1.0), abs=1e-9)


def test_v_ref_asset_out_of_range_is_rejected(tmp_path):
    f = tmp_path / "bad.json"
    f.write_text('{"period": 1.0, "a0": 0.9, "cos": [0.3], "sin": [0.0]}')
    with pytest.raises(ValueError, match="leave \\[0, 1\\]"):
        trust.load_v_ref(str(f))


# ---------------------------------------------------------------- identification of a, b, c
from hrc.trust import identify, report_to_unit, simulate_reports, unit_to_report  # noqa: E402


def test_report_scales():
    assert report_to_unit(4, (1, 7)) == pytest.approx(0.5)
    assert report_to_unit(73) == pytest.approx(0.73)
    np.testing.assert_array_equal(unit_to_report(np.array([0.734, -0.2, 1.3])), [73, 0, 100])
    assert unit_to_report(0.5, (1, 7)) == 4.0


@pytest.mark.parametrize("abc", [(0.8, 0.1, 0.1), (0.6, 0.3, 0.05), (0.9, 0.02, 0.08)])
def test_identification_recovers_true_coefficients(abc):
    rng = np.random.default_rng(11)
    d = simulate_reports(abc, 3000, rng)
    fits = {m: identify(d.T_report, d.P_R, d.P_H, m) for m in ("ols", "arx", "constrained")}
    for m, f in fits.items():
        np.testing.assert_allclose(f.abc, abc, atol=0.02, err_msg=m)
    # statsmodels' ARX (AutoReg, conditional likelihood) is the same least-squares problem
    np.testing.assert_allclose(fits["arx"].abc, fits["ols"].abc, atol=1e-6)


def test_ols_matches_normal_equations_and_statsmodels_ols():
    sm = pytest.importorskip("statsmodels.api")
    rng = np.random.default_rng(3)
    d = simulate_reports((0.7, 0.2, 0.1), 40, rng)
    T, PR, PH = d.T_report.to_numpy(), d.P_R.to_numpy(), d.P_H.to_numpy()
    X = np.column_stack([T[:-1], PR[:-1], PH[:-1]])
    theta_ne = np.linalg.solve(X.T @ X, X.T @ T[1:])               # normal equations by hand
    theta_sm = sm.OLS(T[1:], X).fit().params                        # statsmodels OLS, no constant
    for m in ("ols", "arx"):
        np.testing.assert_allclose(identify(T, PR, PH, m).abc, theta_ne, atol=1e-9)
    np.testing.assert_allclose(theta_sm, theta_ne, atol=1e-9)


def test_constrained_fit_respects_bounds():
    # a sequence generated with a negative c: OLS finds it, the constrained fit puts it at 0
    rng = np.random.default_rng(5)
    PR, PH = rng.uniform(0.3, 1, 300), rng.uniform(0.3, 1, 300)
    T = np.empty(300)
    T[0] = 0.5
    for j in range(1, 300):
        T[j] = 0.7 * T[j - 1] + 0.4 * PR[j - 1] - 0.1 * PH[j - 1]
    assert identify(T, PR, PH, "ols").c == pytest.approx(-0.1, abs=1e-9)
    f = identify(T, PR, PH, "constrained")
    assert f.c == 0.0 and f.a >= 0 and f.b >= 0 and f.a < 1
    # c pinned at 0 and a + b = 1 active (the data's a + b = 1.1): one free coefficient,
    # a = argmin |a T + (1 - a) P_R - y|^2, by hand
    assert f.a + f.b == pytest.approx(1.0, abs=1e-9)
    u, r = T[:-1] - PR[:-1], T[1:] - PR[:-1]
    assert f.a == pytest.approx(u @ r / (u @ u), abs=1e-6)


def test_constrained_fit_stays_in_the_domain_sum():
    # coefficients outside the domain (a + b + c = 1.1): the fit lands on the face a + b + c = 1,
    # where it is least squares with one equality constraint, solved here through its KKT system
    rng = np.random.default_rng(9)
    PR, PH = rng.uniform(0.3, 1, 200), rng.uniform(0.3, 1, 200)
    T = np.empty(200)
    T[0] = 0.5
    for j in range(1, 200):
        T[j] = 0.75 * T[j - 1] + 0.2 * PR[j - 1] + 0.15 * PH[j - 1] + 0.01 * rng.standard_normal()
    ols = identify(T, PR, PH, "ols")
    assert sum(ols.abc) > 1.05
    f = identify(T, PR, PH, "constrained")
    assert sum(f.abc) == pytest.approx(1.0, abs=1e-9) and min(f.abc) > 0
    X, y = np.column_stack([T[:-1], PR[:-1], PH[:-1]]), T[1:]
    K = np.block([[2 * X.T @ X, np.ones((3, 1))], [np.ones((1, 3)), np.zeros((1, 1))]])
    kkt = np.linalg.solve(K, np.r_[2 * X.T @ y, 1.0])[:3]
    np.testing.assert_allclose(f.abc, kkt, atol=1e-6)


def test_individual_T_min_by_hand():
    from hrc.trust import individual_T_min
    PR, PH = np.linspace(0.3, 1.0, 11), np.linspace(0.4, 1.0, 11)
    steady = (0.1 * PR + 0.1 * PH) / 0.2                        # a = 0.8, b = c = 0.1
    assert individual_T_min((0.8, 0.1, 0.1), PR, PH) == pytest.approx(np.quantile(steady, 0.1))
    assert individual_T_min((0.8, 0.1, 0.1), PR + 0.6, PH + 0.6) == DEFAULT.mpc.T_min   # capped
    with pytest.raises(ValueError, match=r"a \+ b \+ c"):
        individual_T_min((0.8, 0.2, 0.1), PR, PH)


def test_identification_error_shrinks_with_trials():
    from hrc.trust import identification_error
    df = identification_error((0.8, 0.1, 0.1), [10, 200], 30, np.random.default_rng(2))
    e10, e200 = df.err_max_median
    assert e200 < e10 / 2


def test_identify_rejects_bad_input():
    with pytest.raises(ValueError, match="method"):
        identify([0.5] * 5, [0.5] * 5, [0.5] * 5, "sarimax")
    with pytest.raises(ValueError, match="need >= 4"):
        identify([0.5] * 3, [0.5] * 3, [0.5] * 3)
    with pytest.raises(ValueError, match="same length"):
        identify([0.5] * 5, [0.5] * 4, [0.5] * 5)


# ---------------------------------------------------------------- the training block in the cell
def _log(c_h, phase, P_R, P_H):
    import pandas as pd
    return pd.DataFrame({"t": 0.01 * np.arange(len(c_h)), "c_h": c_h, "human_phase": phase, "P_R": P_R, "P_H": P_H})


def test_product_performance_on_a_hand_made_log():
    from hrc.trust import product_performance
    # product 1: reach out, grasp, back (c_h 0 -> 2), assemble: rows 0..5; the next reach_out (row 6)
    # starts product 2: rows 6..8, ended by the row 'done' with c_h = 4
    c_h = [0, 0, 1, 1, 2, 2, 2, 2, 3, 4]
    phase = ["reach_out", "reach_out", "grasp", "reach_back", "assemble", "wait", "reach_out", "reach_out",
             "reach_back", "done"]
    P_R = [1.0, 0.5, 0.5, 0.6, 0.6, 0.7, 0.8, 0.2, 0.3, 0.4]
    P_H = [1.0, 0.9, 0.9, 0.9, 0.8, 0.8, 0.8, 0.5, 0.5, 0.5]
    d = product_performance(_log(c_h, phase, P_R, P_H))
    assert list(d["product"]) == [1, 2] and list(d["n_ticks"]) == [6, 3]
    assert d["P_R"].tolist() == pytest.approx([(1.0 + 0.5 + 0.5 + 0.6 + 0.6 + 0.7) / 6, (0.8 + 0.2 + 0.3) / 3])
    assert d["P_H"].tolist() == pytest.approx([(1.0 + 0.9 * 3 + 0.8 * 2) / 6, (0.8 + 0.5 + 0.5) / 3])
    assert d["t_end"].tolist() == pytest.approx([0.06, 0.09])


def test_product_performance_when_the_next_reach_starts_withdrawn():
    from hrc.trust import product_performance
    # the worker withdraws from the gripper as product 2's reach starts: product 1 ends when the
    # hand has reached the bin again (c_h = 3), row 4, the first of product 2, which does not finish
    d = product_performance(_log([0, 1, 2, 2, 3, 3], ["reach_out", "grasp", "assemble", "withdraw", "grasp", "grasp"],
                                 [0.2, 0.4, 0.6, 0.8, 1.0, 0.0], [0.5] * 6))
    assert list(d["n_ticks"]) == [4] and d["P_R"].iloc[0] == pytest.approx(0.5)
    assert len(product_performance(_log([0, 1], ["reach_out", "grasp"], [1, 1], [1, 1]))) == 0
    with pytest.raises(ValueError, match="trial log"):
        product_performance(_log([0], ["reach_out"], [1], [1]).drop(columns="c_h"))


def test_report_trust_is_eq_20_on_the_product_averages():
    from hrc.trust import report_trust
    PR, PH = np.array([0.9, 0.4, 0.7]), np.array([0.8, 0.8, 0.6])
    d = report_trust((0.6, 0.3, 0.1), PR, PH, np.random.default_rng(0), T0=0.5, noise=0.0)
    T1 = 0.6 * 0.5 + 0.3 * 0.9 + 0.1 * 0.8          # 0.65
    T2 = 0.6 * T1 + 0.3 * 0.4 + 0.1 * 0.8            # 0.59
    T3 = 0.6 * T2 + 0.3 * 0.7 + 0.1 * 0.6            # 0.624
    assert d["T_true"].tolist() == pytest.approx([0.65, 0.59, 0.624])
    assert [T1, T2, T3] == pytest.approx([0.65, 0.59, 0.624])
    assert d["report"].tolist() == [65, 59, 62] and d["T_report"].tolist() == pytest.approx([0.65, 0.59, 0.62])
    # report noise: the latent trust is untouched, the reports scatter by the noise
    n = report_trust((0.6, 0.3, 0.1), np.full(4000, 0.7), np.full(4000, 0.7), np.random.default_rng(1), T0=0.7,
                     noise=0.05)
    assert n["T_true"].to_numpy() == pytest.approx(0.7)
    assert np.std(n["T_report"] - n["T_true"]) == pytest.approx(np.sqrt(0.05 ** 2 + 0.01 ** 2 / 12), rel=0.05)


def test_identify_with_the_products_own_performances():
    # noise-free reports driven by the same product's performances: lag=0 recovers a, b, c exactly,
    # and a, b, c solve the three equations of products 2-4 by hand
    from hrc.trust import report_trust
    rng = np.random.default_rng(4)
    PR, PH = rng.uniform(0.3, 1, 12), rng.uniform(0.4, 1, 12)
    T = report_trust((0.7, 0.2, 0.1), PR, PH, rng, T0=0.8, noise=0.0)["T_true"].to_numpy()
    for m in ("ols", "arx", "constrained"):
        np.testing.assert_allclose(identify(T, PR, PH, m, lag=0).abc, (0.7, 0.2, 0.1), atol=1e-6, err_msg=m)
    X = np.column_stack([T[0:3], PR[1:4], PH[1:4]])
    np.testing.assert_allclose(np.linalg.solve(X, T[1:4]), (0.7, 0.2, 0.1), atol=1e-9)
    with pytest.raises(ValueError, match="lag"):
        identify(T, PR, PH, "ols", lag=2)


def test_T_min_from_reports_by_hand():
    from hrc.trust import T_min_from_reports
    T = np.array([0.6, 0.7, 0.5, 0.8, 0.9])
    nominal = np.array([True, True, False, True, True])
    # lower quartile of 0.6, 0.7, 0.8, 0.9 (linear interpolation): 0.6 + 0.75 * 0.1
    assert T_min_from_reports(T, nominal) == pytest.approx(0.675)
    assert T_min_from_reports(T) == pytest.approx(0.6)                     # of all five: 0.5, 0.6, ... -> 0.6
    assert T_min_from_reports(T, nominal, q=0.5) == pytest.approx(0.75)
    assert T_min_from_reports(np.ones(3)) == pytest.approx(1 - 1e-6)       # kept below T_bar
    with pytest.raises(ValueError, match="nominal"):
        T_min_from_reports(T, np.zeros(5, bool))
    with pytest.raises(ValueError, match="nominal"):
        T_min_from_reports(T, [1, 0, 1, 1, 1])


# ---------------------------------------------------------------- fitting v_ref
def test_fit_v_ref_recovers_a_known_series():
    from hrc.trust import Fourier, fit_v_ref
    true = Fourier(0.5, (0.0, -0.3, 0.05), (0.02, 0.0, -0.04))
    S = np.random.default_rng(0).uniform(0, 3, 500)
    f = fit_v_ref(S, true(S), n_harmonics=3)
    np.testing.assert_allclose([f.a0, *f.cos, *f.sin], [0.5, 0.0, -0.3, 0.05, 0.02, 0.0, -0.04], atol=1e-6)


def test_fit_v_ref_keeps_the_unit_interval():
    from hrc.trust import fit_v_ref
    S = np.linspace(0, 1, 400, endpoint=False)
    v = 1.3 * np.sin(2 * np.pi * S) ** 2          # peaks at 1.3 and touches 0: must be squeezed
    f = fit_v_ref(S, v, n_harmonics=4, margin=1e-3)
    g = f(np.linspace(0, 1, 5001))
    assert g.min() >= 0.0 and g.max() <= 1.0
    assert g.max() > 0.95                          # but still reaches up to the bound


def test_shipped_v_ref_matches_a_refit_from_the_experts(tmp_path):
    pytest.importorskip("hrc.human")
    from hrc.trust import load_v_ref, refit_v_ref_asset
    info = refit_v_ref_asset(tmp_path / "v.json")
    g = np.linspace(0, 1, 201)
    # a stale asset (the human model changed) shows up here: rerun `python -m hrc fit-vref`
    assert np.max(np.abs(load_v_ref(str(tmp_path / "v.json"))(g) - v_ref(g))) < 0.05
    assert info["rmse_in_progress"] < 0.15
    assert info["rmse_floor_binned"] <= info["rmse_in_progress"]


# ---------------------------------------------------------------- Fig. 11 helpers
def test_regions_from_a_hand_made_progress_log():
    import pandas as pd

    from hrc.figures.trust import fig11, regions
    # r = 2: rise to 0.25 by t = 2, hold to 3, rise to 0.5 by 5, hold to 6, rise to 0.75 by 8
    t = np.arange(0, 9.01, 0.5)
    S_R = np.interp(t, [0, 2, 3, 5, 6, 8, 9], [0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.8])
    log = pd.DataFrame({"t": t, "S_R": S_R, "S_H": S_R, "T": 0.8, "P_R": 1.0, "P_H": 1.0})
    reg = regions(log, r=2)
    assert reg == {"A": (0.0, 2.0), "B": (2.0, 3.5), "C": (3.5, 5.0), "D": (5.0, 6.5), "E": (6.5, 8.0)}
    fig = fig11(log)
    assert len(fig.axes) == 2
    with pytest.raises(ValueError, match="missing column 'T'"):
        fig11(log.drop(columns="T"))


def test_fit_profile_is_the_constrained_fit_with_a_held():
    from hrc.trust import fit_profile, report_trust
    rng = np.random.default_rng(2)
    PR, PH = rng.uniform(0.3, 1, 15), rng.uniform(0.4, 1, 15)
    T = report_trust((0.6, 0.25, 0.15), PR, PH, rng, T0=0.7, noise=0.0)["T_true"].to_numpy()
    prof = fit_profile(T, PR, PH, [0.0, 0.6, 0.9])
    # noise-free: at the true a the residual vanishes and b, c are the true ones; elsewhere it does not
    row = prof.set_index("a").loc[0.6]
    assert row.rss == pytest.approx(0.0, abs=1e-7) and (row.b, row.c) == pytest.approx((0.25, 0.15), abs=1e-4)   # solver tolerance
    assert prof.set_index("a").loc[[0.0, 0.9], "rss"].min() > 1e-4
    assert prof.steady.iloc[1] == pytest.approx(0.4 / 0.4, abs=1e-3)
    # a held at 0.9: b + c <= 0.1 is the domain's bound
    assert prof.b.iloc[2] + prof.c.iloc[2] <= 0.1 + 1e-9
    with pytest.raises(ValueError, match="a_grid"):
        fit_profile(T, PR, PH, [1.0])
