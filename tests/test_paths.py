"""Tests of hrc.paths: the arc-length cubic path, the hand density and the path library."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.interpolate import CubicSpline

from hrc import kinematics as kin
from hrc import paths
from hrc.params import DEFAULT

POIS = np.array([[0.6, 0.3, -0.04], [0.7, 0.5, 0.10], [0.5, 0.7, 0.05], [0.45, 0.75, -0.04]])


@pytest.fixture(scope="module")
def path():
    return paths.CubicPath(POIS)


def test_passes_through_every_poi(path):
    for s, d in zip(path.s_pois, POIS):
        assert np.linalg.norm(path.position(s) - d) <= 1e-9
    assert path.s_pois[0] == 0.0 and path.s_pois[-1] == pytest.approx(path.length, abs=1e-12)


def test_unit_speed_everywhere(path):
    s = np.linspace(0.0, path.length, 20001)
    speed = np.linalg.norm(path.derivative(s), axis=1)
    assert np.abs(speed - 1.0).max() <= 1e-3
    # finite differences of position agree with the analytic derivative
    h = 1e-6
    s_in = s[1:-1]
    fd = (path.position(s_in + h) - path.position(s_in - h)) / (2 * h)
    assert np.abs(fd - path.derivative(s_in)).max() < 1e-6


def test_length_matches_dense_polyline_and_an_independent_quadrature(path):
    pts = path.position(np.linspace(0.0, path.length, 50001))
    poly = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
    assert abs(path.length - poly) / poly <= 1e-4
    # second method: the natural chord-length spline through the POIs, integrated by scipy.quad
    u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(POIS, axis=0), axis=1))]
    d = CubicSpline(u, POIS, bc_type="natural").derivative()
    ref = sum(quad(lambda x: np.linalg.norm(d(x)), a, b, epsabs=1e-12)[0] for a, b in zip(u[:-1], u[1:]))
    assert path.length == pytest.approx(ref, rel=1e-6)


def test_two_pois_is_the_straight_segment_by_hand():
    a, b = np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.4, 0.0])  # a 3-4-5 triangle: l = 0.5
    p = paths.CubicPath([a, b])
    assert p.length == pytest.approx(0.5, abs=1e-12)
    assert np.allclose(p.position(0.25), [0.15, 0.2, 0.0], atol=1e-12)
    assert np.allclose(p.tangent(0.1), [0.6, 0.8, 0.0], atol=1e-12)
    assert p.project(np.array([0.3, 0.0, 1.0])) == pytest.approx(0.18, abs=1e-12)  # (0.3,0,1).(0.6,0.8,0)


def test_project_inverts_position_and_finds_offset_points(path):
    for s in np.linspace(0.0, path.length, 301):
        assert path.project(path.position(s)) == pytest.approx(s, abs=1e-9)
    # a point moved 5 mm along the normal of the path projects back to the same s
    rng = np.random.default_rng(1)
    for s in np.linspace(0.05, path.length - 0.05, 40):
        t = path.tangent(s)
        n = np.cross(t, rng.normal(size=3))
        n /= np.linalg.norm(n)
        assert path.project(path.position(s) + 0.005 * n) == pytest.approx(s, abs=1e-7)
    # the window restricts the answer
    assert path.project(path.position(0.1), s_min=0.2) == pytest.approx(0.2, abs=1e-9)


def test_s_outside_is_clamped(path):
    assert np.allclose(path.position(-1.0), POIS[0])
    assert np.allclose(path.position(path.length + 1.0), POIS[-1])
    assert np.allclose(path.position(np.array([-1.0, 99.0])), POIS[[0, -1]])
    assert np.allclose(path.tangent(-0.5), path.tangent(0.0))


def test_tangent_is_unit_and_vectorised(path):
    s = np.linspace(0.0, path.length, 50)
    t = path.tangent(s)
    assert np.allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-12)
    assert np.allclose(t[7], path.tangent(s[7]), atol=1e-12)
    assert np.allclose(path.position(s)[7], path.position(s[7]), atol=1e-12)


def test_bad_inputs():
    with pytest.raises(ValueError, match="at least 2"):
        paths.CubicPath([[0, 0, 0]])
    with pytest.raises(ValueError, match="coincide"):
        paths.CubicPath([[0, 0, 0], [0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="finite"):
        paths.CubicPath([[0, 0, 0], [np.nan, 0, 0]])
    with pytest.raises(ValueError, match="shape"):
        paths.CubicPath([[0, 0], [1, 1]])
    p = paths.CubicPath([[0, 0, 0], [1, 0, 0]])
    with pytest.raises(ValueError, match="NaN"):
        p.position(float("nan"))
    with pytest.raises(ValueError, match=r"x = .* must be finite"):
        p.project([0.0, np.nan, 0.0])


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-0.5, 0.5)] * 3), min_size=2, max_size=6))
def test_random_pois_property(pts):
    pts = np.array(pts)
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(gaps < 0.05):  # well-separated points; closer ones are legal but make cusps likely
        return
    try:
        p = paths.CubicPath(pts)
    except ValueError as exc:
        assert "cusp" in str(exc)
        u = np.r_[0.0, np.cumsum(gaps)]  # confirm independently: the chord spline nearly stops
        sp = np.linalg.norm(CubicSpline(u, pts, bc_type="natural").derivative()(np.linspace(0, u[-1], 20001)), axis=1)
        assert sp.min() < 2e-2
        return
    for s, d in zip(p.s_pois, pts):
        assert np.linalg.norm(p.position(s) - d) <= 1e-9
    s = np.linspace(0, p.length, 4001)
    assert np.abs(np.linalg.norm(p.derivative(s), axis=1) - 1).max() <= 1e-3


# ------------------------------------------------------------------ the hand density
def test_kde_matches_the_formula_written_out():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(40, 3)) * [0.05, 0.1, 0.02]
    dens = paths.HandDensity(x, dims=(0, 1, 2))
    # Scott's rule: bandwidth factor n^(-1/(d+4)), kernel covariance = factor^2 * sample covariance
    f = 40 ** (-1 / 7)
    cov = np.cov(x.T) * f * f
    inv, det = np.linalg.inv(cov), np.linalg.det(cov)
    y = np.array([0.01, -0.02, 0.0])
    r = x - y
    ref = np.mean(np.exp(-0.5 * np.einsum("ij,jk,ik->i", r, inv, r))) / math.sqrt((2 * math.pi) ** 3 * det)
    assert dens(y)[0] == pytest.approx(ref, rel=1e-10)
    # the planar default uses (x, y) only: d = 2, factor n^(-1/6)
    d2 = paths.HandDensity(x)
    cov2 = np.cov(x[:, :2].T) * 40 ** (-1 / 3)
    r2 = x[:, :2] - y[:2]
    ref2 = np.mean(np.exp(-0.5 * np.einsum("ij,jk,ik->i", r2, np.linalg.inv(cov2), r2))) / (
        2 * math.pi * math.sqrt(np.linalg.det(cov2)))
    assert d2(y + [0, 0, 5.0])[0] == pytest.approx(ref2, rel=1e-10)
    with pytest.raises(ValueError):
        paths.HandDensity(np.full((20, 3), np.nan))


def test_score_by_hand():
    """Every hand sample 10 cm beside a 1 m straight path, reach 15 cm: the hand is within reach on a
    stretch of 2 sqrt(0.15^2 - 0.1^2) = 0.2236 m, so the score is 0.2236 (up to the sampling of s)."""
    rng = np.random.default_rng(5)
    x = np.c_[rng.uniform(0.49, 0.51, 50), rng.uniform(0.0999, 0.1001, 50), rng.uniform(-0.01, 0.01, 50)]
    dens = paths.HandDensity(x, radius=0.15)
    p = paths.CubicPath([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    assert dens.score(p, n=20001) == pytest.approx(2 * math.sqrt(0.15 ** 2 - 0.1 ** 2), abs=0.01)
    far = paths.CubicPath([[0.0, 0.5, 0.0], [1.0, 0.5, 0.0]])
    assert dens.score(far) == 0.0
    with pytest.raises(ValueError, match="radius"):
        paths.HandDensity(x, radius=0.0)


@pytest.fixture(scope="module")
def dens():
    return paths.pilot_density(DEFAULT)


@pytest.fixture(scope="module")
def lib(dens):
    return paths.library(DEFAULT, dens)


def test_library_endpoints_and_directions(lib):
    assert set(lib) == {"fwd_efficient", "fwd_safe", "bwd_efficient", "bwd_safe"}
    up = np.array([0.0, 0.0, DEFAULT.planning.hover])
    a, b = np.array(DEFAULT.cell.shared_ws) + up, np.array(DEFAULT.cell.robot_bin) + up
    for kind in ("efficient", "safe"):
        fwd, bwd = lib[f"fwd_{kind}"], lib[f"bwd_{kind}"]
        assert np.allclose(fwd.position(0.0), a, atol=1e-12) and np.allclose(fwd.position(fwd.length), b, atol=1e-12)
        assert np.allclose(bwd.position(0.0), b, atol=1e-12) and np.allclose(bwd.position(bwd.length), a, atol=1e-12)
        assert bwd.length == pytest.approx(fwd.length, rel=1e-9)
        s = np.linspace(0, fwd.length, 7)
        assert np.allclose(bwd.position(bwd.length - s), fwd.position(s), atol=1e-6)


def test_safe_path_is_safer_and_longer(lib, dens):
    assert dens.score(lib["fwd_safe"]) < dens.score(lib["fwd_efficient"])
    assert dens.mass_within(lib["fwd_safe"], 0.15) <= dens.mass_within(lib["fwd_efficient"], 0.15)
    assert lib["fwd_safe"].length > lib["fwd_efficient"].length
    assert lib["fwd_safe"].length <= DEFAULT.planning.safe_length_ratio * lib["fwd_efficient"].length + 1e-9


def test_library_paths_reachable_with_the_gripper_down(lib):
    for name, p in lib.items():
        q = None
        for s in np.linspace(0, p.length, 25):
            q, err = kin.solve_ik(p.position(s), kin.R_GRASP, q0=q)
            assert err < 1e-6, (name, s)


def test_pilot_density_peaks_where_the_hand_works(dens):
    assert dens.samples.shape == (DEFAULT.planning.n_pilot, 3)
    hand = np.array(DEFAULT.cell.human_ws)
    far = np.array(DEFAULT.cell.robot_bin)
    assert dens(hand)[0] > 100 * dens(far)[0]
    # contour levels: the 50 % region is inside the 90 % one (a higher density level)
    assert dens.level_for_mass(0.5) > dens.level_for_mass(0.9)
