"""Every number of the model, in one place (Table I and Sections III–V of the paper).

Each field's metadata says where its value comes from: ``paper (eq. N)`` when the paper
gives it, ``chosen: <why>`` when the paper leaves it open. Units are SI; the path velocity
``v`` is normalised to [0, 1] (``v = 1`` is ``ControlParams.v_phys`` metres per second).

All dataclasses are frozen and validate themselves: a bad value raises ``ValueError``
naming the field and the rule it breaks. ``Params()`` bundles the defaults;
``dataclasses.replace`` makes variants. ``Params.to_json`` / ``Params.from_json`` round-trip all
of it (nested by group, typed, validated on load): the ``params.json`` of a trial.
"""
from __future__ import annotations

import dataclasses
import json
import math
import numbers
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any


def _f(default: Any, source: str, symbol: str | None = None, unit: str = "") -> Any:
    """A dataclass field with its provenance (``source``), paper symbol and unit."""
    return field(default=default, metadata={"source": source, "symbol": symbol, "unit": unit})


def _short(value: Any) -> str:
    """``repr(value)`` cut short (``hrc._checks.short``: a million-element tuple is not echoed whole)."""
    from ._checks import short

    return short(value)


def _check(ok: bool, name: str, rule: str, value: Any) -> None:
    if not ok:
        raise ValueError(f"{name} = {_short(value)} is invalid: {rule}")


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


MAX_MAGNITUDE = 1e6
"""No float parameter of this model, in its SI unit, is larger than a million in magnitude (the largest
default is kv_servo = 1000): a bound at the door, so that 1e308 cannot overflow deep in the loop."""
MAX_TUPLE = 16
"""The longest tuple a parameter holds (a point has 3 entries, the path table a few rows)."""

WORK_BOUNDS: dict[str, tuple[float, float, str]] = {
    "TaskParams.N_p": (1, 10_000, "consoles in one block of work (a trial, or the training block of n_training "
                                  "products); a trial is cut at its max_time anyway"),
    "TaskParams.h": (1, 10, "parts the worker fetches per console"),
    "TaskParams.r": (1, 10, "parts the robot fetches per console; each is a pick, two paths and a place"),
    "TaskParams.n_training": (1, 10_000, "products of the training block; identification is linear in them "
                                         "and 10 000 are far more than any session"),
    "ControlParams.dt_physics": (1e-4, 0.01, "s; below 0.1 ms a 600 s trial is over six million MuJoCo steps, "
                                             "above 10 ms Baxter's velocity servo is no longer stable"),
    "ControlParams.Ts_clik": (1e-3, 0.1, "s; a CLIK tick runs MPC, RLS and the trust update: 1 kHz at most, 10 Hz "
                                         "at least for a reach of ~1 m/s"),
    "ControlParams.Ts_mpc": (1e-3, 2.0, "s; one solve per tick at most, one every 2 s at least"),
    "MPCParams.N": (1, 200, "steps of look-ahead; 200 are 20 s at 10 Hz, longer than a robot path, and the "
                            "condensed QP grows as N^2"),
    "MPCParams.scp_iters": (1, 20, "linearisation passes per solve; two settle it"),
    "RLSParams.i": (1, 20, "past velocities in the regressor of eq. (17)"),
    "RLSParams.j": (1, 20, "past positions in the regressor of eq. (17)"),
    "PathSelectionParams.avg_window": (1, 10_000, "MPC ticks in T_avg; 10 000 are 1000 s at 10 Hz, longer "
                                                  "than a trial"),
    "MocapParams.rate": (1.0, 1000.0, "Hz; PhaseSpace's cameras run at up to 960 Hz"),
    "MocapParams.dropout_burst": (1.0, 1000.0, "frames; an occlusion of 10 s at 100 Hz"),
    "PathPlanParams.n_pilot": (10, 200_000, "hand samples of the pilot study, simulated one by one "
                                            "(MAX_PILOT, 100 times the default)"),
}
"""The range of every parameter that sets an amount of work (ticks, solver size, samples, loop
counts): ``"Group.field": (lo, hi, why)``. Checked by every group on construction (and so on
``--params``), and said in the parameter table's source column (:meth:`Params.rows`)."""


def _bound_text(key: str) -> str:
    lo, hi, why = WORK_BOUNDS[key]
    return f"bounded to [{lo:g}, {hi:g}]: {why}"


def _finite(obj: Any) -> None:
    """Every numeric field (one whose default is a number or a tuple of numbers) must hold a
    finite number: no NaN, no inf, and no string, None or bool in its place; a float at most
    :data:`MAX_MAGNITUDE` in size, a tuple at most :data:`MAX_TUPLE` long; and a field of
    :data:`WORK_BOUNDS` within its range."""
    group = type(obj).__name__
    for f in dataclasses.fields(obj):
        val, default = getattr(obj, f.name), f.default
        name = f"{group}.{f.name}"
        if isinstance(val, tuple):
            _check(len(val) <= MAX_TUPLE, name, f"must hold at most {MAX_TUPLE} entries, not {len(val)}", val)
        numeric = _is_number(default) or (isinstance(default, tuple) and all(map(_is_number, default)))
        if not numeric:
            continue
        vals = val if isinstance(val, tuple) else (val,)
        _check(isinstance(val, tuple) == isinstance(default, tuple) and all(map(_is_number, vals)), name,
               "must be a number" if not isinstance(default, tuple) else "must be a tuple of numbers", val)
        _check(all(isinstance(v, int) or math.isfinite(v) for v in vals), name, "must be finite", val)
        if not isinstance(default, int):     # an integer is never converted to float (10**400 would overflow)
            _check(all(abs(v) <= MAX_MAGNITUDE for v in vals), name,
                   f"must be at most {MAX_MAGNITUDE:g} in magnitude (MAX_MAGNITUDE, SI units)", val)
        if name in WORK_BOUNDS:
            lo, hi, why = WORK_BOUNDS[name]
            _check(lo <= val <= hi, name, f"must lie in [{lo:g}, {hi:g}] ({why})", val)


