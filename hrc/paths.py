"""Robot paths of Section III-A: a cubic path through points of interest, parametrised by arc length.

* :class:`CubicPath` — p(s), s in [0, l] the arc length, through the POIs (Section III-A); its unit
  tangent t̂_p(s) (used by eq. (4)) and the projection of a point onto the path (the ``Calculate(s)``
  line of Algorithm 1).
* :class:`HandDensity` — a density fitted to pilot hand positions (Fig. 4) and the score of a path.
* :func:`library` — the candidate paths between the shared workspace and the robot bin, both
  directions: ``fwd_efficient``, ``fwd_safe`` (shared workspace -> robot bin) and ``bwd_efficient``,
  ``bwd_safe`` (robot bin -> shared workspace).

Frame: Baxter's ``base`` frame (x ahead, y left, z up), metres. Every path starts and ends
``params.planning.hover`` above the cell points; the vertical pick/place move is the trial's job.
"""
from __future__ import annotations

import bisect
import functools
import math

import numpy as np
from scipy.interpolate import CubicSpline

from . import _checks
from .params import DEFAULT, Params

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)

MAX_KNOTS = 200_000
"""The most knots a :class:`CubicPath` re-fits on (the cell's paths take ~10^3 at the default
``knot_spacing``): a tiny spacing is refused instead of allocating gigabytes."""


def _check_pois(pois) -> np.ndarray:
    try:
        raw = np.asarray(pois)
    except ValueError:                      # ragged rows
        raise ValueError("pois is invalid: must be (n_p, 3) points (x, y, z), every row of 3") from None
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"pois = {pois!r:.80} is invalid: must be (n_p, 3) points of real coordinates, "
                         f"not {raw.dtype.kind == 'b' and 'bools' or 'text or objects'}")
    arr = np.asarray(raw, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"pois has shape {arr.shape}: expected (n_p, 3) points (x, y, z)")
    if arr.shape[0] < 2:
        raise ValueError(f"pois has {arr.shape[0]} point(s): a path needs at least 2 POIs")
    if not np.isfinite(arr).all():
        raise ValueError("pois is invalid: every coordinate must be finite (no NaN or inf)")
    gaps = np.linalg.norm(np.diff(arr, axis=0), axis=1)
    if np.any(gaps < 1e-6):
        i = int(np.argmin(gaps))
        raise ValueError(f"pois[{i}] and pois[{i + 1}] coincide: consecutive POIs must differ by >= 1e-6 m")
    return arr


_N_DENSE = 64
"""Intervals of the dense arc-length table per POI segment (:func:`_arc_length_table`)."""


