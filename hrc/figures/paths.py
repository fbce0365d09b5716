"""Figures of the paths chapters (02, 03): Fig. 3, Fig. 4, Fig. 5, the hand exposure along a path,
damping, tracking error.

Plotting code lives here so the notebooks show only the idea. All plots are top views of Baxter's
``base`` frame in metres unless said otherwise, drawn as seen from behind Baxter: x (ahead) points
up the page and y (Baxter's left) to the left. That is chapter 01's top view (``hrc.figures.cell``,
x to the right, y up) turned by 90 degrees.
"""
from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import _checks
from ..params import DEFAULT, Params
from . import _args

GREEN, RED = "tab:green", "tab:red"

MAX_PROFILE_POINTS = 100_000
"""The most points :func:`reach_profile` and :func:`exposure_plot` evaluate along a path (each
point compares every pilot sample: a larger ``n`` only costs time)."""

_PATH = ("sample", "length", "position")
_PATH_WHAT = "a path (hrc.paths.CubicPath)"
_DENSITY = ("samples", "radius", "dims", "score", "level_for_mass")
_DENSITY_WHAT = "a hand density (hrc.paths.HandDensity)"
_LOG = ("t", "s", "p", "error", "done")
_LOG_WHAT = "a run of Algorithm 1 (hrc.kinematics.MoveLog)"


def _library(library, names=()) -> dict:
    """``library``: a non-empty dict {name: path} holding ``names``."""
    _args.mapping(library, "library", "path")
    for name in names:
        if name not in library:
            raise ValueError(f"library has no path {name!r}: must hold {', '.join(map(repr, names))} "
                             f"(it holds {', '.join(map(repr, library))})")
    for name, p in library.items():
        _args.has(p, f"library[{name!r}]", _PATH, _PATH_WHAT)
    return library


def _n_points(n) -> int:
    return _checks.count(n, "n", 2, MAX_PROFILE_POINTS, f"MAX_PROFILE_POINTS = {MAX_PROFILE_POINTS}")


def _cell_marks(ax, params: Params) -> None:
    c = params.cell
    for name, p, col in (("shared workspace", c.shared_ws, "k"), ("robot bin", c.robot_bin, GREEN),
                         ("human bin", c.human_bin, RED), ("human workspace", c.human_ws, RED)):
        ax.plot(p[1], p[0], "s", ms=10, mfc="none", mec=col, mew=2)
        ax.annotate(name, (p[1], p[0]), textcoords="offset points", xytext=(6, 6), fontsize=8)


def _top(ax):
    # y to the left as seen from behind Baxter: plot y on the horizontal axis, inverted
    ax.set_xlabel("y (m, Baxter's left)")
    ax.set_ylabel("x (m, ahead of Baxter)")
    ax.invert_xaxis()
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)


def fig3(library: dict, params: Params = DEFAULT, human_lines=None, ax=None):
    """Fig. 3: the robot's candidate paths (green) and the human's reaches (red), top view.
    ``library``: {name: path} (:func:`hrc.paths.library`; the ``fwd_*`` paths are drawn)."""
    _library(library)
    params = _checks.params(params)
    ax = ax or plt.subplots(figsize=(6, 5))[1]
    for name, p in library.items():
        if not name.startswith("fwd"):
            continue
        pts = p.sample(200)
        ax.plot(pts[:, 1], pts[:, 0], color=GREEN, ls="-" if "efficient" in name else "--",
                label=f"robot: {name[4:]} ({p.length:.2f} m)")
        ax.plot(p.pois[:, 1], p.pois[:, 0], "o", color=GREEN, ms=4)
    c = params.cell
    lines = human_lines if human_lines is not None else [(c.human_bin, c.human_ws)]
    for i, (a, b) in enumerate(lines):
        ax.annotate("", (b[1], b[0]), (a[1], a[0]), arrowprops=dict(arrowstyle="<->", color=RED))
        ax.plot([], [], color=RED, label="human reach" if i == 0 else None)
    _cell_marks(ax, params)
    _top(ax)
    lo, hi = ax.get_ylim()
    ax.set_ylim(lo, hi + 0.08)                 # room above the human workspace for its label
    ax.legend(fontsize=8, loc="best")
    ax.set_title("Fig. 3: robot (green) and human (red) paths")
    return ax


