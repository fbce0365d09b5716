"""Progress S_R (eqs. 12–13) and S_H (eq. 14), checked against Fig. 6 and hand-worked values."""
import numpy as np
import pytest

from hrc.params import DEFAULT
from hrc.progress import fig6_profile, human_progress, line_fraction, robot_progress, robot_progress_step


@pytest.mark.parametrize("r", [1, 2, 3])
def test_fig6_values(r):
    l1, l2 = 0.7, 0.9          # forward and backward path lengths differ; S_R must not care
    assert robot_progress(0.0, l1, 0, r) == 0.0
    # just before the first bin arrival: s = l1, c_r = 0 -> 1/(2r)
    assert robot_progress(l1, l1, 0, r) == pytest.approx(1 / (2 * r), abs=1e-15)
    # leaving the bin: s = 0, c_r = 1 -> still 1/(2r)
    assert robot_progress(0.0, l2, 1, r) == pytest.approx(1 / (2 * r), abs=1e-15)
    # back at the shared workspace: s = l2, c_r = 1 -> 1/r
    assert robot_progress(l2, l2, 1, r) == pytest.approx(1 / r, abs=1e-15)
    # +1 per product: after all r parts (2r paths) of product n, S_R = n
    for n in range(1, 4):
        assert robot_progress(l2, l2, 2 * r * n - 1, r) == pytest.approx(n, abs=1e-12)


def test_paper_fig11_numbers():
    # Section VI-A (r = 2, h = 1): robot at its bin S_R = 0.25, back at the workspace 0.5;
    # human at the human bin S_H = 0.5
    assert robot_progress(1.0, 1.0, 0, 2) == 0.25
    assert robot_progress(1.0, 1.0, 1, 2) == 0.5
    p0, pf = np.zeros(3), np.array([0.3, 0.4, 0.0])
    assert human_progress(pf, p0, pf, 0, 1) == 0.5
    assert human_progress(p0, pf, p0, 1, 1) == 1.0


def test_fig6_profile_marks():
    x, S, marks = fig6_profile(r=2, n_products=2)
    assert [m[1] for m in marks] == pytest.approx([0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0])
    assert np.all(np.diff(S) >= -1e-15)


def test_step_integrates_to_eq12():
    # eq. (13) summed over a whole path at constant v reaches eq. (12)'s 1/(2r)
    p = DEFAULT.control
    length, r, v = 0.6, 2, 0.5
    n = round(length / (v * p.v_phys * p.Ts_mpc))   # 0.6 / 0.015 = 40 steps
    S = 0.0
    for _ in range(n):
        S = robot_progress_step(S, v, p.Ts_mpc, length, r, p.v_phys)
    assert S == pytest.approx(robot_progress(length, length, 0, r), rel=1e-12)
    # one step by hand: 0.5 * 0.3 * 0.1 / (2 * 2 * 0.6) = 0.00625
    assert robot_progress_step(0.0, v, 0.1, length, r, 0.3) == pytest.approx(0.00625)


def test_human_progress_linear_in_time():
    # a hand moving along the reference line at constant speed: S_H(t) affine in t
    p0, pf = np.array([0.78, 0.22, -0.15]), np.array([0.72, -0.10, -0.15])
    T = 0.8
    ts = np.linspace(0.0, T, 41)
    S = np.array([human_progress(p0 + (pf - p0) * t / T, p0, pf, 2, 1) for t in ts])
    expected = 1.0 + 0.5 * ts / T                  # c_h = 2 -> starts at 1, adds 1/(2h)
    np.testing.assert_allclose(S, expected, atol=1e-12)
    np.testing.assert_allclose(np.diff(S, 2), 0.0, atol=1e-12)


def test_projection_clipped_and_perpendicular_ignored():
    p0, pf = np.zeros(3), np.array([1.0, 0.0, 0.0])
    assert line_fraction([0.5, 0.3, -0.2], p0, pf) == 0.5   # sideways offset ignored
    assert line_fraction([-0.4, 0.0, 0.0], p0, pf) == 0.0   # behind the start
    assert line_fraction([1.3, 0.0, 0.0], p0, pf) == 1.0    # overshoot
    assert human_progress([0.25, 0, 0], p0, pf, 3, 2) == pytest.approx(0.25 / 4 + 3 / 4)


@pytest.mark.parametrize("call", [
    lambda: robot_progress(0.1, 0.0, 0, 2),
    lambda: robot_progress(1.5, 1.0, 0, 2),
    lambda: robot_progress(-0.1, 1.0, 0, 2),
    lambda: robot_progress(0.1, 1.0, -1, 2),
    lambda: robot_progress(0.1, 1.0, 0, 0),
    lambda: robot_progress(float("nan"), 1.0, 0, 2),
    lambda: robot_progress_step(0.0, -0.1, 0.1, 1.0, 2, 0.3),
    lambda: robot_progress_step(0.0, 0.5, 0.0, 1.0, 2, 0.3),
    lambda: human_progress([0, 0, 0], [0, 0, 0], [0, 0, 0], 0, 1),
    lambda: human_progress([0, 0], [0, 0, 0], [1, 0, 0], 0, 1),
    lambda: human_progress([np.nan, 0, 0], [0, 0, 0], [1, 0, 0], 0, 1),
    lambda: human_progress([0, 0, 0], [0, 0, 0], [1, 0, 0], 0, 0),
    lambda: human_progress([0, 0, 0], [0, 0, 0], [1, 0, 0], 1.5, 1),
])
def test_bad_input_raises(call):
    with pytest.raises(ValueError):
        call()


def test_forecast_matches_pointwise_eq14():
    from hrc.progress import human_progress, human_progress_forecast

    rng = np.random.default_rng(3)
    p0, pf = np.array([1.0, 0.2, -0.15]), np.array([1.1, 0.7, -0.15])
    P = p0 + rng.uniform(-0.3, 1.3, (20, 1)) * (pf - p0) + rng.normal(0, 0.02, (20, 3))
    got = human_progress_forecast(P, p0, pf, c_h=3, h=1)
    expect = [human_progress(p, p0, pf, 3, 1) for p in P]
    np.testing.assert_allclose(got, expect, atol=1e-15)
    with pytest.raises(ValueError, match="P has shape"):
        human_progress_forecast(P[:, :2], p0, pf, 0, 1)