def _arc_length_table(u_poi: np.ndarray, dbase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u_tab, s_tab, speed_tab): a dense table of the arc length s(u) of the chord-parameter spline
    (derivative ``dbase``) by 8-point Gauss-Legendre on each small u-interval; refuses a cusp."""
    n_dense = _N_DENSE
    u_tab = np.concatenate([np.linspace(a, b, n_dense + 1)[:-1] for a, b in zip(u_poi[:-1], u_poi[1:])]
                           + [u_poi[-1:]])
    lo, hi = u_tab[:-1], u_tab[1:]
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    nodes = mid[:, None] + half[:, None] * _GL_X[None, :]
    speed = np.linalg.norm(dbase(nodes.ravel()), axis=1).reshape(nodes.shape)
    speed_tab = np.linalg.norm(dbase(u_tab), axis=1)
    if min(speed.min(), speed_tab.min()) < 1e-2:
        raise ValueError("pois is invalid: the spline through them (almost) reverses, a cusp; "
                         "space the POIs so the path does not double back")
    s_tab = np.r_[0.0, np.cumsum(half * (speed @ _GL_W))]
    return u_tab, s_tab, speed_tab


def _knots_in_s(base, dbase, u_tab, s_tab, speed_tab, knot_spacing: float) -> np.ndarray:
    """The knots in s: every POI plus points between, evenly spaced in the measure
    s / knot_spacing + turning / 0.01 rad (the turning angle per segment from the curvature
    integral), so sharp bends get denser knots; refuses more than MAX_KNOTS."""
    n_dense = _N_DENSE
    s_poi = s_tab[::n_dense]
    dd = np.linalg.norm(np.cross(dbase(u_tab), base.derivative(2)(u_tab)), axis=1) / speed_tab ** 2
    theta = np.r_[0.0, np.cumsum(0.5 * (dd[:-1] + dd[1:]) * np.diff(u_tab))]
    w_tab = s_tab / knot_spacing + theta / 0.01
    n_knots = sum(max(4.0, math.ceil(d)) for d in np.diff(w_tab[::n_dense]))
    if n_knots > MAX_KNOTS:
        raise ValueError(f"knot_spacing = {knot_spacing!r} is invalid: a path of {s_tab[-1]:.3g} m would need "
                         f"{n_knots:.3g} knots (at most MAX_KNOTS = {MAX_KNOTS}); use knot_spacing >= "
                         f"{s_tab[-1] / MAX_KNOTS:.2g} m")
    knots = [s_poi[:1]]
    for j in range(len(s_poi) - 1):
        sl = slice(j * n_dense, (j + 1) * n_dense + 1)
        w = w_tab[sl]
        m = max(4, int(math.ceil(w[-1] - w[0])))
        knots.append(np.interp(np.linspace(w[0], w[-1], m + 1)[1:], w, s_tab[sl]))
        knots[-1][-1] = s_poi[j + 1]
    return np.concatenate(knots)


def _u_of_s(s_k: np.ndarray, u_tab, s_tab, dbase) -> np.ndarray:
    """u at the arc lengths ``s_k``: the table's interpolation, then 3 Newton steps on
    s(u) - s_k = 0 with s(u) from the table plus a Gauss correction."""
    u_k = np.interp(s_k, s_tab, u_tab)
    for _ in range(3):
        j = np.clip(np.searchsorted(u_tab, u_k, side="right") - 1, 0, len(u_tab) - 2)
        a = u_tab[j]
        half_k = (u_k - a) / 2
        nd = (a + half_k)[:, None] + half_k[:, None] * _GL_X[None, :]
        sp = np.linalg.norm(dbase(nd.ravel()), axis=1).reshape(nd.shape)
        s_of_u = s_tab[j] + half_k * (sp @ _GL_W)
        u_k = u_k - (s_of_u - s_k) / np.linalg.norm(dbase(u_k), axis=1)
    return u_k


MAX_SAMPLES = 1_000_000
"""The most points :meth:`CubicPath.sample` (and the density scores) evaluate at once (24 MB)."""


def _n_points(n) -> int:
    return _checks.count(n, "n", 2, MAX_SAMPLES, f"MAX_SAMPLES = {MAX_SAMPLES} points")


def _s_array(s) -> np.ndarray:
    raw = np.asarray(s)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"s = {s!r:.80} is invalid: must be real arc lengths (m)")
    arr = np.asarray(raw, dtype=float)
    if not np.isfinite(arr).all():
        raise ValueError("s is invalid: must be finite arc lengths (no NaN or inf); finite values outside [0, l] "
                         "are clamped")
    return arr


def _density(density):
    if not isinstance(density, HandDensity):
        raise ValueError(f"density = {density!r:.80} is invalid: must be an hrc.paths.HandDensity (or None)")
    return density


def _path(path):
    if not isinstance(path, CubicPath):
        raise ValueError(f"path = {path!r:.80} is invalid: must be an hrc.paths.CubicPath")
    return path


class CubicPath:
    """A C2 cubic path p(s) through the points of interest, s the arc length (Section III-A).

    Built in two steps. (1) A natural cubic spline through the POIs in the chord-length parameter u.
    (2) Its arc length s(u) is integrated with Gauss–Legendre quadrature on a dense grid and inverted,
    and the curve is re-fitted as a clamped cubic spline *in s* on knots <= ``knot_spacing`` apart
    that include every POI. The result passes through the POIs exactly, is C2, and |p'(s)| = 1 to
    about 1e-5 (the test asks 1e-3).

    ``position``, ``tangent`` and ``curvature_vector`` accept a scalar or an array of s; s outside
    [0, l] is clamped to the nearest end (documented behaviour, not an error).
    """

    def __init__(self, pois, knot_spacing: float = 0.002):
        self.pois = _check_pois(pois)
        self.pois.setflags(write=False)
        knot_spacing = _checks.positive(knot_spacing, "knot_spacing", "m")
        chords = np.linalg.norm(np.diff(self.pois, axis=0), axis=1)
        u_poi = np.r_[0.0, np.cumsum(chords)]
        base = CubicSpline(u_poi, self.pois, bc_type="natural")
        dbase = base.derivative()
        u_tab, s_tab, speed_tab = _arc_length_table(u_poi, dbase)
        s_poi = s_tab[::_N_DENSE]
        s_k = _knots_in_s(base, dbase, u_tab, s_tab, speed_tab, knot_spacing)
        u_k = _u_of_s(s_k, u_tab, s_tab, dbase)
        u_k[0], u_k[-1] = u_poi[0], u_poi[-1]
        pts = base(u_k)
        poi_idx = np.searchsorted(s_k, s_poi)
        pts[poi_idx] = self.pois  # exact through the POIs
        t0 = dbase(u_poi[0])
        t0 /= np.linalg.norm(t0)
        t1 = dbase(u_poi[-1])
        t1 /= np.linalg.norm(t1)
        spl = CubicSpline(s_k, pts, bc_type=((1, t0), (1, t1)))
        self._spline = spl
        self._d1 = spl.derivative()
        self._d2 = spl.derivative(2)
        self._x = np.ascontiguousarray(s_k)
        self._c = np.ascontiguousarray(spl.c)  # (4, n_int, 3)
        # per-interval coefficients as Python floats: scalar evaluation without numpy overhead
        self._xl = s_k.tolist()
        self._cl = spl.c.transpose(1, 0, 2).reshape(-1, 12).tolist()
        self._nint = len(self._cl)
        self.length = float(s_k[-1])
        """l, the arc length of the path (m)."""
        self.s_pois = s_poi
        """The arc length at each POI."""
        # coarse table for project(): about every 1 cm
        n_coarse = max(8, int(math.ceil(self.length / 0.01)) + 1)
        self._s_coarse = np.linspace(0.0, self.length, n_coarse)
        self._p_coarse = spl(self._s_coarse)
        self._coarse_step = float(self._s_coarse[1] - self._s_coarse[0])

    def _eval(self, s: float, order: int):
        """(p, p', p'') at a clamped scalar s, as tuples of floats (order 0, 1 or 2 terms)."""
        i = bisect.bisect_right(self._xl, s) - 1
        i = 0 if i < 0 else (self._nint - 1 if i >= self._nint else i)
        d = s - self._xl[i]
        a0, a1, a2, b0, b1, b2, c0, c1, c2, e0, e1, e2 = self._cl[i]
        p = (((a0 * d + b0) * d + c0) * d + e0, ((a1 * d + b1) * d + c1) * d + e1,
             ((a2 * d + b2) * d + c2) * d + e2)
        if order == 0:
            return p, None, None
        dp = ((3 * a0 * d + 2 * b0) * d + c0, (3 * a1 * d + 2 * b1) * d + c1, (3 * a2 * d + 2 * b2) * d + c2)
        if order == 1:
            return p, dp, None
        return p, dp, (6 * a0 * d + 2 * b0, 6 * a1 * d + 2 * b1, 6 * a2 * d + 2 * b2)

    def _scalar(self, s) -> float:
        if type(s) is not float or s != s or s in (math.inf, -math.inf):   # the fast path: a finite float
            s = _checks.number(s, "s", "must be a finite arc length in m (not NaN or inf); finite values outside [0, l] are clamped")
        return 0.0 if s < 0.0 else (self.length if s > self.length else s)

    # ------------------------------------------------------------------ evaluation
    def _clamp(self, s):
        return np.clip(s, 0.0, self.length)

    def _query(self, s, order: int, spline):
        """p(s) (order 0) or p'(s) (order 1): the scalar fast path, or ``spline`` on an array."""
        if np.ndim(s) == 0:
            return np.array(self._eval(self._scalar(s), order)[order])
        return spline(self._clamp(_s_array(s)))

    def position(self, s):
        """p(s) (m), shape (3,) for scalar s or (..., 3); s clamped to [0, l]."""
        return self._query(s, 0, self._spline)

    def derivative(self, s):
        """p'(s) (unit length up to ~1e-5), s clamped to [0, l]."""
        return self._query(s, 1, self._d1)

    def tangent(self, s):
        """The unit tangent t̂_p(s) = p'(s)/|p'(s)| of Section III-B; s clamped to [0, l]."""
        if np.ndim(s) == 0:
            dx, dy, dz = self._eval(self._scalar(s), 1)[1]
            n = math.sqrt(dx * dx + dy * dy + dz * dz)
            return np.array((dx / n, dy / n, dz / n))
        d = self.derivative(s)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)

    def curvature_vector(self, s):
        """p''(s) (1/m); its norm is the curvature since s is the arc length."""
        return self._d2(self._clamp(_s_array(s)))

    def project(self, x, s_min: float = 0.0, s_max: float | None = None) -> float:
        """The arc length of the point of the path nearest to ``x`` (within [s_min, s_max]).

        A coarse table (1 cm) gives the start, then up to 6 safeguarded Newton steps on
        f(s) = (p(s) - x) . p'(s) = 0. The result is clamped to [0, l].
        """
        x = _checks.vector(x, 3, "x", "a finite 3-vector")
        s_max = self.length if s_max is None else min(_checks.number(s_max, "s_max"), self.length)
        s_min = max(_checks.number(s_min, "s_min"), 0.0)
        if not s_min <= s_max:
            raise ValueError(f"s_min = {s_min} is invalid: must be <= s_max = {s_max}")
        h = self._coarse_step
        k0 = int(s_min / h)
        k1 = min(int(math.ceil(s_max / h)), len(self._s_coarse) - 1) + 1
        d2 = ((self._p_coarse[k0:k1] - x) ** 2).sum(axis=1)
        k = k0 + int(d2.argmin())
        sk = k * h
        lo = max(s_min, sk - h)
        hi = min(s_max, sk + h)
        s = min(max(sk, lo), hi)
        x0, x1, x2 = x.tolist()
        for _ in range(6):
            p, dp, ddp = self._eval(s, 2)
            r0, r1, r2 = p[0] - x0, p[1] - x1, p[2] - x2
            f = r0 * dp[0] + r1 * dp[1] + r2 * dp[2]
            fp = dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2] + r0 * ddp[0] + r1 * ddp[1] + r2 * ddp[2]
            s_new = s - f / fp if fp > 1e-12 else (lo if f > 0 else hi)
            s_new = lo if s_new < lo else (hi if s_new > hi else s_new)
            if abs(s_new - s) < 1e-13:
                return float(s_new)
            s = s_new
        return float(s)

    def sample(self, n: int = 200) -> np.ndarray:
        """``n`` points evenly spaced in arc length, shape (n, 3); 2 <= n <= ``MAX_SAMPLES``."""
        return self.position(np.linspace(0.0, self.length, _n_points(n)))

    def reversed(self) -> CubicPath:
        """The same POIs in the opposite order (the path back)."""
        return CubicPath(self.pois[::-1])

    def __repr__(self) -> str:
        return f"CubicPath({len(self.pois)} POIs, length={self.length:.4f} m)"


