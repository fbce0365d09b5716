"""Robot and human path progress, eqs. (12)–(14) and Fig. 6 of the paper.

Progress is counted in products: it grows by one each time a product's parts are all at the
shared workspace. The robot brings ``r`` parts per product (one round trip of two paths each),
the human ``h`` (one reach out to the human bin and one back each).
"""
from __future__ import annotations

import numpy as np

from . import _checks


def robot_progress(s: float, length: float, c_r: int, r: int) -> float:
    """S_R of eq. (12): ``s / (2 r l_i) + c_r / (2 r)``.

    ``s`` is the arc length travelled on the current path of length ``length`` (l_i), ``c_r`` the
    number of paths already completed (workspace → bin or bin → workspace), ``r`` the robot's parts
    per product. ``s`` must lie in [0, length].
    """
    length = _checks.positive(length, "length")
    s = _checks.number(s, "s")
    if not -1e-9 * length <= s <= length * (1 + 1e-9):
        raise ValueError(f"s = {s!r} is invalid: must lie in [0, length = {length}]")
    _checks.integer(c_r, "c_r", 0)
    _checks.integer(r, "r", 1)
    return min(max(s, 0.0), length) / (2 * r * length) + c_r / (2 * r)


def robot_progress_step(S_R: float, v: float, Ts: float, length: float, r: int, v_phys: float) -> float:
    """One step of eq. (13): ``S_R(k+1) = S_R(k) + v T_s / (2 r l_i |p'(s)|)``.

    Our paths are parametrised by arc length, so |p'(s)| = 1 and the normalised velocity ``v``
    (in [0, 1]) moves the gripper at ``v * v_phys`` m/s: ds = v v_phys T_s. ``v_phys`` is
    ``params.control.v_phys``; it carries the metres that the paper folds into v̄_R = 1.
    """
    S_R = _checks.number(S_R, "S_R")
    v = _checks.number(v, "v")
    if v < 0:
        raise ValueError(f"v = {v!r} is invalid: must be >= 0 (eq. 13: S_R never decreases)")
    Ts = _checks.positive(Ts, "Ts")
    length = _checks.positive(length, "length")
    v_phys = _checks.positive(v_phys, "v_phys")
    _checks.integer(r, "r", 1)
    return S_R + v * v_phys * Ts / (2 * r * length)


def line_fraction(p_h, p_start, p_end) -> float:
    """Projection of the hand on the reference line p_start → p_end, as a fraction of its length.

    Clipped to [0, 1]: a hand that overshoots the bin, drifts behind its start point or
    reaches toward the robot would otherwise give negative progress, or progress beyond the
    next arrival before ``c_h`` is incremented; clipping keeps S_H inside the band
    [c_h/(2h), (c_h+1)/(2h)] that the counter ``c_h`` assigns to the current line.
    """
    p_h = _checks.vector(p_h, 3, "p_h", "a finite 3-vector")
    p0 = _checks.vector(p_start, 3, "p_start", "a finite 3-vector")
    pf = _checks.vector(p_end, 3, "p_end", "a finite 3-vector")
    i_h = pf - p0
    l_h2 = float(i_h @ i_h)
    if l_h2 <= 1e-18:
        raise ValueError("p_start, p_end are invalid: the reference line must have non-zero length")
    return min(max(float(i_h @ (p_h - p0)) / l_h2, 0.0), 1.0)


def human_progress(p_h, p_start, p_end, c_h: int, h: int) -> float:
    """S_H of eq. (14): ``î_h·(p_h − p_0) / (2 h l_h) + c_h / (2 h)``.

    ``p_start``, ``p_end`` are p_0 and p_f of the current reference line (shared workspace ↔
    human bin), ``c_h`` the number of lines already travelled, ``h`` the human's parts per
    product. The projection ratio î_h·(p_h − p_0)/l_h is clipped to [0, 1] (see
    :func:`line_fraction`).
    """
    _checks.integer(c_h, "c_h", 0)
    _checks.integer(h, "h", 1)
    return line_fraction(p_h, p_start, p_end) / (2 * h) + c_h / (2 * h)


def human_progress_forecast(P, p_start, p_end, c_h: int, h: int) -> np.ndarray:
    """Eq. (14) for each row of ``P`` (N x 3 forecast hand positions, eq. (19)), on the current line.

    The same clipped ratio as :func:`line_fraction`, vectorised for the MPC horizon: a forecast
    cannot know when the hand will arrive, so it stays on the current reference line.
    """
    raw = np.asarray(P)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"P = {P!r:.80} is invalid: must be an N x 3 array of real positions")
    P = np.asarray(raw, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1 or not np.isfinite(P).all():
        raise ValueError(f"P has shape {P.shape}: must be a finite N x 3 array of positions, N >= 1")
    _checks.integer(c_h, "c_h", 0)
    _checks.integer(h, "h", 1)
    p0 = _checks.vector(p_start, 3, "p_start", "a 3-D point")
    i_h = _checks.vector(p_end, 3, "p_end", "a 3-D point") - p0
    l_h2 = float(i_h @ i_h)
    if l_h2 <= 1e-18:
        raise ValueError("p_start, p_end are invalid: the reference line must have non-zero length")
    ratio = np.clip((P - p0) @ i_h / l_h2, 0.0, 1.0)
    return ratio / (2 * h) + c_h / (2 * h)


def fig6_profile(r: int = 2, n_products: int = 1, n: int = 50, length_fwd: float = 1.0,
                 length_bwd: float = 1.0):
    """S_R along the robot's paths for ``n_products`` products (Fig. 6), for plotting.

    Returns ``(x, S_R, marks)``: ``x`` is the number of paths travelled (continuous, one unit per
    path), ``S_R`` from eq. (12), ``marks`` the (x, S_R) pairs at each arrival.
    """
    for name, v, hi in (("r", r, 100), ("n_products", n_products, 1000), ("n", n, 10_000)):
        if _checks.integer(v, name, 2 if name == "n" else 1) > hi:
            raise ValueError(f"{name} = {v!r} is invalid: at most {hi} (a plot needs no more)")
    _checks.positive(length_fwd, "length_fwd", "m")
    _checks.positive(length_bwd, "length_bwd", "m")
    xs, S, marks = [], [], [(0.0, 0.0)]
    for c_r in range(2 * r * n_products):
        length = length_fwd if c_r % 2 == 0 else length_bwd
        for s in np.linspace(0.0, length, n):
            xs.append(c_r + s / length)
            S.append(robot_progress(s, length, c_r, r))
        marks.append((c_r + 1.0, robot_progress(length, length, c_r, r)))
    return np.array(xs), np.array(S), marks