def _positive(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        _check(v > 0, f"{type(obj).__name__}.{n}", "must be > 0", v)


def _nonneg(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        _check(v >= 0, f"{type(obj).__name__}.{n}", "must be >= 0", v)


def _unit_interval(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        _check(0.0 <= v <= 1.0, f"{type(obj).__name__}.{n}", "must lie in [0, 1]", v)


def _sum_to_one(obj: Any, a: str, b: str) -> None:
    va, vb = getattr(obj, a), getattr(obj, b)
    _check(abs(va + vb - 1.0) <= 1e-9, f"{type(obj).__name__}.{a} + {b}",
           "must equal 1 (the paper's convex weighting)", va + vb)


@dataclass(frozen=True)
class TaskParams:
    """The assembly task of Section V-D."""

    N_p: int = _f(3, "paper (Section V-D): three center consoles per condition", "N_p")
    h: int = _f(1, "paper (Section V-D): the human fetches the face plate", "h")
    r: int = _f(2, "paper (Section V-D): the robot fetches the I-drive and the switch row", "r")
    t_pick: float = _f(0.8, "chosen: Baxter's gripper closes and lifts in under a second", None, "s")
    t_place: float = _f(0.8, "chosen: same as a pick", None, "s")
    n_training: int = _f(12, "chosen: products in the training block, assembled in the simulated cell (Section V-E: until the worker is familiar; hrc.study.design.training): 4 to get familiar with the unchanged pHRI controller, then 8 with the robot slowed, unchanged, hurried, unchanged (2 each), one trust report after each; several minutes of the worker's time (328 s simulated for chapter 06's participant 15, about three of its trials), four conditions' worth of products (N_p = 3 each), and the largest block the 20-participant study affords on two cores (chapter 06 gives the identification error it leaves)", None)

    def __post_init__(self) -> None:
        _finite(self)
        for n in ("N_p", "h", "r", "n_training"):
            v = getattr(self, n)
            _check(isinstance(v, int) and v >= 1, f"TaskParams.{n}", "must be an integer >= 1", v)
        _nonneg(self, "t_pick", "t_place")


@dataclass(frozen=True)
class ControlParams:
    """Joint velocity control, Section III-B, and the loop's rates (DESIGN.md)."""

    dt_physics: float = _f(0.002, "chosen: 500 Hz physics, stable for Baxter's velocity servo", None, "s")
    Ts_clik: float = _f(0.01, "chosen: 100 Hz, the rate of Baxter's joint velocity interface", "Ts_clik", "s")
    Ts_mpc: float = _f(0.1, "chosen: 10 Hz, ten CLIK ticks per MPC solve; the T_s of eq. (13)", "Ts", "s")
    rho1: float = _f(0.5, "paper (Section III-B): accuracy and speed weighted equally", "rho_1")
    rho2: float = _f(0.5, "paper (Section III-B)", "rho_2")
    K: float = _f(0.01, "paper (Section V, eq. 11): K = 0.01 I", "K", "1/s")
    damping: float = _f(0.05, "chosen: bounds |qdot| by |xdot|/(2 lambda) near singularities", "lambda")
    v_phys: float = _f(0.4, "chosen: the end-effector speed behind v = 1, a brisk but safe Baxter move; the one physical scale the paper leaves open (its v is normalised), chosen so that the pHRI robot of a typical worker averages v near the paper's 0.5", "v_phys", "m/s")
    kv_servo: float = _f(1000.0, "chosen: gain of MuJoCo's (implicit) velocity servo; a step is within 1 % after 50 ms on every joint", None, "N m s/rad")

    def __post_init__(self) -> None:
        _finite(self)
        _positive(self, "dt_physics", "Ts_clik", "Ts_mpc", "K", "damping", "v_phys", "kv_servo")
        _unit_interval(self, "rho1", "rho2")
        _sum_to_one(self, "rho1", "rho2")
        ratio = self.Ts_clik / self.dt_physics
        _check(abs(ratio - round(ratio)) < 1e-9, "ControlParams.Ts_clik",
               "must be a whole number of physics steps", self.Ts_clik)
        ratio = self.Ts_mpc / self.Ts_clik
        _check(abs(ratio - round(ratio)) < 1e-9, "ControlParams.Ts_mpc",
               "must be a whole number of CLIK ticks", self.Ts_mpc)


@dataclass(frozen=True)
class Solver:
    """One solver of eqs. (15) and (23), an entry of :data:`MPC_SOLVERS`."""

    module: str     # the Python module it is imported as
    method: str     # how it solves, in a few words
    tol: float      # the tolerance it runs at, unless MPCParams.solver_tol says otherwise
    source: str     # why that tolerance ("chosen: ...")

    def __post_init__(self) -> None:
        for name in ("module", "method"):
            val = getattr(self, name)
            _check(isinstance(val, str) and bool(val.strip()), f"Solver.{name}", "must be a non-empty string", val)
        _check(_is_number(self.tol) and 0.0 < self.tol < 1e-4, "Solver.tol", "must be a number in (0, 1e-4)", self.tol)
        _check(isinstance(self.source, str) and self.source.startswith("chosen: "), "Solver.source",
               "must say why the tolerance: 'chosen: ...'", self.source)


MPC_SOLVERS: dict[str, Solver] = {
    "CLARABEL": Solver("clarabel", "interior point (conic)", 1e-13,
                       "chosen: at Clarabel's default 1e-8 the plans of eq. (23) are only ~1e-3 accurate (the |.| kinks "
                       "of eqs. (21)-(22) are weakly active, where an interior point converges like sqrt(tolerance)); at "
                       "1e-13 they are within 5e-6 of the exact optimum of each pass (tests/test_mpc_bounds.py)"),
    "OSQP": Solver("osqp", "ADMM (first order), then an exact solve on its active set (polish)", 1e-9,
                   "chosen: ADMM converges linearly and OSQP's default 1e-3 is a plan off by ~1e-3; at 1e-9 with polish "
                   "its plans are within 1e-6 of Clarabel's on the passes of a C3 trial (tests/test_solver_settings.py)"),
    "HIGHS": Solver("highspy", "active set (HiGHS's QP solver)", 1e-9,
                    "chosen: an active-set answer is exact on its active set; the primal and dual feasibility "
                    "tolerances (default 1e-7) say when a bound counts as met: 1e-9, within 1e-6 of Clarabel's plans"),
    "DAQP": Solver("daqp", "dual active set (exact)", 1e-10,
                   "chosen: the primal tolerance of the exact-optimum reference of tests/test_mpc_bounds.py "
                   "(hrc.book.bench_tick.pass_accuracy)"),
    "SCS": Solver("scs", "ADMM (first order) on the conic form", 1e-9,
                  "chosen: as OSQP's (its default 1e-4 is far too loose for a plan): within 1e-6 of Clarabel's plans"),
}
"""The one list of the solvers of eqs. (15) and (23), by cvxpy's name, the default first: the ones
installed with hrc (each a dependency in pyproject.toml: clarabel, osqp, highspy, daqp, scs);
ECOS and the other solvers cvxpy knows are not installed here, so not listed. How a problem
reaches each of them and each one's options: :mod:`hrc.nmpc.solvers`."""

_installed: dict[str, bool] = {}
"""Whether each solver module is importable (found once per process, without importing it)."""


def check_solver(name: Any, what: str = "MPCParams.solver") -> str:
    """``name`` if it is a solver of :data:`MPC_SOLVERS` whose module is installed; ValueError naming
    ``what`` and the choices otherwise."""
    _check(isinstance(name, str), what, "must be a string", name)
    _check(name in MPC_SOLVERS, what, f"must be one of {', '.join(MPC_SOLVERS)} (the solvers of eqs. (15) and (23) "
           "installed with hrc, hrc.params.MPC_SOLVERS)", name)
    module = MPC_SOLVERS[name].module
    if module not in _installed:
        import importlib.util

        _installed[module] = importlib.util.find_spec(module) is not None
    _check(_installed[module], what, f"its module {module} is not installed (pip install {module})", name)
    return name


@dataclass(frozen=True)
class MPCParams:
    """The pHRI MPC of eq. (15) and the trust-constrained MPC of eq. (23)."""

    N: int = _f(15, "chosen: 1.5 s of look-ahead at 10 Hz, about two reaches of the hand or one robot path at full speed", "N")
    Q: float = _f(1.0, "paper (Section IV-A): equal Q and R, so that adaptability and efficiency have equal effects; Q weighs the progress gap in units of S_scale, so its effective weight on the unscaled gap is Q / S_scale^2 = 29.7 R at S_scale = 0.1835", "Q")
    R: float = _f(1.0, "paper (Section IV-A)", "R")
    S_scale: float = _f(0.1835, "chosen: by the paper's equal-effect principle (Section IV-A), from the MPC's own model and no trial outcome (hrc.nmpc.model.equal_effect_scale): a speed deviation dv held over the horizon opens the gap g k dv at step k of eq. (13), whose rms over k = 1..N is g sqrt((N+1)(2N+1)/6) dv; measuring the gap in that unit makes, with Q = R, the gap a deviation opens cost what the deviation costs. g = Ts v_phys / (2 r l) on the efficient path (l = 0.4954 m: g = 0.02018), N = 15: 0.1835 (recompute it if N, Ts, v_phys, r or the paths change). Runnable alternatives: 0.05, the earlier choice (effective gap weight 400 R: stop-and-go, issue 28), and 1, the paper-literal unscaled gap", "S_scale")
    W: float = _f(1.0, "chosen: trust weighted like progress and speed", "W")
    v_bar_R: float = _f(1.0, "paper (Section IV-A): normalised maximal path velocity", "v_bar_R")
    T_min: float = _f(0.55, "chosen: the population's default, used only where a participant's training identified nothing (too few finished products); each participant's own T_min is set from their training reports (hrc.trust.T_min_from_reports)", "T_min")
    T_bar: float = _f(1.0, "chosen: trust is normalised to [0, 1]", "T_bar")
    slack_penalty: float = _f(100.0, "chosen: exact-penalty weight on the trust slack, above any multiplier seen", None)
    scp_iters: int = _f(2, "chosen: the linearisation of v_ref(S_R) settles in two passes", None)
    solver: str = _f("CLARABEL", "chosen: interior point, robust on this small conic problem; one of MPC_SOLVERS, the solvers installed with hrc (how each is reached and its options: hrc.nmpc.solvers; hrc ... --mpc-solver NAME)", None)
    solver_tol: float | None = _f(None, "chosen: null = the chosen solver's own tolerance of MPC_SOLVERS (Clarabel's 1e-13); a number in (0, 1e-4) runs whichever solver at that tolerance instead", None)
    backend: str = _f("direct", "chosen: how PHRIMPC / TrustMPC reach the solver; 'direct' = the problems built once by hand and handed to the solver's own API (eq. (23)'s convex passes; eq. (15) by an exact active-set iteration, OSQP when it does not settle), 'cvxpy' = the DPP reference formulation with `solver` (tested equal to 1e-5)", None)

    def __post_init__(self) -> None:
        _finite(self)
        _check(isinstance(self.N, int) and self.N >= 1, "MPCParams.N", "horizon must be an integer >= 1", self.N)
        _positive(self, "v_bar_R", "slack_penalty", "S_scale")
        _nonneg(self, "Q", "R", "W")
        _check(self.Q + self.R > 0, "MPCParams.Q + R", "at least one weight must be > 0", self.Q + self.R)
        _check(0.0 <= self.T_min < self.T_bar, "MPCParams.T_min", "must satisfy 0 <= T_min < T_bar", self.T_min)
        _check(isinstance(self.scp_iters, int) and self.scp_iters >= 1, "MPCParams.scp_iters",
               "must be an integer >= 1", self.scp_iters)
        check_solver(self.solver)
        _check(self.solver_tol is None or (_is_number(self.solver_tol) and 0.0 < self.solver_tol < 1e-4),
               "MPCParams.solver_tol", "must be null (the solver's own tolerance, MPC_SOLVERS) or a number in (0, 1e-4)",
               self.solver_tol)
        _check(self.backend in ("direct", "cvxpy"), "MPCParams.backend", "must be 'direct' or 'cvxpy'", self.backend)


@dataclass(frozen=True)
class TrustParams:
    """Performance models (21)–(22) and trust dynamics (20)."""

    w1: float = _f(0.5, "chosen: lagging behind the robot and speed weighted equally", "w_1")
    w2: float = _f(0.5, "chosen: see w1", "w_2")
    w3: float = _f(0.5, "chosen: desynchronisation and speed weighted equally", "w_3")
    w4: float = _f(0.5, "chosen: see w3", "w_4")
    P_H_bar: float = _f(1.0, "paper (eq. 21)", "P_H_bar")
    P_R_bar: float = _f(1.0, "paper (eq. 22)", "P_R_bar")
    v_H_bar: float = _f(1.0, "chosen: a brisk reach peaks near 1 m/s", "v_H_bar", "m/s")
    a: float = _f(0.8, "chosen: population mean; identified per participant (Section IV-C)", "a")
    b: float = _f(0.1, "chosen: population mean; identified per participant", "b")
    c: float = _f(0.1, "chosen: population mean; identified per participant", "c")
    T0: float = _f(0.8, "chosen: the trust a participant brings to the training block (the start of their reports, hrc.trust.report_trust) and the computed trust at the start of each trial", "T(0)")

    def __post_init__(self) -> None:
        _finite(self)
        _unit_interval(self, "w1", "w2", "w3", "w4")
        _sum_to_one(self, "w1", "w2")
        _sum_to_one(self, "w3", "w4")
        _positive(self, "P_H_bar", "P_R_bar", "v_H_bar")
        _nonneg(self, "a", "b", "c")
        _check(self.a < 1.0, "TrustParams.a", "must be < 1 so trust dynamics are stable", self.a)
        _check(self.a + self.b + self.c <= 1.0 + 1e-9, "TrustParams.a + b + c",
               "must be <= 1 so that eq. (20) keeps trust in [0, 1]", self.a + self.b + self.c)
        _unit_interval(self, "T0")


@dataclass(frozen=True)
class RLSParams:
    """Human hand velocity estimation, eqs. (16)–(19)."""

    i: int = _f(2, "chosen: present and one past velocity (paper: i >= 1)", "i")
    j: int = _f(1, "chosen: present and one past position (paper: j >= 1)", "j")
    F0: float = _f(1e3, "chosen: large initial covariance, so RLS starts as batch least squares", "F(0)")
    forgetting: float = _f(1.0, "chosen: 1 = the paper's plain RLS (eq. 18)", None)
    eps: float = _f(1e-6, "chosen: termination tolerance on |theta(k) - theta(k-1)|", "epsilon")
    v_max: float = _f(2.0, "chosen: forecast speeds capped at twice a brisk reach, so an unstable fit cannot run away", None, "m/s")
    velocity: str = _f("kalman", "chosen: how v_h(k) is measured from mocap positions; 'kalman' = a constant-velocity Kalman filter whose process noise is the hand model's own peak acceleration of a fast reach (hrc.human.reach_accel_peak) and whose measurement noise is MocapParams.noise; 'difference' = the paper-literal backward difference (p(k) - p(k-1))/T_s, mostly noise at 2 mm jitter", None)

    def __post_init__(self) -> None:
        _finite(self)
        for n in ("i", "j"):
            v = getattr(self, n)
            _check(isinstance(v, int) and v >= 1, f"RLSParams.{n}", "must be an integer >= 1 (eq. 17)", v)
        _positive(self, "F0", "eps", "v_max")
        _check(0.0 < self.forgetting <= 1.0, "RLSParams.forgetting", "must lie in (0, 1]", self.forgetting)
        _check(self.velocity in ("kalman", "difference"), "RLSParams.velocity",
               "must be 'kalman' or 'difference'", self.velocity)


@dataclass(frozen=True)
class EmotionParams:
    """Safety and efficiency indices of Section IV-D."""

    L_S: float = _f(0.15, "chosen: 15 cm between gripper and hand, a hand's width plus tracking error", "L_S", "m")
    L_E: float = _f(0.5, "paper (Section IV-D)", "L_E")

    def __post_init__(self) -> None:
        _finite(self)
        _positive(self, "L_S", "L_E")


PATH_KINDS = ("safe", "efficient")
"""The kinds of path ``hrc.paths.library`` builds (``fwd_<kind>``, ``bwd_<kind>``): what a path table may name."""


@dataclass(frozen=True)
class PathSelectionParams:
    """Trust lookup table of Section III-A: T_avg below the threshold selects the safe path.

    ``table`` rows are ``(T_low, kind)`` sorted by ``T_low``: a row applies from its ``T_low``
    up to the next row's; T_avg under the first ``T_low`` takes the first (most cautious) row.
    ``kind`` names paths ``fwd_<kind>`` / ``bwd_<kind>`` of ``hrc.paths.library``. ``None`` is
    a two-row table (chosen; the paper gives none): ``((0.0, "safe"), (split, "efficient"))``, the
    split at ``T_min + margin`` (margin 0: at T_min) when ``relative`` (T_min: the participant's own,
    ``MPCParams.T_min``, which the study sets from their training block),
    else at ``T_safe``. A given ``table`` is absolute.
    """

    T_safe: float = _f(0.65, "chosen: between T_min = 0.55 and the ~0.8 of a synchronised trial, so only a clear drop in trust picks the safe path; the split only when relative is False (one threshold for everybody)", "T_avg threshold")
    avg_window: int = _f(50, "chosen: T_avg is the mean of the last 5 s of MPC ticks", None)
    table: tuple | None = _f(None, "chosen: None = two rows split at T_min + margin (relative) or T_safe (the paper gives no table)", None)
    relative: bool = _f(True, "chosen: the split moves with the participant's own T_min (set by their training block), because trust lives on each participant's own scale (their identified a, b, c): one absolute split sends a participant whose trust lives below it onto the safe path at every path end and never moves one whose trust lives above it; the paper sets its thresholds per task and individual", None)
    margin: float = _f(0.0, "chosen: the split is the participant's T_min itself. T_min is the lower quartile of the trust they reported in ordinary training collaboration (hrc.trust.T_min_from_reports), so a T_avg below it is a clear drop for this participant, the one case the safe path is for; the two levers share the threshold: eq. (23) holds the predicted trust at T_min every 0.1 s, and when the 5 s average has fallen below it all the same, the next path is the safe one. (0.10 above T_min, the first choice, put the split above the trust most participants live at: the safe path at 9 to 12 of 12 path ends, a per-participant constant, not a response to trust)", "T_avg - T_min")

    @property
    def rows(self) -> tuple:
        """The lookup table as ``((T_low, kind), ...)`` for the population's T_min
        (``MPCParams().T_min``); :meth:`rows_for` gives a participant's."""
        return self.rows_for(MPCParams().T_min)

    def rows_for(self, T_min: float) -> tuple:
        """The lookup table ``((T_low, kind), ...)``, thresholds strictly increasing, for a
        participant whose trust floor is ``T_min`` (used only when ``relative`` and no ``table``)."""
        _check(isinstance(T_min, numbers.Real) and not isinstance(T_min, bool) and 0.0 <= T_min <= 1.0,
               "PathSelectionParams.rows_for: T_min", "must be a trust threshold in [0, 1]", T_min)
        if self.table is not None:
            return self.table
        split = round(T_min + self.margin, 12) if self.relative else self.T_safe    # 0.55 + 0.1 is 0.65, not 0.65000000000000002
        if split <= 0.0:                                  # no floor (T_min = 0): never the safe path
            return ((0.0, "efficient"),)
        return ((0.0, "safe"), (split, "efficient"))

    def __post_init__(self) -> None:
        _finite(self)
        _unit_interval(self, "T_safe")
        _check(isinstance(self.relative, bool), "PathSelectionParams.relative", "must be True or False", self.relative)
        _check(0.0 <= self.margin < 1.0, "PathSelectionParams.margin", "must lie in [0, 1) (trust above T_min)",
               self.margin)
        _check(isinstance(self.avg_window, int) and self.avg_window >= 1, "PathSelectionParams.avg_window",
               "must be an integer >= 1", self.avg_window)
        if self.table is not None:
            t = self.table
            _check(isinstance(t, tuple) and len(t) >= 1, "PathSelectionParams.table",
                   "must be a non-empty tuple of (T_low, kind) rows", t)
            for row in t:
                _check(isinstance(row, tuple) and len(row) == 2 and isinstance(row[0], (int, float))
                       and not isinstance(row[0], bool) and math.isfinite(row[0])
                       and isinstance(row[1], str) and row[1].isidentifier(),
                       "PathSelectionParams.table", "rows must be (finite T_low, identifier kind)", row)
                _check(row[1] in PATH_KINDS, "PathSelectionParams.table",
                       f"a row's kind must be one of {', '.join(PATH_KINDS)} (the paths of hrc.paths.library)", row)
            lows = [row[0] for row in t]
            _check(all(x < y for x, y in zip(lows, lows[1:])), "PathSelectionParams.table",
                   "thresholds T_low must be strictly increasing", lows)


@dataclass(frozen=True)
class MocapParams:
    """Motion capture (Section V-C: PhaseSpace)."""

    rate: float = _f(100.0, "chosen: 100 Hz, within PhaseSpace's range", None, "Hz")
    noise: float = _f(0.002, "chosen: 2 mm, an active-marker system's typical jitter", None, "m")
    dropout: float = _f(0.01, "chosen: 1 % of frames lost to occlusion", None)
    dropout_burst: float = _f(3.0, "chosen: occlusions last a few frames, mean 3 (30 ms)", None, "frames")

    def __post_init__(self) -> None:
        _finite(self)
        _positive(self, "rate")
        _nonneg(self, "noise")
        _check(0.0 <= self.dropout < 1.0, "MocapParams.dropout", "must lie in [0, 1)", self.dropout)
        _check(self.dropout_burst >= 1.0, "MocapParams.dropout_burst", "must be >= 1 frame", self.dropout_burst)
        _check(self.dropout / (1.0 - self.dropout) <= self.dropout_burst, "MocapParams.dropout",
               "must satisfy dropout / (1 - dropout) <= dropout_burst (a reachable on/off chain)", self.dropout)


@dataclass(frozen=True)
class HumanParams:
    """Synthetic workers (Sections IV-A, V-D, VI-C): population of traits and hand-motion timing.

    Every value is chosen (the paper reports no hand kinematics); means ``*_mean``, spreads ``*_sd``.
    """

    peak_speed_mean: float = _f(0.9, "chosen: unhurried 0.5 m table-top reaches peak near 1 m/s", None, "m/s")
    peak_speed_sd: float = _f(0.15, "chosen: between-worker spread of brisk vs slow reachers", None, "m/s")
    peak_speed_min: float = _f(0.4, "chosen: slowest plausible deliberate reach", None, "m/s")
    speed_cv_mean: float = _f(0.10, "chosen: reach-to-reach speed variability of about 10 %", None)
    speed_cv_sd: float = _f(0.03, "chosen: as the field above", None)
    assembly_time_mean: float = _f(12.0, "chosen: two parts screwed onto a face plate by hand, about 12 s", None, "s")
    assembly_time_sd: float = _f(4.0, "chosen: between-worker spread of screwdriver skill (a third of the mean)", None, "s")
    assembly_time_min: float = _f(5.0, "chosen: a fast expert", None, "s")
    assembly_cv: float = _f(0.10, "chosen: product-to-product jitter of the assembly time", None)
    pace_cv: float = _f(0.25, "chosen: without a source, a worker's pace varies by about a quarter from one trial (condition) to the next (fatigue, attention, the day's form; practice is the separate learning curve); it was 0.12 until commit de22b16 doubled it together with a refit of the response model and the study, with no reason given. It sets the within-participant spread of every duration, hence the error term of the assembly-time and waiting ANOVAs: read those F values with it in mind", None)
    reach_dev_mean: float = _f(0.04, "chosen: via point a few cm off the straight line (curved reaches)", None, "m")
    reach_dev_sd: float = _f(0.015, "chosen: as the field above", None, "m")
    reach_lift: float = _f(0.05, "chosen: the hand arcs ~5 cm up over the bin's rim mid-reach", None, "m")
    grasp_time: float = _f(0.5, "chosen: grab a face plate from a bin in half a second", None, "s")
    place_time: float = _f(0.4, "chosen: put the face plate down", None, "s")
    assembly_motion: float = _f(0.015, "chosen: the hand moves ~1.5 cm while screwing", None, "m")
    attention_alpha: float = _f(8.0, "chosen: Beta(8, 2) attention, mean 0.8", None)
    attention_beta: float = _f(2.0, "chosen: as the field above", None)
    intrusion_rate_mean: float = _f(0.03, "chosen: about one reach toward the robot per trial of idle time", None, "1/s")
    intrusion_rate_sd: float = _f(0.015, "chosen: as the field above", None, "1/s")
    intrusion_reach: float = _f(0.7, "chosen: an intrusion covers 70 % of the way to the gripper", None)
    intrusion_max: float = _f(0.35, "chosen: an intrusion leaves the working spot by at most 35 cm", None, "m")
    reaction_time: float = _f(0.3, "chosen: visual reaction to the worried face of a fully attentive worker", None, "s")
    withdraw_dist: float = _f(0.25, "chosen: the hand pulls 25 cm away from the gripper, beyond L_S", None, "m")
    withdraw_speed: float = _f(0.8, "chosen: a quick but not startled withdrawal", None, "m/s")
    withdraw_hold: float = _f(0.8, "chosen: the worker waits before reaching back in", None, "s")
    p_competitive: float = _f(0.35, "chosen: Section VI-C's competitive wheel users", None)
    p_distracted: float = _f(0.30, "chosen: Section VI-C's distracted wheel users; the rest are careful", None)
    wheel_time: float = _f(1.0, "chosen: looking at the screen and turning Baxter's wrist wheel takes about a second of the worker's task time per change", None, "s")
    wheel_step: float = _f(0.1, "chosen: one click of Baxter's wrist wheel", None)
    wheel_check_period: float = _f(2.5, "chosen: a careful worker glances at the screen every few seconds", None, "s")
    wheel_tol: float = _f(0.1, "chosen: a progress gap the worker notices on the screen", None)
    wheel_v_min: float = _f(0.3, "chosen: nobody dials the robot to a crawl", None)
    wheel_high: float = _f(0.9, "chosen: a competitive worker sets v to 0.9 or 1.0 (Section VI-C)", None)
    wheel_start_mean: float = _f(0.7, "chosen: first setting of the non-competitive workers", None)
    wheel_start_sd: float = _f(0.1, "chosen: as the field above", None)
    distracted_check_period: float = _f(60.0, "chosen: a distracted worker looks at the wheel about once a trial", None, "s")
    trust_a_sd: float = _f(0.05, "chosen: spread of a around TrustParams.a", None)
    trust_bc_sd: float = _f(0.03, "chosen: spread of b and c around TrustParams.b, .c", None)
    trust_noise_mean: float = _f(0.05, "chosen: noise of a per-product trust report on [0, 1]", None)
    learning_rate_mean: float = _f(0.85, "chosen: from the literature, not fitted to the paper: learning rate (progress ratio: the time of unit 2n over that of unit n) of Wright's power law; about 0.85 is the usual value for manual assembly work (Yelle 1979, Decision Sciences 10(2); Dutton & Thomas 1984, Academy of Management Review 9(2), whose survey of progress ratios centres near 0.8)", None)
    learning_rate_sd: float = _f(0.04, "chosen: between-worker spread of the progress ratio, narrower than the spread across firms and tasks in Dutton & Thomas 1984 (mostly 0.7-0.9), since every worker here does the same task", None)

    def __post_init__(self) -> None:
        _finite(self)
        _positive(self, "peak_speed_mean", "peak_speed_min", "assembly_time_mean", "assembly_time_min",
                  "attention_alpha", "attention_beta", "reaction_time", "withdraw_dist", "withdraw_speed",
                  "wheel_step", "wheel_check_period", "intrusion_max")
        _nonneg(self, "peak_speed_sd", "speed_cv_mean", "speed_cv_sd", "assembly_time_sd", "assembly_cv",
                "reach_dev_mean", "reach_dev_sd", "grasp_time", "place_time", "assembly_motion",
                "intrusion_rate_mean", "intrusion_rate_sd", "withdraw_hold", "wheel_tol", "trust_a_sd",
                "trust_bc_sd", "trust_noise_mean")
        _unit_interval(self, "intrusion_reach", "p_competitive", "p_distracted", "wheel_v_min", "wheel_high",
                       "wheel_start_mean")
        _nonneg(self, "reach_lift", "wheel_start_sd")
        _positive(self, "distracted_check_period")
        _check(self.p_competitive + self.p_distracted <= 1.0, "HumanParams.p_competitive + p_distracted",
               "must be <= 1 (the rest are careful)", self.p_competitive + self.p_distracted)
        _check(self.speed_cv_mean < 0.5, "HumanParams.speed_cv_mean", "must be < 0.5", self.speed_cv_mean)
        _check(0.5 <= self.learning_rate_mean <= 1.0, "HumanParams.learning_rate_mean",
               "must lie in [0.5, 1] (1 = no practice effect)", self.learning_rate_mean)
        _nonneg(self, "learning_rate_sd")
        _check(self.wheel_step <= 1.0, "HumanParams.wheel_step", "must be <= 1 (v is normalised)", self.wheel_step)


@dataclass(frozen=True)
class CellParams:
    """Layout of the hybrid cell (Fig. 1b, Fig. 3), in Baxter's ``base`` frame (x ahead, y left, z up).

    The four points are where the gripper (``shared_ws``, ``robot_bin``) or the hand (``human_ws``,
    ``human_bin``) goes; the bins and the shared-workspace pad sit on the table below them. All
    four are reachable by the left arm with the gripper held at its neutral, downward orientation
    (checked by ``tests/test_cell.py``), with 5 cm to spare in every direction.
    """

    table_top_z: float = _f(-0.20, "chosen: a work bench at Baxter's waist, below the arm mounts", None, "m")
    floor_z: float = _f(-0.93, "chosen: the table top 0.73 m above the floor, a standard bench height", None, "m")
    table_center: tuple = _f((0.65, 0.25), "chosen: the bench spans Baxter's left-arm workspace", None, "m")
    table_size: tuple = _f((0.80, 1.40, 0.04), "chosen: 0.8 m deep, 1.4 m wide, 4 cm top", None, "m")
    shared_ws: tuple = _f((0.68, 0.32, -0.10), "chosen: in front of Baxter, 10 cm above the table, well inside the left arm's reach", None, "m")
    robot_bin: tuple = _f((0.45, 0.75, -0.10), "chosen: on Baxter's left, 0.49 m from the shared workspace, away from the worker", None, "m")
    human_bin: tuple = _f((0.72, -0.10, -0.15), "chosen: on the worker's side of the shared workspace, 0.33 m from human_ws", None, "m")
    human_ws: tuple = _f((0.78, 0.22, -0.15), "chosen: where the worker puts the face plate, 14 cm from the robot's place point", None, "m")
    worker_x: float = _f(1.30, "chosen: the worker stands across the table, facing Baxter", None, "m")
    bin_size: tuple = _f((0.26, 0.32, 0.06), "chosen: a tote that holds N_p parts of each kind", None, "m")
    bin_wall: float = _f(0.01, "chosen: 1 cm walls", None, "m")
    shared_ws_size: tuple = _f((0.30, 0.30), "chosen: a 30 cm square pad where the console is assembled", None, "m")
    face_plate_size: tuple = _f((0.22, 0.10, 0.015), "chosen: about a car center-console face plate (Fig. 9a)", None, "m")
    i_drive_size: tuple = _f((0.07, 0.07, 0.04), "chosen: about an iDrive knob module", None, "m")
    switch_row_size: tuple = _f((0.14, 0.04, 0.025), "chosen: about a row of console switches", None, "m")
    part_mass: float = _f(0.2, "chosen: light plastic parts, far below Baxter's 2.2 kg payload", None, "kg")
    grasp_offset: float = _f(0.02, "chosen: a held part's center sits 2 cm inside the finger tips (site left_gripper)", None, "m")
    hand_radius: float = _f(0.045, "chosen: a sphere the size of a hand around the tracked marker", None, "m")

    def __post_init__(self) -> None:
        _finite(self)
        _check(self.floor_z < self.table_top_z, "CellParams.floor_z", "must lie below the table top", self.floor_z)
        for n in ("shared_ws", "robot_bin", "human_bin", "human_ws"):
            v = getattr(self, n)
            _check(isinstance(v, tuple) and len(v) == 3, f"CellParams.{n}", "must be a 3-tuple (x, y, z)", v)
            _check(v[2] > self.table_top_z, f"CellParams.{n}", "must lie above the table top", v)
        for n, k in (("table_center", 2), ("table_size", 3), ("bin_size", 3), ("shared_ws_size", 2),
                     ("face_plate_size", 3), ("i_drive_size", 3), ("switch_row_size", 3)):
            v = getattr(self, n)
            _check(isinstance(v, tuple) and len(v) == k, f"CellParams.{n}", f"must be a {k}-tuple", v)
            if n != "table_center":
                _check(all(x > 0 for x in v), f"CellParams.{n}", "every extent must be > 0", v)
        _positive(self, "bin_wall", "part_mass", "hand_radius")
        _nonneg(self, "grasp_offset")
        _check(2 * self.bin_wall < min(self.bin_size[:2]), "CellParams.bin_wall",
               "must leave room inside the bin", self.bin_wall)
        _check(self.worker_x > self.table_center[0] + self.table_size[0] / 2, "CellParams.worker_x",
               "the worker must stand beyond the far edge of the table", self.worker_x)


MAX_PILOT = 200_000
"""The most pilot hand samples ``PathPlanParams.n_pilot`` may ask for (100 times the default)."""


@dataclass(frozen=True)
class PathPlanParams:
    """Geometry of the candidate paths (Section III-A, Fig. 4), in Baxter's ``base`` frame."""

    hover: float = _f(0.06, "chosen: paths start/end 6 cm above the pick/place points; the trial does the vertical move", None, "m")
    lift: float = _f(0.04, "chosen: the efficient path arcs 4 cm up mid-way to clear the parts", None, "m")
    max_detour: float = _f(0.30, "chosen: the safe via point lies at most 30 cm sideways of the straight line", None, "m")
    max_rise: float = _f(0.15, "chosen: and at most 15 cm above the path ends", None, "m")
    safe_length_ratio: float = _f(1.6, "chosen: a detour may cost up to 60 % more length", None)
    n_pilot: int = _f(2000, "chosen: hand samples of the pilot study behind the density of Fig. 4", None)
    pilot_seed: int = _f(2018, "chosen: fixed seed, so the path library is the same in every run", None)
    end_tol: float = _f(0.002, "chosen: the path end counts as reached within 2 mm of arc length", None, "m")

    def __post_init__(self) -> None:
        _finite(self)
        _positive(self, "hover", "max_detour", "end_tol")
        _nonneg(self, "lift", "max_rise")
        _check(self.safe_length_ratio >= 1.0, "PathPlanParams.safe_length_ratio", "must be >= 1", self.safe_length_ratio)
        _check(isinstance(self.n_pilot, int) and 10 <= self.n_pilot <= MAX_PILOT, "PathPlanParams.n_pilot",
               f"must be an integer in [10, MAX_PILOT = {MAX_PILOT}] (hand samples are simulated one by one)",
               self.n_pilot)


@dataclass(frozen=True)
class Params:
    """All parameter groups together; pass one object through the loop."""

    task: TaskParams = field(default_factory=TaskParams)
    control: ControlParams = field(default_factory=ControlParams)
    mpc: MPCParams = field(default_factory=MPCParams)
    trust: TrustParams = field(default_factory=TrustParams)
    rls: RLSParams = field(default_factory=RLSParams)
    emotion: EmotionParams = field(default_factory=EmotionParams)
    paths: PathSelectionParams = field(default_factory=PathSelectionParams)
    mocap: MocapParams = field(default_factory=MocapParams)
    cell: CellParams = field(default_factory=CellParams)
    human: HumanParams = field(default_factory=HumanParams)
    planning: PathPlanParams = field(default_factory=PathPlanParams)

    def __post_init__(self) -> None:
        kinds = {"task": TaskParams, "control": ControlParams, "mpc": MPCParams, "trust": TrustParams,
                 "rls": RLSParams, "emotion": EmotionParams, "paths": PathSelectionParams,
                 "mocap": MocapParams, "cell": CellParams, "human": HumanParams,
                 "planning": PathPlanParams}
        for name, kind in kinds.items():
            val = getattr(self, name)
            _check(isinstance(val, kind), f"Params.{name}", f"must be a {kind.__name__}", val)

    def rows(self) -> Iterator[dict]:
        """One row per parameter: group, name, symbol, value, unit, source (for the book's table)."""
        for group in dataclasses.fields(self):
            obj = getattr(self, group.name)
            for f in dataclasses.fields(obj):
                key, source = f"{type(obj).__name__}.{f.name}", f.metadata.get("source", "")
                if key in WORK_BOUNDS:
                    source = f"{source}; {_bound_text(key)}"
                yield {"group": group.name, "name": f.name, "symbol": f.metadata.get("symbol") or "",
                       "value": getattr(obj, f.name), "unit": f.metadata.get("unit", ""), "source": source}

    def table(self):
        """The parameter table as a pandas DataFrame."""
        import pandas as pd

        return pd.DataFrame(list(self.rows()))

    def by_symbol(self) -> dict:
        """Flat ``{symbol or group.name: value}`` mapping, for reading values by their paper symbol."""
        out = {}
        for row in self.rows():
            key = row["symbol"] or f"{row['group']}.{row['name']}"
            if key in out:
                key = f"{row['group']}.{row['name']}"
            out[key] = row["value"]
        return out

    # -- JSON: the record of a trial (``params.json`` of ``python -m hrc trial``)
    def to_dict(self) -> dict:
        """Every parameter as ``{group: {field: value}}`` with JSON types (tuples become lists).

        The inverse of :meth:`from_dict`: ``Params.from_dict(p.to_dict()) == p``, and through
        JSON as well (:meth:`to_json`, :meth:`from_json`; floats keep every bit).
        """
        return {g.name: {f.name: _to_json_value(getattr(getattr(self, g.name), f.name))
                         for f in dataclasses.fields(getattr(self, g.name))}
                for g in dataclasses.fields(self)}

    def to_json(self) -> str:
        """:meth:`to_dict` as indented JSON text (groups and fields in declaration order)."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, data: Any, source: str = "params") -> Params:
        """Parameters from ``{group: {field: value}}`` (as :meth:`to_dict` writes), validated.

        Refused with a ``ValueError`` that names ``source`` and the field: a group or field that
        does not exist, a value of the wrong JSON type (an ``int`` field takes an integer, a
        ``float`` field a number (an integer is converted), a ``str`` field a string, a ``tuple``
        field a list; no bool for a number), and then every rule of the groups' ``__post_init__``.
        A group or field left out keeps its default.
        """
        if not isinstance(data, dict):
            raise ValueError(f"{source}: must be a JSON object {{group: {{field: value}}}}, "
                             f"got {type(data).__name__}")
        groups = {g.name: g.default_factory for g in dataclasses.fields(cls)}
        unknown = sorted(set(data) - set(groups))
        if unknown:
            raise ValueError(f"{source}: unknown parameter group(s) {_short(unknown)}; the groups are {sorted(groups)}")
        built = {}
        for name, values in data.items():
            kind = groups[name]
            if not isinstance(values, dict):
                raise ValueError(f"{source}: {name} must be a JSON object {{field: value}}, "
                                 f"got {type(values).__name__}")
            fields = {f.name: f for f in dataclasses.fields(kind)}
            unknown = sorted(set(values) - set(fields))
            if unknown:
                raise ValueError(f"{source}: unknown field(s) {_short([f'{name}.{u}' for u in unknown])}; "
                                 f"{name} has {sorted(fields)}")
            kw = {key: _from_json_value(val, fields[key].type, f"{source}: {name}.{key}")
                  for key, val in values.items()}
            try:
                built[name] = kind(**kw)
            except ValueError as err:
                raise ValueError(f"{source}: {err}") from None
        return cls(**built)

    @classmethod
    def from_json(cls, text: str, source: str = "params") -> Params:
        """:meth:`from_dict` of JSON text (``source`` names it in errors, e.g. the file's path)."""
        from ._checks import json_document

        if not isinstance(text, (str, bytes, bytearray)):
            raise ValueError(f"{source}: JSON text must be a str, got {type(text).__name__}")
        return cls.from_dict(json_document(text, source), source)   # size, depth, digits, finite: at the door


def _to_json_value(v: Any) -> Any:
    return [_to_json_value(x) for x in v] if isinstance(v, tuple) else v


_JSON_TYPES = {"bool": "true or false", "int": "an integer", "float": "a number", "str": "a string", "tuple": "a list",
               "tuple | None": "a list or null", "float | None": "a number or null"}


def _from_json_value(v: Any, annotation: str, where: str) -> Any:
    """A JSON value checked against a field's annotation, lists turned (recursively) into tuples."""
    def bad():
        return ValueError(f"{where} = {_short(v)} is invalid: must be {_JSON_TYPES[annotation]}")

    if annotation not in _JSON_TYPES:  # pragma: no cover - a new kind of field needs a rule here
        raise TypeError(f"{where}: no JSON rule for a field of type {annotation!r}")
    if annotation == "float | None":
        if v is None:
            return None
        if not _is_number(v):
            raise bad()
        annotation = "float"
    if annotation == "bool":
        if not isinstance(v, bool):
            raise bad()
        return v
    if annotation == "int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise bad()
        return v
    if annotation == "float":
        if not _is_number(v) or (isinstance(v, int) and abs(v) > MAX_MAGNITUDE):   # 10**400 cannot be a float
            raise bad() if not _is_number(v) else ValueError(
                f"{where} = {_short(v)} is invalid: must be at most {MAX_MAGNITUDE:g} in magnitude (MAX_MAGNITUDE)")
        return float(v)
    if annotation == "str":
        if not isinstance(v, str):
            raise bad()
        return v
    if v is None and annotation == "tuple | None":
        return None
    if not isinstance(v, (list, tuple)):
        raise bad()

    def tup(x):
        return tuple(tup(y) for y in x) if isinstance(x, (list, tuple)) else x
    return tup(v)


DEFAULT = Params()
