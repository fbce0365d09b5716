"""Chapter 02's checker: points at given arc lengths along the cubic path.

The cases, hints and diagnoses of this checker; the engine that runs them and the
comparators are :mod:`hrc.book.exercises.core`."""
from __future__ import annotations

import numpy as np

from .core import Case, Result, compare_with_relation, run_cases

__all__ = ["check_arc_length"]


def check_arc_length(fn) -> Result:
    """Chapter 02: ``fn(pois, s)`` returns the points (len(s), 3) at arc lengths ``s`` (an array)
    along the natural cubic spline through ``pois`` (drawn in the chord-length parameter u), with
    s clamped to [0, l]. Reference: :class:`hrc.paths.CubicPath`; agreement to 0.02 mm."""
    from ... import paths
    from ...params import DEFAULT

    rng = np.random.default_rng(2002)
    cases = []

    def add(name, pois, s, hint=""):
        pois = np.asarray(pois, dtype=float)
        cases.append(Case(name, (pois, np.asarray(s, dtype=float)), paths.CubicPath(pois).position(s), hint))

    add("a straight segment (by hand: l = 0.5 m)", [[0, 0, 0], [0.3, 0.4, 0]], [0.0, 0.1, 0.25, 0.5],
        "on a straight segment p(s) = d_1 + s (d_2 - d_1) / |d_2 - d_1|.")
    pois3 = [[0, 0, 0], [0.2, 0.2, 0], [0.4, 0, 0]]
    l3 = paths.CubicPath(pois3).length
    add("the chapter's three POIs", pois3, np.linspace(0.0, l3, 9),
        "s is the arc length, not the chord-length u: integrate |dp/du| to get s(u), then invert it. "
        "If only the ends agree, the reparametrisation is missing or too coarse.")
    add("s outside [0, l] is clamped", pois3, [-0.2, -1e-3, l3 + 1e-3, l3 + 0.5],
        "clamp s to [0, l] first: before the start you get d_1, after the end d_{n_p}.")
    eff = paths.efficient_pois(DEFAULT)
    add("the cell's efficient path", eff, np.linspace(0.0, paths.CubicPath(eff).length, 11))
    for k in range(2):
        steps, d = [], np.array([1.0, 0.0, 0.0])
        for _ in range(4):                                   # a wiggly 3-D path that never doubles back
            d = d + rng.normal(scale=0.5, size=3)
            d /= np.linalg.norm(d)
            steps.append(rng.uniform(0.08, 0.25) * d)
        pois = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
        add(f"random 3-D path {k + 1}", pois, np.sort(rng.uniform(0.0, paths.CubicPath(pois).length, 12)))
    def diagnose(case, got):
        from scipy.interpolate import CubicSpline

        pois, s = case.args
        u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pois, axis=0), axis=1))]
        chord = CubicSpline(u, pois, bc_type="natural")(np.clip(s, 0.0, u[-1]))
        try:
            if np.allclose(np.asarray(got, dtype=float).reshape(chord.shape), chord, atol=1e-9):
                return "the chord-length spline evaluated at u = s, without the reparametrisation."
        except (TypeError, ValueError):
            pass
        return None

    return run_cases("Arc length (chapter 02)", "hrc.paths.CubicPath", fn, cases,
                     compare_with_relation(rtol=0.0, atol=2e-5, what="the points"), diagnose)