def fig4(library: dict, density, params: Params = DEFAULT, masses=(0.5, 0.8, 0.95), ax=None, n_dots=600,
         zoom: float = 0.05):
    """Fig. 4: pilot hand samples (dots), density contours holding ``masses`` of them, and the
    efficient vs the safe path with their scores. Left: the whole cell; right: ``zoom`` m around the
    worker's place point, where most samples lie. Each contour has its own line style, named in the
    legend.

    The kernel density only draws the contours; the scores are :meth:`hrc.paths.HandDensity.score`,
    which counts pilot samples within ``density.radius`` of the path. Returns the two axes."""
    _library(library, ("fwd_efficient", "fwd_safe"))
    _args.has(density, "density", _DENSITY, _DENSITY_WHAT)
    params = _checks.params(params)
    masses = [_checks.probability(m, "masses") for m in np.atleast_1d(masses)]
    n_dots = _checks.integer(n_dots, "n_dots", 1)
    zoom = _checks.positive(zoom, "zoom", "m")
    if ax is None:
        fig, ax = plt.subplots(1, 2, figsize=(12, 4.4), gridspec_kw={"width_ratios": [1.6, 1]})
    fig = ax[0].figure
    x = density.samples
    c = params.cell
    pick = np.linspace(0, len(x) - 1, min(n_dots, len(x))).astype(int)
    styles = ("-", "--", ":", "-.")
    levels = {m: density.level_for_mass(m) for m in sorted(masses)}
    lo = np.minimum(x.min(axis=0), np.r_[c.robot_bin]) - 0.1
    hi = np.maximum(x.max(axis=0), np.r_[c.robot_bin]) + 0.1
    hw = np.asarray(c.human_ws, float)
    grids = ((lo[0], hi[0], lo[1], hi[1]), (hw[0] - zoom, hw[0] + zoom, hw[1] - zoom, hw[1] + zoom))
    for k, (a, (x0, x1, y0, y1)) in enumerate(zip(ax, grids)):
        gx, gy = np.meshgrid(np.linspace(x0, x1, 200), np.linspace(y0, y1, 200), indexing="ij")
        f = density(np.c_[gx.ravel(), gy.ravel(), np.full(gx.size, x[:, 2].mean())]).reshape(gx.shape)
        a.plot(x[pick, 1], x[pick, 0], ".", color="0.5", ms=2, label="pilot hand positions" if k == 0 else None)
        for i, (m, lev) in enumerate(levels.items()):
            ls = styles[i % len(styles)]
            a.contour(gy, gx, f, levels=[lev], colors=RED, linewidths=1.2, linestyles=ls)
            if k == 0:
                a.plot([], [], color=RED, ls=ls, lw=1.2, label=f"contour holding {100 * m:.0f} % of the samples")
        for name in ("fwd_efficient", "fwd_safe"):
            p = library[name]
            q = p.sample(300)
            a.plot(q[:, 1], q[:, 0], color=GREEN, ls="-" if "efficient" in name else "--", lw=2,
                   label=f"{name[4:]} path: score {density.score(p):.4f}" if k == 0 else None)
        _top(a)
    _cell_marks(ax[0], params)
    ax[1].plot(hw[1], hw[0], "+", color="k", ms=10)
    ax[1].annotate("human workspace", (hw[1], hw[0]), textcoords="offset points", xytext=(6, -12), fontsize=8)
    ax[1].set_xlim(hw[1] + zoom, hw[1] - zoom)                # y still grows to the left
    ax[1].set_ylim(hw[0] - zoom, hw[0] + zoom)
    ax[0].set_title("Fig. 4: hand density and the two robot paths")
    ax[1].set_title(f"{100 * zoom:.0f} cm around the human workspace")
    fig.legend(loc="lower center", ncol=3, fontsize=8, bbox_to_anchor=(0.5, -0.08), frameon=False)
    return ax