class HandDensity:
    """Pilot hand positions, with a Gaussian kernel density of them (scipy ``gaussian_kde``, Scott's
    bandwidth).

    The paper fits "appropriate probability distributions" to the hand data of its pilot study
    (Section III-A, Fig. 4); a kernel density is the assumption-free choice. The kernel draws the
    contours of Fig. 4 (:meth:`__call__`, :meth:`level_for_mass`, :meth:`mean_density`); the path
    score that picks the safe via point, :meth:`score`, counts the samples themselves and does not
    use the kernel. By default the kernel is fitted
    on the table-plane coordinates ``dims=(0, 1)`` (x, y), the top view of Fig. 4: the hand works on
    the table, its height varies by about a centimetre, so a 3-D kernel would be degenerate in z and
    would call a gripper 10 cm above the hand "safe"; the forearm rises above the hand anyway.
    Units: 1/m^2 (1/m^3 with ``dims=(0, 1, 2)``).

    ``radius`` is the reach of :meth:`score`: by default 0.15 m; :func:`pilot_density` passes the
    safety distance L_S of the emotion block (``params.emotion.L_S``).
    """

    def __init__(self, samples, dims=(0, 1), radius: float = 0.15):
        from scipy.stats import gaussian_kde

        raw = np.asarray(samples)
        if raw.dtype.kind not in "iuf":
            raise ValueError(f"samples = {samples!r:.80} is invalid: must be an (n, 3) array of real hand positions")
        arr = np.asarray(raw, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] < 10:
            raise ValueError(f"samples has shape {arr.shape}: expected (n >= 10, 3) hand positions")
        if not np.isfinite(arr).all():
            raise ValueError("samples is invalid: must be finite (drop the missed mocap frames first)")
        if isinstance(dims, (str, bytes)) or not hasattr(dims, "__iter__"):
            raise ValueError(f"dims = {dims!r} is invalid: distinct axes among 0, 1, 2, e.g. (0, 1)")
        dims = tuple(_checks.integer(d, "dims", 0) for d in dims)
        if not dims or len(set(dims)) != len(dims) or not set(dims) <= {0, 1, 2}:
            raise ValueError(f"dims = {dims!r} is invalid: distinct axes among 0, 1, 2")
        radius = _checks.positive(radius, "radius", "m")
        self.samples = arr
        self.dims = dims
        self.radius = float(radius)
        self._kde = gaussian_kde(arr[:, dims].T)

    def __call__(self, x) -> np.ndarray:
        """Density at points ``x`` of shape (3,) or (n, 3) (only the ``dims`` coordinates are used)."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        return self._kde(x[:, self.dims].T)

    def score(self, path: CubicPath, n: int = 100) -> float:
        """The mean over the path of the share of pilot hand samples within ``radius`` of the
        gripper (in the ``dims`` coordinates), at ``n`` points evenly spaced in arc length:
        (1/l) ∫ P(|h − p(s)| < radius) ds. It is the chance that a hand caught at a random pilot
        instant is within reach of the gripper at a random point of the move. It counts samples;
        the kernel density plays no part.

        It is a mean per metre of path: a detour that adds length far from the hand lowers it
        without moving the gripper away from the hand where it is close. The exposure per trip
        at constant speed is ``score(path) * path.length`` (chapter 02 compares the two); the
        planner (:func:`safe_pois`) minimises the score, as built."""
        d = list(self.dims)
        pts = _path(path).sample(n)[:, d]
        d2 = ((self.samples[None, :, d] - pts[:, None, :]) ** 2).sum(axis=2)
        return float(np.mean(d2 < self.radius ** 2))

    def mean_density(self, path: CubicPath, n: int = 200) -> float:
        """Mean kernel density along the path, (1/l) ∫ f(p(s)) ds (a smooth but short-sighted score)."""
        return float(np.mean(self(_path(path).sample(n))))

    def mass_within(self, path: CubicPath, radius: float) -> float:
        """Fraction of the pilot samples closer than ``radius`` to the path (in the ``dims`` coordinates)."""
        radius = _checks.positive(radius, "radius", "m")
        path = _path(path)
        d = list(self.dims)
        pts = path.sample(max(50, int(path.length / 0.005)))[:, d]
        d2 = ((self.samples[:, None, d] - pts[None, :, :]) ** 2).sum(axis=2).min(axis=1)
        return float(np.mean(d2 < radius ** 2))

    def level_for_mass(self, mass: float) -> float:
        """The density level whose super-level set holds ``mass`` of the samples (for contours)."""
        mass = _checks.number(mass, "mass", "must lie in (0, 1)", lambda m: 0 < m < 1)
        return float(np.quantile(self(self.samples), 1.0 - mass))


def pilot_density(params: Params = DEFAULT) -> HandDensity:
    """The hand density of the pilot study: ``hrc.human.pilot_hand_samples`` with the planning seed."""
    return _pilot_density(_checks.params(params))


@functools.lru_cache(maxsize=4)
def _pilot_density(params: Params) -> HandDensity:
    from .human import pilot_hand_samples

    pl = params.planning
    return HandDensity(pilot_hand_samples(np.random.default_rng(pl.pilot_seed), pl.n_pilot, params),
                       radius=params.emotion.L_S)


def endpoints(params: Params = DEFAULT) -> tuple[np.ndarray, np.ndarray]:
    """Start and end of the forward paths: ``hover`` above the shared workspace and the robot bin."""
    up = np.array([0.0, 0.0, _checks.params(params).planning.hover])
    return np.asarray(params.cell.shared_ws, float) + up, np.asarray(params.cell.robot_bin, float) + up


def efficient_pois(params: Params = DEFAULT) -> np.ndarray:
    """The short path: start, the midpoint lifted by ``lift``, end (an almost straight arc)."""
    a, b = endpoints(params)
    mid = (a + b) / 2 + np.array([0.0, 0.0, _checks.params(params).planning.lift])
    return np.array([a, mid, b])


def _reachable(path: CubicPath, step: float = 0.02) -> bool:
    from . import kinematics as kin

    q = None
    for s in np.linspace(0.0, path.length, max(3, int(path.length / step) + 1)):
        q, err = kin.solve_ik(path.position(s), kin.R_GRASP, q0=q, margin=0.05)
        if err > 1e-4:
            return False
    return True


def safe_pois(params: Params = DEFAULT, density: HandDensity | None = None) -> np.ndarray:
    """The detour: one via point chosen from the hand data.

    Candidates lie on a grid of via points on the robot's side of the straight line (away from the
    mean hand position) and above it; the via point kept is the one whose path has the lowest
    :meth:`HandDensity.score`, among those no longer than ``safe_length_ratio`` times the efficient
    path and reachable with the gripper pointing down (sequential IK every 2 cm).

    Because the score is a mean per metre, length added far from the hand lowers it, so the
    candidate kept tends to be the longest and highest one the limits allow: with the default
    parameters the via point sits at ``planning.max_rise`` above the path ends and its path just
    inside ``planning.safe_length_ratio`` (chapter 02 prints both).
    """
    density = pilot_density(params) if density is None else _density(density)
    pl = params.planning
    a, b = endpoints(params)
    eff_len = CubicPath(efficient_pois(params)).length
    hand = density.samples.mean(axis=0)
    mid = (a + b) / 2
    line = (b - a)[:2] / np.linalg.norm((b - a)[:2])
    away = np.array([line[1], -line[0]])
    if away @ (hand[:2] - mid[:2]) > 0:
        away = -away
    cands = []
    for off in np.linspace(0.05, pl.max_detour, 6):
        for along in (-0.1, 0.0, 0.1):
            for dz in np.linspace(0.0, pl.max_rise, 3):
                xy = mid[:2] + off * away + along * line * np.linalg.norm((b - a)[:2])
                via = np.array([xy[0], xy[1], max(a[2], b[2]) + dz])
                try:
                    path = CubicPath([a, via, b])
                except ValueError:
                    continue
                if path.length <= pl.safe_length_ratio * eff_len:
                    cands.append((density.score(path), via, path))
    cands.sort(key=lambda c: c[0])
    for _, via, path in cands:
        if _reachable(path):
            return np.array([a, via, b])
    raise ValueError("params.cell: no reachable safe via point found; move the bins closer to the robot")


def library(params: Params = DEFAULT, density: HandDensity | None = None) -> dict[str, CubicPath]:
    """The candidate paths: ``fwd_efficient``, ``fwd_safe`` (shared workspace -> robot bin) and
    ``bwd_efficient``, ``bwd_safe`` (back). ``density`` defaults to :func:`pilot_density`."""
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r} is invalid: must be an hrc.params.Params")
    if density is None:
        return dict(_library(params))
    return _build_library(params, _density(density))


@functools.lru_cache(maxsize=4)
def _library(params: Params) -> tuple:
    return tuple(_build_library(params, pilot_density(params)).items())


def _build_library(params: Params, density: HandDensity) -> dict[str, CubicPath]:
    eff = CubicPath(efficient_pois(params))
    safe = CubicPath(safe_pois(params, density))
    return {"fwd_efficient": eff, "fwd_safe": safe,
            "bwd_efficient": eff.reversed(), "bwd_safe": safe.reversed()}