def reach_profile(density, path, n: int = 2000):
    """(s, f): the fraction f(s) of pilot hand samples within ``density.radius`` of p(s) (in the
    density's ``dims``), at ``n`` points evenly spaced in arc length. Its mean is
    :meth:`~hrc.paths.HandDensity.score` (a mean per metre); ``f.mean() * path.length``, the integral
    of f over the path, is the exposure per trip: proportional to the time a random pilot hand spends
    within reach of the gripper when the path is driven at constant speed.
    ``n``: an integer in [2, MAX_PROFILE_POINTS]."""
    _args.has(density, "density", _DENSITY, _DENSITY_WHAT)
    _args.has(path, "path", _PATH, _PATH_WHAT)
    n = _n_points(n)
    d = list(density.dims)
    s = np.linspace(0.0, path.length, n)
    pts = path.position(s)[:, d]
    r2 = density.radius ** 2
    f = np.array([np.mean(((density.samples[:, d] - p) ** 2).sum(axis=1) < r2) for p in pts])
    return s, f


def exposure_plot(library: dict, density, names=("fwd_efficient", "fwd_safe"), ax=None, n: int = 2000):
    """Left: f(s) of :func:`reach_profile` for each path; right: the exposure accumulated along the
    path, ∫_0^s f ds (m). Both paths start over the shared workspace, where nearly all of it lies.
    ``library`` holds the paths ``names``; ``n`` as in :func:`reach_profile`."""
    if isinstance(names, str):
        raise ValueError(f"names = {names!r} is invalid: must be a sequence of path names, not one string")
    _library(library, tuple(names))
    _args.has(density, "density", _DENSITY, _DENSITY_WHAT)
    n = _n_points(n)
    if ax is None:
        fig, ax = plt.subplots(1, 2, figsize=(11, 3.6))
    for name in names:
        s, f = reach_profile(density, library[name], n)
        ls = "-" if "efficient" in name else "--"
        ax[0].plot(100 * s, f, color=GREEN, ls=ls, label=name[4:])
        cum = np.r_[0.0, np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(s))]
        ax[1].plot(100 * s, cum, color=GREEN, ls=ls, label=f"{name[4:]}: {cum[-1]:.4f} m in all")
    ax[0].set_xlabel("s (cm from the shared workspace)")
    ax[0].set_ylabel(f"share of hand samples within {density.radius:.2f} m")
    ax[1].set_xlabel("s (cm from the shared workspace)")
    ax[1].set_ylabel("exposure so far (m)")
    for a in ax:
        a.set_xlim(0, 30)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    ax[0].set_title("hand within reach, along the path")
    ax[1].set_title("exposure accumulated along the path")
    return ax


def tracking_summary(log, length: float | None = None, t_start: float = 0.1, s_end: float = 0.01) -> dict:
    """Distance from the path of one :func:`hrc.kinematics.move_robot` run, split in three windows:

    * ``start``: the first ``t_start`` s, while the joints come up to speed (the first 10 ms step
      leaves the path by an amount that grows with v);
    * ``end``: the last ``s_end`` m of arc length, where the arm brakes and may run past the end of
      the path (the distance to the path is then the distance to its end point);
    * ``steady``: everything between, the tracking error proper (max and RMS).

    Values in mm; ``length`` defaults to the largest s the run reached."""
    _args.has(log, "log", _LOG, _LOG_WHAT)
    if len(np.asarray(log.t)) == 0:
        raise ValueError("log is empty: must hold at least one tick")
    if length is not None:
        _checks.positive(length, "length", "m")
    _checks.nonnegative(t_start, "t_start", "s")
    _checks.nonnegative(s_end, "s_end", "m")
    t, s, e = np.asarray(log.t), np.asarray(log.s), 1e3 * np.asarray(log.error)
    total = float(s.max()) if length is None else float(length)
    start, end = t < t_start, s >= total - s_end
    mid = ~start & ~end

    def pick(m, f):
        return float(f(e[m])) if m.any() else float("nan")

    return {"duration_s": float(t[-1]), "start_max_mm": pick(start, np.max), "steady_max_mm": pick(mid, np.max),
            "steady_rms_mm": pick(mid, lambda x: np.sqrt(np.mean(x ** 2))), "end_max_mm": pick(end, np.max),
            "done": bool(log.done)}


def fig5(path, log_ref, log_comp, ax=None, zoom=None):
    """Fig. 5: the path followed with ρ2 = 0 (reference direction only) and with ρ1 = ρ2 = 0.5
    (compensated); left: top view, right: distance from the path along s (legend: the largest
    steady-state distance, see :func:`tracking_summary`)."""
    _args.has(path, "path", _PATH, _PATH_WHAT)
    _args.has(log_ref, "log_ref", _LOG, _LOG_WHAT)
    _args.has(log_comp, "log_comp", _LOG, _LOG_WHAT)
    if ax is None:
        fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    pts = path.sample(300)
    ax[0].plot(pts[:, 1], pts[:, 0], "k-", lw=3, alpha=0.3, label="path p(s)")
    ax[0].plot(log_ref.p[:, 1], log_ref.p[:, 0], color="tab:orange", label=r"$\rho_2 = 0$")
    ax[0].plot(log_comp.p[:, 1], log_comp.p[:, 0], color="tab:blue", label=r"$\rho_1 = \rho_2 = 0.5$")
    _top(ax[0])
    ax[0].legend(fontsize=8)
    if zoom is not None:
        (x0, x1), (y0, y1) = zoom
        ax[0].set_xlim(y1, y0)
        ax[0].set_ylim(x0, x1)
    for log, col, lab in ((log_ref, "tab:orange", r"$\rho_2 = 0$"), (log_comp, "tab:blue", r"$\rho_1=\rho_2=0.5$")):
        st = tracking_summary(log, path.length)
        ax[1].plot(log.s, 1e3 * log.error, color=col, label=f"{lab}: steady-state max {st['steady_max_mm']:.2f} mm")
    ax[1].set_xlabel("s (m)")
    ax[1].set_ylabel("distance from the path (mm)")
    ax[1].grid(alpha=0.3)
    ax[1].legend(fontsize=8)
    ax[0].set_title("Fig. 5: reference vs compensated")
    return ax


def damping_plot(sigmas, lambdas, ax=None):
    """Gain σ/(σ² + λ²) of the damped inverse along one singular direction, vs σ, per λ; 1/σ dashed.
    ``sigmas``: singular values > 0 (a 1-D array); ``lambdas``: damping factors > 0."""
    sigmas = _args.array(sigmas, "sigmas", 1, what="a 1-D array of singular values > 0")
    if len(sigmas) == 0 or not np.all(np.isfinite(sigmas) & (sigmas > 0)):
        raise ValueError(f"sigmas = {sigmas} is invalid: must be finite singular values > 0 (at least one)")
    if isinstance(lambdas, str) or not hasattr(lambdas, "__iter__"):
        raise ValueError(f"lambdas = {lambdas!r} is invalid: must be a sequence of damping factors > 0")
    for lam in lambdas:
        _checks.positive(lam, "lambdas")
    ax = ax or plt.subplots(figsize=(6, 4))[1]
    ax.loglog(sigmas, 1 / sigmas, "k--", label=r"pseudo-inverse $1/\sigma$")
    for lam in lambdas:
        ax.loglog(sigmas, sigmas / (sigmas ** 2 + lam ** 2), label=fr"$\lambda$ = {lam}")
        ax.axhline(1 / (2 * lam), color="0.7", lw=0.8, ls=":")
    ax.set_xlabel(r"singular value $\sigma$ of J")
    ax.set_ylabel(r"joint speed per unit task speed")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return ax


def tracking_plot(logs: dict, ax=None, t_start: float = 0.1):
    """Distance from the path vs time for several runs of Algorithm 1 (``{label: MoveLog}``); the
    start window of :func:`tracking_summary` is shaded, the legend gives each steady-state max."""
    _args.mapping(logs, "logs", "MoveLog")
    for label, log in logs.items():
        _args.has(log, f"logs[{label!r}]", _LOG, _LOG_WHAT)
    _checks.nonnegative(t_start, "t_start", "s")
    ax = ax or plt.subplots(figsize=(7, 4))[1]
    for label, log in logs.items():
        st = tracking_summary(log, t_start=t_start)
        ax.plot(log.t, 1e3 * log.error, label=f"{label}: steady-state max {st['steady_max_mm']:.2f} mm")
    ax.axvspan(0, t_start, color="0.9", zorder=0)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("distance from the path (mm)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return ax
