"""The boundary, covered (issue 19): every public callable of every ``hrc.<module>`` and every option
of the CLI has at least one bad-input case in :data:`CASES`, and each case raises a clear error that
names the argument.

The callables are found, not listed: for each module under ``hrc`` (``pkgutil.walk_packages``, so the
plotting modules ``hrc.figures.<module>`` too), the functions and
classes defined in it whose names do not start with ``_``, and the public methods of those classes
that take an argument besides ``self``/``cls``; a new module or function is picked up, and
:func:`test_every_public_callable_has_a_bad_input_case` fails naming it until a case is added.
The CLI's options come from ``hrc.__main__.parser()``, one subcommand at a time.

A case is one line: ``case(target, label, fn, pattern)`` (``exc`` ValueError by default). ``target``
is ``"module.name"``, ``"module.Class.method"`` or ``"cli <command> <option>"``. A case that fails
because a check is missing in a module another engineer owns is marked ``pending="<file>"``: a strict
xfail, so the mark has to go when the check lands (``/tmp/h/h4_requests.md`` says what to add).
"""
from __future__ import annotations

import argparse
import functools
import importlib
import inspect
import math
import pkgutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_bad_input import CLIFailed, run_cli, tidy

import hrc
from hrc import __main__ as cli
from hrc.params import DEFAULT

NAN, INF = math.nan, math.inf
POIS = [[0.6, 0.3, 0.0], [0.55, 0.5, 0.05], [0.45, 0.7, 0.0]]
F32 = np.float32

# --------------------------------------------------------------------------- what must be covered
EXEMPT = {
    "human.HandModel": "a typing.Protocol: the interface a hand must have, never called",
    "human.WheelHand": "a typing.Protocol: the interface of a hand that turns the wheel, never called",
    "book.booktools.SolutionStructureError": "an exception class: its argument is the message",
    "nmpc.fallback.ForcedFailure": "an exception class: its argument is the message",
    "study.design.Stopped": "an exception class: its argument is the message",
    "book.exercises.core.NotAFunction": "an exception class raised by the checkers: its argument is the message",
    "study.resume.ManifestMismatch": "an exception class raised by TrialStore: its arguments are the message's parts",
    "book.exercises.core.WrongAnswer": "an exception class raised by the checkers: its arguments are the message's parts",
    "trial.speed.SpeedInputs": "a NamedTuple of one tick's values, built by TrialLoop.decide; the speed source's decide checks it",
    "book.lab.main": "the `hrc-lab` command line: its options are argparse's (checked there), argv is a list of strings",
}
"""Public callables that need no bad-input case, each with its reason (keep this short)."""


def _takes_arguments(fn) -> bool:
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return True
    return any(p not in ("self", "cls") for p in sig.parameters)


def _is_routine_or_class(obj) -> bool:
    """A function (also behind functools.cache / wraps) or a class; not a callable instance such as
    a fitted ``trust.Fourier``."""
    return inspect.isclass(obj) or inspect.isfunction(inspect.unwrap(obj))


def _defined_in(obj, module) -> bool:
    return getattr(inspect.unwrap(obj), "__module__", None) == module.__name__


def public_callables() -> list[str]:
    """``module.name`` and ``module.Class.method`` of every public callable that takes arguments."""
    found = []
    mods = [m.name for m in pkgutil.walk_packages(hrc.__path__, "hrc.")
            if not any(part.startswith("_") for part in m.name.split(".")[1:])]
    for modname in sorted(mods):
        mod = importlib.import_module(modname)
        short = modname[len("hrc."):]
        for name, obj in vars(mod).items():
            if name.startswith("_") or not _is_routine_or_class(obj) or not _defined_in(obj, mod):
                continue
            if inspect.isclass(obj):
                if _takes_arguments(obj):
                    found.append(f"{short}.{name}")
                if f"{short}.{name}" in EXEMPT:      # a Protocol's or an exception's methods are exempt with it
                    continue
                for mname, member in vars(obj).items():
                    f = member.__func__ if isinstance(member, (staticmethod, classmethod)) else member
                    if not mname.startswith("_") and inspect.isfunction(f) and _takes_arguments(f):
                        found.append(f"{short}.{name}.{mname}")
            elif _takes_arguments(inspect.unwrap(obj)):
                found.append(f"{short}.{name}")
    return found


def cli_options() -> list[str]:
    """``cli <command> <option>`` for every option of every subcommand (not --help)."""
    found = []
    sub = next(a for a in cli.parser()._actions if isinstance(a, argparse._SubParsersAction))
    for command, p in sub.choices.items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction) or not action.option_strings:
                continue
            found.append(f"cli {command} {max(action.option_strings, key=len)}")
    return found


# --------------------------------------------------------------------------- fixtures (built once, on use)
@functools.cache
def person():
    from hrc import human

    return human.population(1, seed=0)[0]


@functools.cache
def path():
    from hrc import paths

    return paths.CubicPath(POIS)


@functools.cache
def density():
    from hrc import paths

    rng = np.random.default_rng(0)
    return paths.HandDensity(np.array([0.7, 0.2, -0.1]) + 0.05 * rng.normal(size=(200, 3)))


@functools.cache
def short_log():
    from hrc.trial import loop as trial

    return trial.run_trial(person(), "C4", 0, max_time=0.3).log


def rng():
    return np.random.default_rng(0)


def scratch(name: str) -> str:
    """A path beside the test's ``out`` folder (inside its tmp_path): where a case that would write
    something, were its check missing, writes it."""
    from test_bad_input import CURRENT_OUT

    return str(CURRENT_OUT["out"].parent / name)


def table(n=4):
    return tidy(n)


def Y(n=5, k=4):
    return np.random.default_rng(1).normal(size=(n, k))


def nb():
    import nbformat

    return nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# t")])


def M(name):
    return importlib.import_module(f"hrc.{name}")


# --------------------------------------------------------------------------- the table
CASES: list = []


def case(target, label, fn, pattern, exc=ValueError, pending=None):
    """One bad input: calling ``fn`` must raise ``exc`` with a message matching ``pattern``."""
    CASES.append((target, f"{target}: {label}", fn, exc, pattern, pending))


def cli_case(command, option, argv, pattern, pending=None):
    case(f"cli {command} {option}", " ".join(map(str, argv)), lambda: run_cli(argv), pattern, CLIFailed, pending)


# ---- hrc.params
P = M("params")
case("params.TaskParams", "h = 0", lambda: P.TaskParams(h=0), r"TaskParams\.h")
case("params.ControlParams", "rho1 a string", lambda: P.ControlParams(rho1="0.5"), r"ControlParams\.rho1")
case("params.MPCParams", "Q = NaN", lambda: P.MPCParams(Q=NAN), r"MPCParams\.Q")
case("params.MPCParams", "solver not installed", lambda: P.MPCParams(solver="ECOS"), r"MPCParams\.solver = 'ECOS'")
case("params.check_solver", "unknown", lambda: P.check_solver("no-such-solver"), r"must be one of CLARABEL")
case("params.Solver", "tol = 0", lambda: P.Solver("osqp", "ADMM", 0.0, "chosen: x"), r"Solver\.tol")
SV = M("nmpc.solvers")
case("nmpc.solvers.check", "ECOS", lambda: SV.check("ECOS"), r"solver = 'ECOS' is invalid: must be one of")
case("nmpc.solvers.check_backend", "gpu", lambda: SV.check_backend("gpu"), r"backend = 'gpu'")
case("nmpc.solvers.tolerance", "a dict", lambda: SV.tolerance({}), r"mpc = ")
case("nmpc.solvers.options", "tol = 1", lambda: SV.options("OSQP", 1.0), r"tol = 1.0")
case("nmpc.solvers.cvxpy_options", "unknown", lambda: SV.cvxpy_options("FOO", 1e-9), r"solver = 'FOO'")
case("nmpc.solvers.direct_qp", "CLARABEL", lambda: SV.direct_qp("CLARABEL", 1e-9), r"CLARABEL is hrc\.nmpc\.direct's own")
case("params.TrustParams", "a + b + c > 1", lambda: P.TrustParams(a=0.9, b=0.1, c=0.1), r"TrustParams\.a \+ b \+ c")
case("params.TrustParams", "T0 = 1.5", lambda: P.TrustParams(T0=1.5), r"TrustParams\.T0")
case("params.TrustParams", "w1 a bool", lambda: P.TrustParams(w1=True), r"TrustParams\.w1")
case("params.RLSParams", "forgetting = 0", lambda: P.RLSParams(forgetting=0.0), r"RLSParams\.forgetting")
case("params.RLSParams", "velocity unknown", lambda: P.RLSParams(velocity="psychic"), r"RLSParams\.velocity")
case("params.EmotionParams", "L_E = inf", lambda: P.EmotionParams(L_E=INF), r"EmotionParams\.L_E")
case("params.PathSelectionParams", "T_safe = 2", lambda: P.PathSelectionParams(T_safe=2.0), r"PathSelectionParams\.T_safe")
case("params.PathSelectionParams", "avg_window = 0", lambda: P.PathSelectionParams(avg_window=0),
     r"PathSelectionParams\.avg_window")
case("params.MocapParams", "rate = 0", lambda: P.MocapParams(rate=0.0), r"MocapParams\.rate")
case("params.HumanParams", "p_competitive = 1.5", lambda: P.HumanParams(p_competitive=1.5), r"HumanParams\.p_competitive")
case("params.HumanParams", "peak_speed_sd < 0", lambda: P.HumanParams(peak_speed_sd=-0.1), r"HumanParams\.peak_speed_sd")
case("params.CellParams", "table_size of two", lambda: P.CellParams(table_size=(0.8, 1.4)), r"CellParams\.table_size")
case("params.CellParams", "part_mass = 0", lambda: P.CellParams(part_mass=0.0), r"CellParams\.part_mass")
case("params.PathPlanParams", "n_pilot = 0", lambda: P.PathPlanParams(n_pilot=0), r"PathPlanParams\.n_pilot")
case("params.PathPlanParams", "n_pilot unbounded", lambda: P.PathPlanParams(n_pilot=10 ** 12), r"PathPlanParams\.n_pilot")
case("params.Params", "mpc a dict", lambda: P.Params(mpc={"N": 3}), r"Params\.mpc")
case("params.Params.from_dict", "not a dict", lambda: P.Params.from_dict([1, 2]), r"params: must be a JSON object")
case("params.Params.from_dict", "unknown group", lambda: P.Params.from_dict({"warp": {}}), r"warp")
case("params.Params.from_dict", "unknown field", lambda: P.Params.from_dict({"mpc": {"NN": 3}}), r"NN")
case("params.Params.from_json", "not JSON", lambda: P.Params.from_json("{oops"), r"JSON|json|text")
case("params.Params.from_json", "a number", lambda: P.Params.from_json(3), r"text")

# ---- hrc.conditions
C = M("conditions")
case("conditions.Condition", "speed unknown",
     lambda: C.Condition("C5", "x", "telepathy", False, (), False), r"Condition\.speed")
case("conditions.Condition", "name not a string", lambda: C.Condition(5, "x", "wheel", False, (), False), r"Condition\.name")
case("conditions.Condition", "trust_paths a string",
     lambda: C.Condition("C5", "x", "wheel", "yes", (), False), r"Condition\.trust_paths")
case("conditions.Condition", "screen unknown quantity",
     lambda: C.Condition("C5", "x", "wheel", False, ("mood",), False), r"Condition\.screen")
case("conditions.get", "C9", lambda: C.get("C9"), r"condition")
case("conditions.get", "an int", lambda: C.get(3), r"condition")
case("conditions.index", "None", lambda: C.index(None), r"condition")
case("conditions.where", "not callable", lambda: C.where("uses_trust"), r"rule")
case("conditions.register", "a name", lambda: C.register("C5"), r"condition = 'C5' is invalid")
case("conditions.register", "a taken name", lambda: C.register(C.Condition("C1", "x", "wheel", False, (), False)),
     r"'C1' is already registered")
case("conditions.seed_key", "unknown", lambda: C.seed_key("no-such-condition"), r"condition = 'no-such-condition'")

# ---- hrc.progress
PR = M("progress")
case("progress.robot_progress", "length = 0", lambda: PR.robot_progress(0.1, 0.0, 0, 2), r"length")
case("progress.robot_progress", "s beyond length", lambda: PR.robot_progress(2.0, 1.0, 0, 2), r"\bs\b")
case("progress.robot_progress_step", "Ts a bool", lambda: PR.robot_progress_step(0.1, 0.5, True, 1.0, 2, 0.4), r"Ts")
case("progress.robot_progress_step", "v NaN", lambda: PR.robot_progress_step(0.1, NAN, 0.1, 1.0, 2, 0.4), r"\bv\b")
case("progress.line_fraction", "p_h of two", lambda: PR.line_fraction([0, 0], [0, 0, 0], [1, 0, 0]), r"p_h")
case("progress.line_fraction", "a zero-length line", lambda: PR.line_fraction([0, 0, 0], [1, 0, 0], [1, 0, 0]),
     r"p_start|p_end|line")
case("progress.human_progress", "h = 0", lambda: PR.human_progress([0, 0, 0], [0, 0, 0], [1, 0, 0], 0, 0), r"\bh\b")
case("progress.human_progress", "c_h a float", lambda: PR.human_progress([0, 0, 0], [0, 0, 0], [1, 0, 0], 0.5, 1),
     r"c_h")
case("progress.human_progress_forecast", "P not N x 3",
     lambda: PR.human_progress_forecast(np.zeros((3, 2)), [0, 0, 0], [1, 0, 0], 0, 2), r"\bP\b")
case("progress.human_progress_forecast", "P empty",
     lambda: PR.human_progress_forecast(np.zeros((0, 3)), [0, 0, 0], [1, 0, 0], 0, 2), r"\bP\b")
case("progress.fig6_profile", "n unbounded", lambda: PR.fig6_profile(n=10 ** 10), r"\bn\b")
case("progress.fig6_profile", "r = 0", lambda: PR.fig6_profile(r=0), r"\br\b")
case("progress.fig6_profile", "length_bwd < 0", lambda: PR.fig6_profile(length_bwd=-1.0), r"length_bwd")

# ---- hrc.emotion
E = M("emotion")
case("emotion.safety_index", "x of two", lambda: E.safety_index([0, 0], [1, 0, 0]), r"\bx\b")
case("emotion.safety_index", "p_h a string", lambda: E.safety_index([0, 0, 0], "hand"), r"p_h")
case("emotion.efficiency_index", "S_R NaN", lambda: E.efficiency_index(NAN, 0.1), r"S_R")
case("emotion.efficiency_index", "S_H a bool", lambda: E.efficiency_index(0.1, True), r"S_H")
case("emotion.is_safe", "L_S a string", lambda: E.is_safe(0.2, "0.15"), r"L_S")
case("emotion.robot_stops", "L_S = 0", lambda: E.robot_stops(0.2, 0.0), r"L_S")
case("emotion.expression", "I_E a string", lambda: E.expression(0.2, "0.1", 0.15), r"I_E")
case("emotion.expression", "L_E a bool", lambda: E.expression(0.2, 0.1, 0.15, True), r"L_E")
case("emotion.expressions", "I_S and I_E lengths differ", lambda: E.expressions([0.2, 0.3], [0.1], 0.15), r"I_S|I_E")
case("emotion.EmotionState", "L_S < 0", lambda: E.EmotionState(L_S=-0.1), r"L_S")
case("emotion.EmotionState", "face unknown", lambda: E.EmotionState(L_S=0.15, face="sleepy"), r"face")
case("emotion.EmotionState.from_params", "a dict", lambda: E.EmotionState.from_params({"emotion": {}}), r"params")
case("emotion.EmotionState.update", "S_R a string",
     lambda: E.EmotionState(L_S=0.15).update([0, 0, 0], [1, 0, 0], "0.1", 0.1), r"S_R")

# ---- hrc.path_selection
PS = M("path_selection")
case("path_selection.path_kind", "T_avg inf", lambda: PS.path_kind(INF), r"T_avg")
case("path_selection.path_kind", "T_avg a string", lambda: PS.path_kind("0.7"), r"T_avg")
case("path_selection.path_kind", "params a dict", lambda: PS.path_kind(0.7, {}), r"params")
case("path_selection.choose_path_fwd", "T_avg NaN", lambda: PS.choose_path_fwd(NAN), r"T_avg")
case("path_selection.choose_path_bwd", "T_avg a bool", lambda: PS.choose_path_bwd(True), r"T_avg")
case("path_selection.table_frame", "params None", lambda: PS.table_frame(None), r"params")

# ---- hrc.paths
PA = M("paths")
case("paths.CubicPath", "pois a string", lambda: PA.CubicPath("abc"), r"pois")
case("paths.CubicPath", "pois empty", lambda: PA.CubicPath([]), r"pois")
case("paths.CubicPath", "knot_spacing a numpy bool", lambda: PA.CubicPath(POIS, knot_spacing=np.bool_(True)), r"knot_spacing")
case("paths.CubicPath.position", "s a string", lambda: path().position("0.1"), r"\bs\b")
case("paths.CubicPath.derivative", "s inf", lambda: path().derivative(INF), r"\bs\b")
case("paths.CubicPath.tangent", "s a bool", lambda: path().tangent(True), r"\bs\b")
case("paths.CubicPath.curvature_vector", "s None", lambda: path().curvature_vector(None), r"\bs\b")
case("paths.CubicPath.project", "x with NaN", lambda: path().project([NAN, 0, 0]), r"\bx\b")
case("paths.CubicPath.project", "s_min > s_max", lambda: path().project(POIS[0], s_min=0.3, s_max=0.1), r"s_min|s_max")
case("paths.CubicPath.sample", "n = 1", lambda: path().sample(1), r"\bn\b")
case("paths.CubicPath.sample", "n unbounded", lambda: path().sample(10 ** 10), r"\bn\b")
case("paths.HandDensity", "samples 2-D points", lambda: PA.HandDensity(np.zeros((20, 2))), r"samples")
case("paths.HandDensity", "samples empty", lambda: PA.HandDensity(np.zeros((0, 3))), r"samples")
case("paths.HandDensity", "dims a string", lambda: PA.HandDensity(np.zeros((20, 3)), dims="xy"), r"dims")
case("paths.HandDensity.score", "path a list", lambda: density().score([1, 2, 3]), r"path")
case("paths.HandDensity.mean_density", "n = 0", lambda: density().mean_density(path(), n=0), r"\bn\b")
case("paths.HandDensity.mass_within", "radius NaN", lambda: density().mass_within(path(), NAN), r"radius")
case("paths.HandDensity.level_for_mass", "mass = 1.5", lambda: density().level_for_mass(1.5), r"mass")
case("paths.pilot_density", "params a dict", lambda: PA.pilot_density({}), r"params")
case("paths.endpoints", "params a dict", lambda: PA.endpoints({}), r"params")
case("paths.efficient_pois", "params None", lambda: PA.efficient_pois(None), r"params")
case("paths.safe_pois", "density a list", lambda: PA.safe_pois(DEFAULT, [1, 2]), r"density")
case("paths.library", "density a string", lambda: PA.library(DEFAULT, "dense"), r"density")

# ---- hrc.human
H = M("human")
case("human.Participant", "index a float", lambda: H.Participant(**{**vars(person()), "index": 1.0}), r"Participant\.index")
case("human.Participant", "b NaN", lambda: H.Participant(**{**vars(person()), "b": NAN}), r"Participant\.b")
case("human.Participant", "a + b + c > 1",
     lambda: H.Participant(**{**vars(person()), "a": 0.9, "b": 0.2, "c": 0.2}), r"Participant\.a \+ b \+ c")
case("human.sample_participant", "index a float", lambda: H.sample_participant(rng(), 1.5), r"index")
case("human.sample_participant", "params a dict", lambda: H.sample_participant(rng(), 0, {}), r"params")
case("human.population", "n a numpy float", lambda: H.population(np.float64(3.0), 0), r"\bn\b")
case("human.population_member", "index a string", lambda: H.population_member("0", 5, 0), r"index")
case("human.population_member", "n = 0", lambda: H.population_member(0, 0, 0), r"\bn\b")
case("human.experts", "params a dict", lambda: H.experts({}), r"params")
case("human.mean_participant", "params a list", lambda: H.mean_participant([1]), r"params")
case("human.HumanContext", "t NaN", lambda: H.HumanContext(NAN, 0), r"HumanContext\.t|\bt\b")
case("human.HumanContext", "parts_delivered < 0", lambda: H.HumanContext(0.0, -1), r"parts_delivered")
case("human.HumanContext", "emotion unknown", lambda: H.HumanContext(0.0, 0, emotion="sleepy"), r"emotion")
case("human.min_jerk", "tau a string", lambda: H.min_jerk("0.5"), r"tau")
case("human.min_jerk", "tau NaN", lambda: H.min_jerk(NAN), r"tau")
case("human.Human", "rng an int", lambda: H.Human(person(), DEFAULT, 0), r"rng")
case("human.Human", "products_before < 0", lambda: H.Human(person(), DEFAULT, rng(), products_before=-1), r"products_before")
case("human.Human.step", "dt = 0", lambda: H.Human(person(), DEFAULT, rng()).step(0.0, H.HumanContext(0.0, 0)), r"\bdt\b")
case("human.Human.step", "ctx a dict", lambda: H.Human(person(), DEFAULT, rng()).step(0.01, {"t": 0}), r"ctx")
case("human.pilot_hand_samples", "n unbounded", lambda: H.pilot_hand_samples(rng(), 10 ** 12), r"\bn\b")
case("human.pilot_hand_samples", "rng a seed", lambda: H.pilot_hand_samples(3, 10), r"rng")
case("human.reach_accel_peak", "params a dict", lambda: H.reach_accel_peak({}), r"params")
case("human.reach_accel_peak", "z a string", lambda: H.reach_accel_peak(DEFAULT, "high"), r"\bz\b")
case("human.Mocap", "rng None", lambda: H.Mocap(DEFAULT.mocap, None), r"rng")
case("human.Mocap", "params a dict", lambda: H.Mocap({"rate": 100}, rng()), r"params")
case("human.Mocap.measure", "p of two", lambda: H.Mocap(DEFAULT.mocap, rng()).measure([0.1, 0.2]), r"\bp\b")
case("human.SpeedWheel", "participant a dict", lambda: H.SpeedWheel({}, rng()), r"participant")
case("human.SpeedWheel.update", "v NaN", lambda: H.SpeedWheel(person(), rng()).update(0.0, 0.1, 0.1, NAN), r"\bv\b")
case("human.SpeedWheel.update", "t a string", lambda: H.SpeedWheel(person(), rng()).update("0", 0.1, 0.1, 0.5), r"\bt\b")

# ---- hrc.kinematics
K = M("kinematics")
Q0 = np.zeros(7)
case("kinematics.fk", "q of six", lambda: K.fk(np.zeros(6)), r"\bq\b")
case("kinematics.pose_vector", "q NaN", lambda: K.pose_vector([NAN] * 7), r"\bq\b")
case("kinematics.jacobian", "q a string", lambda: K.jacobian("0000000"), r"\bq\b")
case("kinematics.pinv_qdot", "J with NaN", lambda: K.pinv_qdot(np.full((6, 7), NAN), np.zeros(6)), r"\bJ\b")
case("kinematics.pinv_qdot", "qdot0 of three", lambda: K.pinv_qdot(np.eye(6, 7), np.zeros(6), np.zeros(3)), r"qdot0")
case("kinematics.pose_direction", "path a dict", lambda: K.pose_direction({}, 0.1), r"path")
case("kinematics.pose_direction", "s NaN", lambda: K.pose_direction(path(), NAN), r"\bs\b")
case("kinematics.path_qdot", "v_phys = 0", lambda: K.path_qdot(np.eye(6, 7), path(), 0.1, 0.5, 0.0), r"v_phys")
case("kinematics.lookahead_s", "Ts = 0", lambda: K.lookahead_s(path(), 0.0, 0.5, 0.3, 0.0), r"Ts")
case("kinematics.drift_direction", "p_a of two",
     lambda: K.drift_direction([0, 0], path(), 0.0, 0.5, 0.3, 0.01), r"p_a")
case("kinematics.compensated_velocity", "rho1 a bool",
     lambda: K.compensated_velocity(0.0, 0.5, 0.5, True, 0.5, 0.3), r"rho1")
case("kinematics.compensated_velocity", "tau of three", lambda: K.compensated_velocity(np.zeros(6), np.zeros(3), 0.5, 0.5, 0.5, 0.3),
     r"tau")
case("kinematics.damped_pinv", "damping < 0", lambda: K.damped_pinv(np.eye(6, 7), -0.1), r"damping")
case("kinematics.damped_pinv", "J with inf", lambda: K.damped_pinv(np.full((6, 7), INF), 0.05), r"\bJ\b")
case("kinematics.dls_qdot", "damping a string", lambda: K.dls_qdot(np.eye(6, 7), np.zeros(6), "0.05"), r"damping")
case("kinematics.compensated_qdot", "J a list of strings",
     lambda: K.compensated_qdot([["a"] * 7] * 6, 0.0, 0.5, 0.5, 0.5, 0.5, 0.05, 0.3), r"\bJ\b")
case("kinematics.pose_error", "R_d not a rotation",
     lambda: K.pose_error(np.zeros(3), np.zeros((3, 3)) + NAN, np.zeros(3), np.eye(3)), r"R_d")
case("kinematics.pose_error", "p_a of four",
     lambda: K.pose_error(np.zeros(3), np.eye(3), np.zeros(4), np.eye(3)), r"p_a")
case("kinematics.clik_qdot", "params a dict", lambda: K.clik_qdot(Q0, path(), 0.0, 0.5, np.eye(3), {}), r"params")
case("kinematics.clik_qdot", "R_d 2 x 2", lambda: K.clik_qdot(Q0, path(), 0.0, 0.5, np.eye(2)), r"R_d")
case("kinematics.solve_ik", "max_step = 0", lambda: K.solve_ik([0.6, 0.3, 0.0], max_step=0.0), r"max_step")
case("kinematics.solve_ik", "iters unbounded", lambda: K.solve_ik([0.6, 0.3, 0.0], iters=10 ** 12), r"iters")
case("kinematics.PlacoClik", "params a dict", lambda: K.PlacoClik({}), r"params")
case("kinematics.PlacoClik.qdot", "xdot of five", lambda: K.PlacoClik(DEFAULT).qdot(Q0, np.zeros(5)), r"xdot")
case("kinematics.ClikState", "s NaN", lambda: K.ClikState(s=NAN), r"ClikState\.s|\bs\b")
case("kinematics.ClikState", "done a string", lambda: K.ClikState(done="no"), r"done")
case("kinematics.Clik", "backend unknown", lambda: K.Clik(DEFAULT, backend="matlab"), r"backend")
case("kinematics.Clik.start", "path a list", lambda: K.Clik(DEFAULT).start([1, 2], Q0), r"path")
case("kinematics.Clik.xdot", "before start / p_a of two", lambda: K.Clik(DEFAULT).xdot([0, 0], np.eye(3), 0.5), r"p_a|start")
case("kinematics.Clik.tick", "v NaN", lambda: _started_clik().tick(Q0, NAN), r"\bv\b")
case("kinematics.MoveLog", "done a string",
     lambda: K.MoveLog(*([np.zeros(1)] * 8), done="no"), r"MoveLog\.done|done")
case("kinematics.move_robot", "v_fn not callable", lambda: K.move_robot(K.KinematicCell(), path(), 0.5), r"v_fn")
case("kinematics.move_robot", "max_time = 0",
     lambda: K.move_robot(K.KinematicCell(), path(), lambda t, s: 0.5, max_time=0.0), r"max_time")
case("kinematics.KinematicCell", "q of three", lambda: K.KinematicCell(q=np.zeros(3)), r"\bq\b")
case("kinematics.KinematicCell.step", "qdot_cmd NaN", lambda: K.KinematicCell().step([NAN] * 7, 0.01), r"qdot_cmd")


def _started_clik():
    c = K.Clik(DEFAULT)
    c.start(path(), K.solve_ik(POIS[0])[0])
    return c


# ---- hrc.rls
R = M("rls")
case("rls.regressor", "positions 1-D", lambda: R.regressor(np.zeros(5), 2, 1, 0.01), r"positions")
case("rls.regressor", "i = 0", lambda: R.regressor(np.zeros((5, 3)), 0, 1, 0.01), r"\bi\b")
case("rls.regressor", "Ts a string", lambda: R.regressor(np.zeros((5, 3)), 2, 1, "0.01"), r"Ts")
case("rls.constant_velocity_forecast", "p of two", lambda: R.constant_velocity_forecast(np.zeros(2), np.zeros(3), 3, 0.1), r"\bp\b")
case("rls.constant_velocity_forecast", "N unbounded",
     lambda: R.constant_velocity_forecast(np.zeros(3), np.zeros(3), 10 ** 9, 0.1), r"\bN\b")
case("rls.HandVelocityKF", "Ts = 0", lambda: R.HandVelocityKF(0.0, 10.0, 0.002), r"Ts")
case("rls.HandVelocityKF", "noise < 0", lambda: R.HandVelocityKF(0.01, 10.0, noise=-1.0), r"noise")
case("rls.HandVelocityKF", "accel_sd a string", lambda: R.HandVelocityKF(0.01, "10", 0.002), r"accel_sd")
case("rls.HandVelocityKF.step", "z of two", lambda: R.HandVelocityKF(0.01, 10.0, 0.002).step(np.zeros(2)), r"\bz\b")
case("rls.velocity_kf", "params a dict", lambda: R.velocity_kf({}, 0.01), r"params")
case("rls.HandRLS", "Ts NaN", lambda: R.HandRLS(DEFAULT, NAN), r"Ts")
case("rls.HandRLS", "params a dict", lambda: R.HandRLS({}), r"params")
case("rls.HandRLS.update", "p with inf", lambda: R.HandRLS(DEFAULT).update([INF, 0, 0]), r"\bp\b")
case("rls.HandRLS.forecast", "N = 0", lambda: R.HandRLS(DEFAULT).forecast(0), r"\bN\b")
case("rls.HandRLS.forecast", "every a float", lambda: R.HandRLS(DEFAULT).forecast(5, every=1.5), r"every")
case("rls.evaluate_forecast", "true_positions 1-D",
     lambda: R.evaluate_forecast(np.zeros(10), np.zeros((10, 3))), r"true_positions")
case("rls.evaluate_forecast", "frames of another length",
     lambda: R.evaluate_forecast(np.zeros((10, 3)), np.zeros((9, 3))), r"frames")
case("rls.hand_run", "participant a string", lambda: R.hand_run("anna"), r"participant")
case("rls.hand_run", "seed a bool", lambda: R.hand_run(person(), seed=True), r"seed")
case("rls.s_h_forecast_errors", "run a list", lambda: R.s_h_forecast_errors([1, 2]), r"\brun\b")
case("rls.forecast_rmse", "participants empty", lambda: R.forecast_rmse([]), r"participants")
case("rls.forecast_rmse", "seed = -1", lambda: R.forecast_rmse([person()], seed=-1), r"seed")

# ---- hrc.trust
T = M("trust")
case("trust.Fourier", "cos a string", lambda: T.Fourier(0.5, "ab", (0.0, 0.0)), r"Fourier\.cos|cos")
case("trust.Fourier", "a0 a bool", lambda: T.Fourier(True, (), ()), r"a0")
case("trust.Fourier", "lengths differ", lambda: T.Fourier(0.5, (0.1,), ()), r"Fourier\.cos")
case("trust.v_ref", "S a string", lambda: T.v_ref("0.5"), r"\bS\b")
case("trust.v_ref", "S NaN", lambda: T.v_ref(NAN), r"\bS\b")
case("trust.v_ref_slope", "S inf", lambda: T.v_ref_slope(INF), r"\bS\b")
case("trust.expert_samples", "n_products = 0", lambda: T.expert_samples(n_products=0), r"n_products")
case("trust.expert_samples", "n_products unbounded", lambda: T.expert_samples(n_products=10 ** 9), r"n_products")
case("trust.expert_samples", "dt = 0", lambda: T.expert_samples(dt=0.0), r"\bdt\b")
case("trust.expert_samples", "seed a bool", lambda: T.expert_samples(seed=True), r"seed")
case("trust.fit_v_ref", "n_harmonics = 0", lambda: T.fit_v_ref(np.linspace(0, 1, 50), np.full(50, 0.5), n_harmonics=0),
     r"n_harmonics")
case("trust.fit_v_ref", "margin = 0.6", lambda: T.fit_v_ref(np.linspace(0, 1, 50), np.full(50, 0.5), margin=0.6), r"margin")
case("trust.fit_v_ref", "S with NaN", lambda: T.fit_v_ref(np.full(50, NAN), np.full(50, 0.5)), r"\bS\b")
case("trust.fit_v_ref", "lengths differ", lambda: T.fit_v_ref(np.linspace(0, 1, 50), np.full(40, 0.5)), r"\bS\b.*\bv\b")
case("trust.refit_v_ref_asset", "params a dict", lambda: T.refit_v_ref_asset(params={}), r"params")
case("trust.refit_v_ref_asset", "n_harmonics a float", lambda: T.refit_v_ref_asset(n_harmonics=2.5), r"n_harmonics")
case("trust.human_performance", "S_H a string", lambda: T.human_performance(0.1, "0.1", 0.5, 0.5), r"S_H")
case("trust.human_performance", "trust the whole Params", lambda: T.human_performance(0.1, 0.1, 0.5, 0.5, DEFAULT), r"trust")
case("trust.robot_performance", "v NaN", lambda: T.robot_performance(0.1, 0.1, NAN, 0.5), r"\bv\b")
case("trust.robot_performance", "v_bar_R = 0", lambda: T.robot_performance(0.1, 0.1, 0.5, 0.5, v_bar_R=0.0), r"v_bar_R")
case("trust.trust_step", "c a string", lambda: T.trust_step(0.5, 0.5, 0.5, 0.8, 0.1, "0.1"), r"\bc\b")
case("trust.trust_step", "T_prev a string", lambda: T.trust_step("0.5", 0.5, 0.5, 0.8, 0.1, 0.1), r"T_prev")
case("trust.check_abc", "b = -0.1", lambda: T.check_abc(0.8, -0.1, 0.1), r"\bb\b")
case("trust.check_abc", "a + b + c > 1", lambda: T.check_abc(0.8, 0.2, 0.2), r"a \+ b \+ c")
case("trust.check_coeffs", "a dict", lambda: T.check_coeffs({"a": 0.8, "b": 0.1, "c": 0.1}), r"trust_coeffs")
case("trust.check_coeffs", "None", lambda: T.check_coeffs(None), r"trust_coeffs")
case("trust.TrustState", "a + b + c > 1", lambda: T.TrustState(DEFAULT, 0.8, 0.2, 0.2), r"a \+ b \+ c")
case("trust.TrustState", "T0 = 1.5", lambda: T.TrustState(DEFAULT, T0=1.5), r"T0")
case("trust.TrustState.update", "v a string", lambda: T.TrustState().update(0.1, 0.1, "0.5", 0.5), r"\bv\b")
case("trust.TrustState.update", "S_R NaN", lambda: T.TrustState().update(NAN, 0.1, 0.5, 0.5), r"S_R")
case("trust.report_to_unit", "scale a list", lambda: T.report_to_unit(50, [0, 100]), r"scale")
case("trust.report_to_unit", "report a string", lambda: T.report_to_unit("50"), r"report")
case("trust.unit_to_report", "T a string", lambda: T.unit_to_report("0.5"), r"\bT\b")
case("trust.simulate_reports", "n_trials unbounded",
     lambda: T.simulate_reports((0.7, 0.2, 0.1), 10 ** 9, rng()), r"n_trials.*MAX_TRIALS")
case("trust.simulate_reports", "n_trials a numpy int accepted, a float refused",
     lambda: T.simulate_reports((0.7, 0.2, 0.1), 5.0, rng()), r"n_trials")
case("trust.simulate_reports", "scale (10, 0)", lambda: T.simulate_reports((0.7, 0.2, 0.1), 5, rng(), scale=(10, 0)), r"scale")
case("trust.simulate_reports", "P_R_mean off [0, 1]",
     lambda: T.simulate_reports((0.7, 0.2, 0.1), 3, rng(), P_R_mean=[0.5, 2.0, 0.5]), r"P_R_mean")
case("trust.simulate_reports", "params a dict", lambda: T.simulate_reports((0.7, 0.2, 0.1), 3, rng(), params={}), r"params")
case("trust.TrustFit", "method unknown", lambda: T.TrustFit(0.8, 0.1, 0.1, "magic", 10, 0.01), r"TrustFit\.method|method")
case("trust.TrustFit", "n_trials a float", lambda: T.TrustFit(0.8, 0.1, 0.1, "ols", 2.5, 0.01), r"n_trials")
case("trust.identify", "empty", lambda: T.identify([], [], []), r"reports")
case("trust.identify", "lengths differ", lambda: T.identify([0.5] * 6, [0.5] * 5, [0.5] * 6), r"reports.*P_R_mean")
case("trust.identify", "method a number", lambda: T.identify([0.5, 0.6, 0.7, 0.6, 0.5], [0.5, 0.7, 0.6, 0.8, 0.4],
                                                           [0.9, 0.3, 0.5, 0.7, 0.2], method=3), r"method")
case("trust.individual_T_min", "abc of two", lambda: T.individual_T_min((0.8, 0.1), [0.5], [0.5]), r"abc")
case("trust.individual_T_min", "q a bool", lambda: T.individual_T_min((0.8, 0.1, 0.1), [0.5], [0.5], q=True), r"\bq\b")
case("trust.population_recovery", "n_trials_list empty", lambda: T.population_recovery([person()], []), r"n_trials_list")
case("trust.population_recovery", "participants empty", lambda: T.population_recovery([], [5]), r"participants")
case("trust.population_recovery", "n_trials_list unbounded",
     lambda: T.population_recovery([person()], [10 ** 9]), r"n_trials_list")
case("trust.identification_error", "n_rep unbounded",
     lambda: T.identification_error((0.7, 0.2, 0.1), [5], 10 ** 9, rng()), r"n_rep")
case("trust.identification_error", "n_rep = 0", lambda: T.identification_error((0.7, 0.2, 0.1), [5], 0, rng()), r"n_rep")
case("trust.identification_error", "rng an int", lambda: T.identification_error((0.7, 0.2, 0.1), [5], 2, 7), r"rng")
case("trust.identification_error", "n_trials_list empty",
     lambda: T.identification_error((0.7, 0.2, 0.1), [], 2, rng()), r"n_trials_list")

# ---- hrc.stats
S = M("stats")
case("stats.wide", "dv not a column", lambda: S.wide(table(), "speed"), r"speed")
case("stats.wide", "df a dict", lambda: S.wide({"v_avg": [1]}, "v_avg"), r"\bdf\b")
case("stats.wide", "zero rows", lambda: S.wide(table().iloc[:0], "v_avg"), r"at least 2 participants.*got 0")
case("stats.wide", "missing participant column", lambda: S.wide(table().drop(columns="participant"), "v_avg"),
     r"participant")
case("stats.check_Y", "1-D", lambda: S.check_Y(np.ones(4)), r"\bY\b")
case("stats.check_Y", "strings", lambda: S.check_Y(np.array([["a"] * 4] * 3)), r"\bY\b")
case("stats.rm_anova_numpy", "one condition", lambda: S.rm_anova_numpy(Y(5, 1)), r"\bY\b")
case("stats.gg_epsilon_numpy", "empty", lambda: S.gg_epsilon_numpy(np.zeros((0, 4))), r"\bY\b")
case("stats.mauchly_numpy", "NaN", lambda: S.mauchly_numpy(np.full((5, 4), NAN)), r"\bY\b")
case("stats.decisions_numpy", "conditions fewer than columns", lambda: S.decisions_numpy(Y(), 0.05, ("C1", "C2")),
     r"conditions")
case("stats.decisions_numpy", "alpha a numpy bool", lambda: S.decisions_numpy(Y(), np.bool_(True)), r"alpha")
case("stats.rm_anova", "dv not a string", lambda: S.rm_anova(table(), 3), r"\bdv\b")
case("stats.eta2p_from_F", "df1 = 0", lambda: S.eta2p_from_F(2.0, 0, 15), r"df1")
case("stats.eta2p_from_F", "df2 a string", lambda: S.eta2p_from_F(2.0, 3, "15"), r"df2")
case("stats.implied_mean_correlation", "ses shorter than means",
     lambda: S.implied_mean_correlation([1, 2, 3, 4], [0.1, 0.1], 3.0, 20), r"ses")
case("stats.implied_mean_correlation", "n = 1", lambda: S.implied_mean_correlation([1, 2], [0.1, 0.1], 3.0, 1), r"\bn\b")
case("stats.posthoc", "missing condition column", lambda: S.posthoc(table().drop(columns="condition"), "v_avg"),
     r"condition")
case("stats.condition_summary", "dv missing", lambda: S.condition_summary(table(), "nope"), r"nope")
case("stats.condition_summary", "df None", lambda: S.condition_summary(None, "v_avg"), r"\bdf\b")
case("stats.anova_rm_statsmodels", "df a list", lambda: S.anova_rm_statsmodels([1, 2], "v_avg"), r"\bdf\b")
case("stats.anova_table", "measures a list", lambda: S.anova_table(table(), ["v_avg"]), r"measures")
case("stats.anova_table", "measures empty", lambda: S.anova_table(table(), {}), r"measures")
case("stats.load_paper", "no such file", lambda: S.load_paper("/nonexistent/paper.json"), r"path|paper\.json")
case("stats.load_paper_results", "no such file", lambda: S.load_paper_results("/nonexistent/p.json"), r"path|p\.json")
case("stats.reproduction_table", "study_df a dict", lambda: S.reproduction_table({}), r"study_df")
case("stats.reproduction_table", "paper a list", lambda: S.reproduction_table(table(), [1]), r"paper")
case("stats.decision_group", "measure a number", lambda: S.decision_group(3, "F"), r"measure")
case("stats.scoreboard", "table a list", lambda: S.scoreboard([1]), r"table")
case("stats.scoreboard", "missing columns", lambda: S.scoreboard(pd.DataFrame({"x": [1]})), r"table is missing column")
case("stats.verdicts", "table None", lambda: S.verdicts(None), r"table")
case("stats.to_markdown", "table a string", lambda: S.to_markdown("| a |"), r"table")
case("stats.all_pairs", "one condition", lambda: S.all_pairs(("C1",)), r"conditions")
case("stats.all_pairs", "a string", lambda: S.all_pairs("C1C2"), r"conditions")

# ---- hrc.screen
SC = M("screen")
case("screen.quantities", "C9", lambda: SC.quantities("C9"), r"condition")
case("screen.shows_face", "None", lambda: SC.shows_face(None), r"condition")
case("screen.row_at", "k beyond the log", lambda: SC.row_at(short_log(), k=10 ** 6), r"\bk\b")
case("screen.row_at", "log a list", lambda: SC.row_at([1, 2], k=0), r"\blog\b")
case("screen.row_at", "both k and t", lambda: SC.row_at(short_log(), k=0, t=0.1), r"\bk\b.*\bt\b")
case("screen.row_at", "t NaN", lambda: SC.row_at(short_log(), t=NAN), r"\bt\b")
case("screen.robot_parts", "parts_delivered < 0", lambda: SC.robot_parts(-1), r"parts_delivered")
case("screen.robot_parts", "robot_phase unknown", lambda: SC.robot_parts(0, "dance"), r"robot_phase")
case("screen.info_screen", "condition C9", lambda: SC.info_screen(short_log(), k=0, condition="C9"), r"condition")
case("screen.info_screen", "log missing columns", lambda: SC.info_screen(pd.DataFrame({"t": [0.0]}), k=0), r"\blog\b")
case("screen.LiveScreen", "condition an int", lambda: SC.LiveScreen(4), r"condition")
case("screen.LiveScreen", "params a dict", lambda: SC.LiveScreen("C4", {}), r"params")
case("screen.LiveScreen.update", "row a list", lambda: SC.LiveScreen("C4").update([1, 2]), r"\brow\b")
case("screen.live_screen", "log a dict", lambda: SC.live_screen({"t": [0]}), r"\blog\b")

# ---- hrc.book.exercises: the checkers, one module per chapter, and their shared core
for _nn, _names in {"02": ("check_arc_length",), "03": ("check_damped_pinv", "check_clik_tick"),
                    "04": ("check_rollout", "check_qp"), "05": ("check_rls_update",), "06": ("check_trust_tick",),
                    "07": ("check_trust_rollout",), "08": ("check_face",), "10": ("check_rm_anova",),
                    "12": ("check_position_counts", "check_row_roundtrip")}.items():
    for _name in _names:
        case(f"book.exercises.ch{_nn}.{_name}", "fn not callable",
             functools.partial(getattr(M(f"book.exercises.ch{_nn}"), _name), 42), r"fn = 42 is invalid")
X = M("book.exercises.core")
case("book.exercises.core.Result", "status unknown", lambda: X.Result("e", "maybe", "m"), r"Result\.status|status")
case("book.exercises.core.Result", "n_cases < 0", lambda: X.Result("e", "passed", "m", -1), r"n_cases")
case("book.exercises.core.Case", "args a list", lambda: X.Case("c", [1], 0), r"Case\.args|args")
case("book.exercises.core.Case", "name empty", lambda: X.Case("", (1,), 0), r"Case\.name|name")
case("book.exercises.core.Case.hint_for", "part a number", lambda: X.Case("c", (1,), 0).hint_for(3), r"part")


def _a_case():
    return X.Case("c", (1,), 1)


case("book.exercises.core.run_cases", "title empty", lambda: X.run_cases("", "ref", abs, [_a_case()], X.compare_parts(("a",))),
     r"title")
case("book.exercises.core.run_cases", "no cases", lambda: X.run_cases("t", "ref", abs, [], X.compare_parts(("a",))), r"cases")
case("book.exercises.core.run_cases", "compare not a function",
     lambda: X.run_cases("t", "ref", abs, [_a_case()], "close"), r"compare")
case("book.exercises.core.compare_parts", "names a string", lambda: X.compare_parts("PQ"), r"names")
case("book.exercises.core.compare_parts", "rtol < 0", lambda: X.compare_parts(("P", "q"), rtol=-1e-6), r"rtol")
case("book.exercises.core.compare_with_relation", "atol NaN", lambda: X.compare_with_relation(atol=NAN), r"atol")
case("book.exercises.core.compare_with_relation", "what empty", lambda: X.compare_with_relation(what=" "), r"what")

# ---- hrc.book.booktools
B = M("book.booktools")
case("book.booktools.install_mathjax", "static_dir a number", lambda: B.install_mathjax(3), r"static_dir")
case("book.booktools.external_references", "no such folder", lambda: B.external_references("/nonexistent/html"), r"html_dir")
case("book.booktools.text_problems", "text a number", lambda: B.text_problems(3), r"text")
case("book.booktools.visible_text", "html None", lambda: B.visible_text(None), r"html")
case("book.booktools.visible_text", "only_outputs a string", lambda: B.visible_text("<p>x</p>", "yes"), r"only_outputs")
case("book.booktools.notebook_output_problems", "nb a dict", lambda: B.notebook_output_problems({}), r"\bnb\b")
case("book.booktools.page_output_problems", "no such folder", lambda: B.page_output_problems("/nonexistent/html"), r"html_dir")
case("book.booktools.check", "no such folder (a make target: SystemExit)", lambda: B.check("/nonexistent/html"),
     r"/nonexistent/html/index.html is missing", SystemExit)
case("book.booktools.solution_cells", "nb a string", lambda: B.solution_cells("nb"), r"\bnb\b")
case("book.booktools.student_notebook", "nb None", lambda: B.student_notebook(None), r"\bnb\b")
case("book.booktools.solution_fragments", "min_words = 0", lambda: B.solution_fragments(nb(), min_words=0), r"min_words")
case("book.booktools.solution_fragments", "min_code a float", lambda: B.solution_fragments(nb(), min_code=1.5), r"min_code")
case("book.booktools.leaks", "fragments a list", lambda: B.leaks(["x"], "text"), r"fragments")
case("book.booktools.leaks", "text None", lambda: B.leaks({"prose": [], "code": []}, None), r"text")
case("book.booktools.notebook_text", "nb a list", lambda: B.notebook_text([1]), r"\bnb\b")
case("book.booktools.write_student_notebooks", "no chapters folder",
     lambda: B.write_student_notebooks(scratch("hrc-never"), chapters="/nonexistent/ch"), r"chapters")
case("book.booktools.page_leaks", "no such folder", lambda: B.page_leaks("/nonexistent/html"), r"html_dir")
case("book.booktools.student", "out empty", lambda: B.student(""), r"\bout\b")
case("book.booktools.student", "book a string", lambda: B.student(scratch("hrc-never"), book="no"), r"book")

# ---- hrc.book.browser, hrc.book.lab
BR, L = M("book.browser"), M("book.lab")
case("book.browser.screenshot", "width = 0", lambda: BR.screenshot(__file__, scratch("hrc-never.png"), width=0), r"width")
case("book.browser.screenshot", "timeout NaN", lambda: BR.screenshot(__file__, scratch("hrc-never.png"), timeout=NAN), r"timeout")
case("book.browser.screenshot", "width a bool", lambda: BR.screenshot(__file__, scratch("hrc-never.png"), width=True), r"width")
case("book.lab.port_is_free", "port 70000", lambda: L.port_is_free(70000), r"port")
case("book.lab.port_is_free", "port a string", lambda: L.port_is_free("8888"), r"port")
case("book.lab.free_port", "host a number", lambda: L.free_port(127), r"host")
case("book.lab.command", "port 0", lambda: L.command(0), r"port")
case("book.lab.command", "extra a string", lambda: L.command(8888, extra="--debug"), r"extra")
case("book.lab.url", "token empty", lambda: L.url(8888, ""), r"token")
case("book.lab.url", "port a bool", lambda: L.url(True, "abc"), r"port")
case("book.lab.wait_ready", "timeout < 0", lambda: L.wait_ready(None, 8888, "abc", timeout=-1.0), r"timeout|proc")

# ---- modules other engineers own: cases written here; a missing check is marked pending="<file>"
BX = M("baxter")
case("baxter.check_arm", "arm 'middle'", lambda: M("baxter").check_arm("middle"), r"\barm\b")
case("emotion.check_thresholds", "L_S = 0", lambda: M("emotion").check_thresholds(0.0, 0.1), r"L_S")
case("baxter.joints", "arm unknown", lambda: BX.joints("middle"), r"arm")
case("baxter.limits", "arm unknown", lambda: BX.limits("middle"), r"arm")
case("baxter.check_vector", "of two", lambda: BX.check_vector([1, 2], 3, "p", "a 3-D point"), r"\bp\b")
case("baxter.check_number", "a string", lambda: BX.check_number("3", "x"), r"\bx\b")
case("baxter.check_q", "of six", lambda: BX.check_q(np.zeros(6)), r"\bq\b")
case("baxter.set_arm", "q NaN", lambda: BX.set_arm(None, [NAN] * 7), r"\bq\b|robot")
case("baxter.fk", "frame unknown", lambda: BX.fk(np.zeros(7), frame="elbow_of_doom"), r"frame")
case("baxter.random_q", "margin >= half the narrowest range", lambda: BX.random_q(rng(), margin=1.4), r"margin")
case("baxter.random_q", "rng an int", lambda: BX.random_q(3), r"rng")

CE = M("cell.sim")
case("cell.model.part_names", "params a dict", lambda: M("cell.model").part_names({}), r"params")
case("cell.model.cell_xml", "arm unknown", lambda: M("cell.model").cell_xml(DEFAULT, "middle"), r"arm")
case("cell.model.cell_mjcf", "params a dict", lambda: M("cell.model").cell_mjcf({}), r"params")
case("cell.model.safe_qdot", "duration = 0",
     lambda: CE.safe_qdot(np.zeros(7), np.zeros(7), -np.ones(7), np.ones(7), np.ones(7), 0.0), r"duration")
case("cell.sim.CellSim", "seed a bool", lambda: CE.CellSim(seed=True), r"seed")
case("cell.sim.CellSim", "params a dict", lambda: CE.CellSim({}), r"params")
case("cell.sim.make_env", "seed = -1", lambda: CE.make_env(-1), r"seed")
case("cell.env.CellTask", "params a dict", lambda: M("cell.env").CellTask({}), r"params")


@functools.cache
def cellsim():
    return CE.CellSim()


case("cell.sim.CellSim.reset", "q of three", lambda: cellsim().reset(np.zeros(3)), r"\bq\b")
case("cell.sim.CellSim.set_hand", "p NaN", lambda: cellsim().set_hand([NAN, 0, 0]), r"\bp\b")
case("cell.sim.CellSim.part_pos", "part unknown", lambda: cellsim().part_pos("teapot"), r"part")
case("cell.sim.CellSim.part_pose", "part unknown", lambda: cellsim().part_pose("teapot"), r"part")
case("cell.sim.CellSim.attach", "to unknown", lambda: cellsim().attach(CE.part_names()[0], to="nose"), r"\bto\b")
case("cell.sim.CellSim.release", "part unknown", lambda: cellsim().release("teapot"), r"part")
case("cell.sim.CellSim.n_substeps", "duration < 0", lambda: cellsim().n_substeps(-0.1), r"duration")
case("cell.sim.CellSim.step", "qdot_cmd of three", lambda: cellsim().step(np.zeros(3), 0.01), r"qdot_cmd")

FA = M("faces")
case("faces.pupil_centers", "look of three", lambda: FA.pupil_centers((0, 0, 0)), r"look")
case("faces.face_image", "expression unknown", lambda: FA.face_image("angry"), r"expression")
case("faces.face_png", "look NaN", lambda: FA.face_png("happy", (NAN, 0)), r"look")
case("faces.pupil_offset", "hand_pos_base of two", lambda: FA.pupil_offset([0, 0]), r"hand_pos_base")
case("faces.pixel_to_panel", "width_m = 0", lambda: FA.pixel_to_panel(10, 10, 0.0), r"width_m")
case("faces.all_faces", "look a string", lambda: FA.all_faces("left"), r"look")

N = M("nmpc.problems")
case("nmpc.fallback.MPCResult", "status a number",
     lambda: M("nmpc.fallback").MPCResult(0.5, np.zeros(3), 3, 0.0, False), r"status|MPCResult")
case("nmpc.model.progress_gain", "params a dict", lambda: M("nmpc.model").progress_gain(0.8, {}), r"params")
case("nmpc.model.gain_vector", "remaining NaN", lambda: M("nmpc.model").gain_vector(0.8, NAN), r"remaining")
case("nmpc.problems.PHRIMPC", "params a dict", lambda: N.PHRIMPC({}), r"params")
case("nmpc.problems.PHRIMPC.qp", "S_H of three", lambda: N.PHRIMPC(DEFAULT).qp(0.1, np.zeros(3), np.zeros(DEFAULT.mpc.N)), r"S_H")
case("nmpc.problems.PHRIMPC.solve", "S_R0 NaN",
     lambda: N.PHRIMPC(DEFAULT).solve(NAN, np.zeros(DEFAULT.mpc.N), np.zeros(DEFAULT.mpc.N)), r"S_R0")
case("nmpc.model.held_P_R", "g a string", lambda: M("nmpc.model").held_P_R("abc"), r"\bg\b")
_NZ = np.zeros(DEFAULT.mpc.N)
case("nmpc.model.trust_rollout", "T0 = 1.5",
     lambda: N.trust_rollout(_NZ, 0.0, 0.0, _NZ, _NZ, 1.5, 1.0, 1.0, 0.8, 0.1, 0.1, _NZ), r"T0")
case("nmpc.model.trust_cost", "roll a list", lambda: M("nmpc.model").trust_cost(_NZ, [1, 2]), r"roll")
case("nmpc.problems.TrustMPC", "params a dict", lambda: N.TrustMPC({}), r"params")
case("nmpc.problems.TrustMPC.solve", "a + b + c > 1",
     lambda: N.TrustMPC(DEFAULT).solve(0.0, 0.0, _NZ, _NZ, 0.8, 1.0, 1.0, 0.8, 0.2, 0.2, _NZ), r"a \+ b \+ c|\bb\b")
case("nmpc.reference.nonlinear_trust_solve", "state missing keys",
     lambda: M("nmpc.reference").nonlinear_trust_solve({}), r"state")
case("nmpc.reference.sample_trust_states", "n a float", lambda: M("nmpc.reference").sample_trust_states(2.5, rng()), r"\bn\b")
case("nmpc.reference.compare_with_nonlinear", "n_states = 0",
     lambda: M("nmpc.reference").compare_with_nonlinear(0), r"n_states")
case("nmpc.problems.human_progress_toy", "n_steps a string", lambda: N.human_progress_toy("120"), r"n_steps")
case("nmpc.problems.closed_loop_toy", "n_steps = 0", lambda: N.closed_loop_toy(n_steps=0), r"n_steps")

PE = M("nmpc.peers")
case("nmpc.peers.DoMPCTrust", "params a dict", lambda: PE.DoMPCTrust({}), r"params")
case("nmpc.peers.DoMPCTrust.solve", "T0 NaN",
     lambda: PE.DoMPCTrust(DEFAULT).solve(0.0, 0.0, _NZ, _NZ, NAN, 1.0, 1.0, 0.8, 0.1, 0.1, _NZ), r"T0")

BE = M("book.bench")
case("book.bench.summarize", "empty", lambda: BE.summarize([]), r"times_s")
case("book.bench.recording_mpc_factory", "calls a dict", lambda: BE.recording_mpc_factory({}), r"calls")
case("book.bench.record_mpc_inputs", "condition C1 (no MPC)", lambda: BE.record_mpc_inputs("C1"), r"condition")
case("book.bench.phri_inputs", "N above N_rec", lambda: BE.phri_inputs(25), r"N must be <= N_rec")
case("book.bench.trust_inputs", "N a string", lambda: BE.trust_inputs("15"), r"\bN\b")
case("nmpc.peers.DoMPCPHRI", "params a dict", lambda: M("nmpc.peers").DoMPCPHRI({}), r"params")
case("nmpc.peers.DoMPCPHRI.solve", "S_R0 NaN", lambda: M("nmpc.peers").DoMPCPHRI().solve(NAN, _NZ, _NZ), r"S_R0")
case("book.bench.mpc_controller", "problem unknown", lambda: BE.mpc_controller("lqr", DEFAULT, "direct"), r"problem")
case("book.bench.mpc_timings", "a horizon above N_rec", lambda: BE.mpc_timings(horizons=(25,)), r"N must be <= N_rec|horizons")
case("book.bench.clik_timings", "n_steps = 0", lambda: BE.clik_timings(n_steps=0), r"n_steps")
case("book.bench.trial_profile", "condition C9", lambda: BE.trial_profile("C9"), r"condition")
case("book.bench.study_timings", "workers 0", lambda: BE.study_timings(workers=(0,)), r"workers")
case("book.bench.quick_tables", "a horizon above N_rec", lambda: BE.quick_tables(horizons=(25,)), r"N must be <= N_rec|horizons")

TR = M("trial.loop")
case("trial.faults.Faults", "dropout = 1.5", lambda: TR.Faults(dropout=1.5), r"dropout")
case("trial.loop.TrialResult", "log a list", lambda: TR.TrialResult([1], {}, None, "C1", 0, None), r"log|TrialResult")
case("trial.loop.Column", "unit not a string", lambda: TR.Column("t", 3, "time", None), r"unit|Column")
case("trial.loop.TrialLoop", "cond a string", lambda: TR.TrialLoop(person(), "C2", 0, DEFAULT), r"cond")
case("trial.loop.TrialLoop.tick", "k < 0", lambda: _loop().tick(-1), r"\bk\b")
case("trial.loop.TrialLoop.run", "max_time = 0", lambda: _loop().run(0.0), r"max_time")
case("trial.loop.run_trial", "products_before < 0", lambda: TR.run_trial(person(), "C2", 0, products_before=-1),
     r"products_before")
case("trial.loop.run_trial", "mpc_factory not callable", lambda: TR.run_trial(person(), "C2", 0, mpc_factory=3),
     r"mpc_factory")


def _loop():
    from hrc import conditions

    return TR.TrialLoop(person(), conditions.get("C2"), 0, DEFAULT)


ST = M("study.design")
case("study.design.williams_square", "k = 0", lambda: ST.williams_square(0), r"\bk\b")
case("study.design.condition_orders", "n_participants a float", lambda: ST.condition_orders(2.5), r"n_participants")
case("study.questionnaires.Instrument", "hi <= lo",
     lambda: M("study.questionnaires").Instrument("x", "x", 3, 7, 1, 1), r"Instrument|\bhi\b|\blo\b")
case("study.questionnaires.Instrument.score", "wrong number of answers",
     lambda: M("study.questionnaires").QUESTIONNAIRES["trust"].score([3] * 5), r"12 items")
case("study.response.features", "measures a dict", lambda: M("study.response").features({}), r"measures")
case("study.response.feature_scaling", "feat a list", lambda: M("study.response").feature_scaling([1], "C1"), r"feat")
case("study.response.experience_index", "feat a list",
     lambda: M("study.response").experience_index([1], "trust", "C1", {}), r"feat")
case("study.calibration.ms_error_of", "S not square",
     lambda: M("study.calibration").ms_error_of(np.zeros((4, 3))), r"\bS\b")
case("study.calibration.gg_epsilon_of", "S with NaN",
     lambda: M("study.calibration").gg_epsilon_of(np.full((4, 4), NAN)), r"\bS\b")
case("study.calibration.latent_covariance", "gamma NaN",
     lambda: M("study.calibration").latent_covariance(NAN, np.eye(4), 1.0, 1.0, np.zeros(4), 1.0), r"gamma")
case("study.calibration.paper_targets", "name unknown",
     lambda: M("study.calibration").paper_targets(M("stats").load_paper(), "mood"), r"name")
case("study.calibration.fit_variances", "t a list",
     lambda: M("study.calibration").fit_variances([1], 1.0, np.eye(4), 1.0), r"\bt\b")
case("study.calibration.calibrate_within", "share = 2",
     lambda: M("study.calibration").calibrate_within(pd.DataFrame(), share=2.0), r"share|study_features")
case("study.response.pooled_scaling", "feat None", lambda: M("study.response").pooled_scaling(None), r"feat")
case("study.calibration.fit_pooled_variances", "t a list",
     lambda: M("study.calibration").fit_pooled_variances([1], 1.0, np.eye(4), 1.0), r"\bt\b")
case("study.calibration.calibrate", "share a string",
     lambda: M("study.calibration").calibrate(pd.DataFrame(), share="0.5"), r"share|study_features")
case("study.calibration.effect_decomposition", "model a list", lambda: M("study.calibration").effect_decomposition([1], table()), r"model")
case("study.design.load_default_study", "no such file",
     lambda: ST.load_default_study("/nonexistent/s.csv"), r"path|s\.csv")
case("study.response.load_model", "no such file", lambda: M("study.response").load_model("/nonexistent/m.json"), r"path|m\.json")
case("study.response.save_model", "model a list", lambda: M("study.response").save_model([1], scratch("hrc-never.json")), r"model")
case("study.response.answer_questionnaires", "seed a bool",
     lambda: M("study.response").answer_questionnaires(ST.load_default_study(), M("study.response").load_model(), True), r"seed")
case("study.design.training", "ss an int", lambda: ST.training(person(), 3), r"\bss\b")
case("study.design.run_study", "order unknown", lambda: ST.run_study(2, order="random"), r"order")
case("study.response.rescore", "study_df a list", lambda: M("study.response").rescore([1], M("study.response").load_model()), r"study_df")
case("study.design.load_fixed_order_study", "no such file", lambda: ST.load_fixed_order_study("/nonexistent/f.csv"),
     r"path|f\.csv")
case("study.design.practice_by_block", "columns missing", lambda: ST.practice_by_block(ST.load_default_study(), ("nope",)),
     r"nope")
case("study.design.practice_effect", "column missing",
     lambda: ST.practice_effect(ST.load_default_study(), "nope"), r"nope")
case("study.design.expected_practice", "participants empty", lambda: ST.expected_practice([]), r"participants")
case("study.design.order_bias", "fixed_df a list",
     lambda: ST.order_bias(ST.load_default_study(), [1], ("v_avg",)), r"fixed_df")
case("study.design.population_robustness", "seeds empty", lambda: ST.population_robustness([]), r"seeds")
case("study.power.fast_decision", "Y 1-D", lambda: M("study.power").fast_decision(np.ones(4)), r"\bY\b")
case("study.power.agreement_rates", "study_df a dict",
     lambda: M("study.power").agreement_rates({}, M("study.response").load_model(), 1), r"study_df")
case("study.power.power_seeds", "n_rep = 0", lambda: M("study.power").power_seeds([8], 0), r"n_rep")
case("study.power.power_seeds", "ns empty", lambda: M("study.power").power_seeds([], 2), r"\bns\b")
case("study.power.replicate_decisions", "trials a dict", lambda: M("study.power").replicate_decisions({}), r"trials")
case("study.power.power_curve", "ns empty",
     lambda: M("study.power").power_curve(ST.load_default_study(), ns=[], n_rep=2), r"\bns\b")

SN = M("scene.cell_scene")
case("baxter.Visual", "kind unknown", lambda: M("baxter").Visual("l", 0, np.eye(4), "blob", None, None, None), r"kind|Visual")
case("scene.meshes.read_dae", "no such file", lambda: M("scene.meshes").read_dae("/nonexistent/x.dae"), r"path|x\.dae", FileNotFoundError)
case("scene.meshes.cluster_decimate", "cell = 0", lambda: M("scene.meshes").cluster_decimate(np.zeros((3, 3)), np.zeros((1, 3), int), 0.0),
     r"cell")
case("scene.meshes.mesh_parts", "decimate < 0", lambda: M("scene.meshes").mesh_parts("/nonexistent/x.dae", -1.0), r"decimate|path")
case("scene.viewer.OfflineWindow", "forward not callable", lambda: M("scene.viewer").OfflineWindow(3), r"forward")
case("scene.viewer.OfflineWindow.send", "command None", lambda: M("scene.viewer").OfflineWindow().send(None), r"command")
case("scene.viewer.OfflineWindow.html", "title a number", lambda: M("scene.viewer").OfflineWindow().html(3), r"title")
case("scene.viewer.LocalServer", "zmq_port 70000", lambda: M("scene.viewer").LocalServer(70000), r"zmq_port")
case("scene.cell_scene.CellScene", "params a dict", lambda: SN.CellScene(None, params={}), r"params")


@functools.cache
def cellscene():
    return SN.CellScene(None)


case("scene.cell_scene.CellScene.set_camera", "position NaN", lambda: cellscene().set_camera([NAN, 0, 0], [0, 0, 0]), r"position")
case("scene.cell_scene.CellScene.link_poses", "q of three", lambda: cellscene().link_poses(np.zeros(3)), r"\bq\b")
case("scene.cell_scene.CellScene.set_arm", "q NaN", lambda: cellscene().set_arm([NAN] * 7), r"\bq\b")
case("scene.cell_scene.CellScene.set_hand", "p of two", lambda: cellscene().set_hand([0, 0]), r"\bp\b")
case("scene.cell_scene.CellScene.set_part", "name empty", lambda: cellscene().set_part("", [0, 0, 0]), r"name")
case("scene.cell_scene.CellScene.pupil_transforms", "look of three", lambda: cellscene().pupil_transforms((0, 0, 0)), r"look")
case("scene.cell_scene.CellScene.set_face", "expression unknown", lambda: cellscene().set_face("angry"), r"expression")
case("scene.cell_scene.CellScene.draw_paths", "n = 0", lambda: cellscene().draw_paths({"p": path()}, n=0), r"\bn\b")
case("scene.cell_scene.CellScene.save_html", "path empty", lambda: cellscene().save_html(""), r"path")
case("scene.cell_scene.check_log", "a list", lambda: SN.check_log([1]), r"\blog\b")
case("scene.cell_scene.decimate_log", "fps = 0", lambda: SN.decimate_log(short_log(), 0.0), r"fps")
case("scene.cell_scene.decimate_log", "fps unbounded", lambda: SN.decimate_log(short_log(), 1e9), r"fps")
case("scene.cell_scene.record_trial", "max_frames = 0", lambda: SN.record_trial(short_log(), max_frames=0), r"max_frames")
case("scene.cell_scene.export_trial_html", "fps NaN", lambda: SN.export_trial_html(short_log(), scratch("hrc-never.html"), fps=NAN), r"fps")
case("scene.cell_scene.synthetic_log", "duration NaN", lambda: SN.synthetic_log(duration=NAN), r"duration")
case("scene.cell_scene.synthetic_log", "rate = 0", lambda: SN.synthetic_log(rate=0.0), r"rate")

# ---- modules that appeared in this session (split or new): picked up by the enumeration
case("baxter.rpy_matrix", "r a string", lambda: M("baxter").rpy_matrix("0", 0.0, 0.0), r"\br\b")
case("cell.env.Cell", "params a dict", lambda: M("cell.env").Cell(params={}), r"params")
case("cell.env.make_env", "seed a bool", lambda: M("cell.env").make_env(True), r"seed")
case("cell.env.CellTask.action_spec", "physics None",
     lambda: M("cell.env").CellTask().action_spec(None), r"physics")
case("cell.env.CellTask.before_step", "action of three",
     lambda: M("cell.env").CellTask().before_step(None, np.zeros(3), None), r"action|physics")
case("cell.env.CellTask.get_reward", "physics a dict",
     lambda: M("cell.env").CellTask().get_reward({}), r"physics")
case("cell.env.CellTask.initialize_episode", "physics None",
     lambda: M("cell.env").CellTask().initialize_episode(None, rng()), r"physics")
CR = M("play.classroom")
case("play.classroom.Rating", "lo >= hi",
     lambda: CR.Rating("r", "r", "q?", "low", "high", 7, 1), r"\blo\b|\bhi\b|Rating")
case("play.classroom.InstrumentScore", "lo >= hi",
     lambda: CR.InstrumentScore("c", "n", 5, 1, "mean"), r"\blo\b|\bhi\b|InstrumentScore")
case("play.analysis.add_parser", "subparsers None", lambda: M("play.analysis").add_parser(None),
     r"subparsers")
case("play.analysis.analyze", "df a list", lambda: M("play.analysis").analyze([1], scratch("hrc-never")), r"\bdf\b")
case("play.analysis.beside", "df None", lambda: M("play.analysis").beside(None), r"\bdf\b")
case("play.classroom.check_class_table", "df a dict", lambda: CR.check_class_table({}), r"\bdf\b")
case("play.classroom.check_name", "name with a slash", lambda: CR.check_name("../anna"), r"name|player")
case("play.analysis.class_measures", "df a list", lambda: M("play.analysis").class_measures([1]),
     r"\bdf\b")
case("play.classroom.class_orders", "names empty", lambda: CR.class_orders([]), r"names")
case("play.analysis.cmd_analyze", "args None", lambda: M("play.analysis").cmd_analyze(None), r"args")
case("play.analysis.figures", "df a string", lambda: M("play.analysis").figures("table"), r"\bdf\b")
case("play.classroom.make_row", "measures None",
     lambda: CR.make_row(None, player="anna", condition="C1", order=1, sequence="C1-C2-C3-C4", trial_seed=0, ratings={}),
     r"measures")
case("play.classroom.read_rows", "paths empty", lambda: CR.read_rows([]), r"paths")
case("play.classroom.row_filename", "row a list", lambda: CR.row_filename([1]), r"\brow\b")
case("play.classroom.write_row", "row a list", lambda: CR.write_row("/nonexistent/dir", [1]), r"\brow\b|out_dir")
PL, PY, PSN = M("play.server"), M("play.player"), M("play.session")
case("play.server.add_parser", "subparsers None", lambda: PL.add_parser(None), r"subparsers")
case("play.server.check_args", "args None", lambda: PL.check_args(None), r"args")
case("play.server.cmd_play", "args None", lambda: PL.cmd_play(None), r"args")
case("play.server.loopback_host", "host an int", lambda: PL.loopback_host(3), r"host")
case("play.server.serve", "port 70000", lambda: PL.serve(None, port=70000), r"port|game")
case("play.session.Game", "condition C9", lambda: PSN.Game("C9", scratch("hrc-never"), "anna", DEFAULT), r"condition")
case("play.session.Game.frame", "snap a list", lambda: _game().frame([1]), r"snap")
case("play.session.Game.handle", "msg a string", lambda: _game().handle("click"), r"msg")
case("play.session.Game.submit", "ratings a list", lambda: _game().submit([1], {}), r"ratings")
case("play.session.check_sequence", "C1-C1", lambda: PSN.check_sequence("C1-C1-C3-C4"), r"sequence")
case("play.session.moving_links", "sc None", lambda: PSN.moving_links(None), r"\bsc\b")
case("play.session.save_session", "game None", lambda: PSN.save_session(None, {}, {}), r"game")
case("play.session.session_dir", "name empty", lambda: PSN.session_dir(scratch("hrc-never"), "", "C1"),
     r"name")
case("play.player.PacedTrial", "time_scale = 0", lambda: PY.PacedTrial(_loop(), time_scale=0.0), r"time_scale")
case("play.player.PlayerHand", "assembly_time = 0", lambda: PY.PlayerHand(DEFAULT, assembly_time=0.0), r"assembly_time")
case("play.player.PlayerHand.click", "x NaN", lambda: PY.PlayerHand(DEFAULT).click(NAN, 0.0), r"\bx\b")
case("play.player.PlayerHand.point", "y a string", lambda: PY.PlayerHand(DEFAULT).point(0.5, "0.2"), r"\by\b")
case("play.player.PlayerHand.step", "dt = 0",
     lambda: PY.PlayerHand(DEFAULT).step(0.0, M("human").HumanContext(0.0, 0)), r"\bdt\b")
case("play.player.PlayerHand.turn_wheel", "clicks a float", lambda: PY.PlayerHand(DEFAULT).turn_wheel(1.5), r"clicks")
case("play.player.hand_plane_z", "params a dict", lambda: PY.hand_plane_z({}), r"params")
case("play.player.robot_part_names", "params a dict", lambda: PY.robot_part_names({}), r"params")
case("play.player.slack_summary", "slack_s a string", lambda: PY.slack_summary("abc"), r"slack_s")
case("play.player.snapshot", "loop None", lambda: PY.snapshot(None), r"loop")
PPR = M("book.probe")
case("book.probe.measure", "condition C9", lambda: PPR.measure("C9"), r"condition = 'C9' is invalid: must be one of C1")
case("book.probe.summary", "res lacks the latencies", lambda: PPR.summary({"condition": "C3", "fps_trial": 1.0}),
     r"res = .* is invalid: must be a dict that measure\(\) returned \(it lacks renders_per_s")
case("book.probe.main", "argv a str", lambda: PPR.main("C3"), r"argv = 'C3' is invalid")
case("study.power.n_trials", "n_rep = 0", lambda: M("study.power").n_trials([8], 0), r"n_rep")
SNS = M("study.sensitivity")


def _design():
    return SNS.morris_design(["v_phys", "pace_cv"], 2, 0)


case("study.sensitivity.Factor", "lo above hi", lambda: SNS.Factor("x", 1.0, 0.5, 0.7, "trials", "w", "y"),
     r"Factor x: needs lo < hi")
case("study.sensitivity.problem", "unknown factor", lambda: SNS.problem(["warp_drive", "v_phys"]),
     r"factors = \['warp_drive', 'v_phys'\] is invalid")
case("study.sensitivity.morris_design", "trajectories = 1", lambda: SNS.morris_design(["v_phys", "pace_cv"], 1),
     r"trajectories = 1 is invalid")
case("study.sensitivity.point_params", "unknown factor", lambda: SNS.point_params({"warp_drive": 1.0}),
     r"point is invalid: 'warp_drive' is not a factor")
case("study.sensitivity.PointTrial", "n = 0", lambda: SNS.PointTrial(0, 0), r"\bn = 0 is invalid")
case("study.sensitivity.PointTraining", "quantile 1.5", lambda: SNS.PointTraining(4, 0, 1.5), r"quantile = 1\.5")
case("study.sensitivity.point_outputs", "study_df a str", lambda: SNS.point_outputs("bad", 0.25), r"is invalid")
case("study.sensitivity.run_sensitivity", "design a str", lambda: SNS.run_sensitivity("bad"), r"design is invalid")
case("study.sensitivity.steps", "design a str", lambda: SNS.steps("bad"), r"design = 'bad' is invalid")
case("study.sensitivity.elementary_effects", "y of two", lambda: SNS.elementary_effects(_design(), [1.0, 2.0]),
     r"\by is invalid: must hold one value per point")
case("study.sensitivity.morris_indices", "outputs a str", lambda: SNS.morris_indices(_design(), "bad"),
     r"outputs = 'bad' is invalid")
case("study.sensitivity.flips", "outputs of one row",
     lambda: SNS.flips(_design(), pd.DataFrame({"decision|velocity|x": [1.0]})), r"outputs is invalid: it has 1 rows")
case("study.sensitivity.holds_share", "outputs a list", lambda: SNS.holds_share([1]), r"outputs = \[1\] is invalid")
case("study.sensitivity.flip_table", "result without flips", lambda: SNS.flip_table({"design": _design()}),
     r"result is invalid: must be the dict run_sensitivity returns \(it lacks flips, holds\)")
case("study.sensitivity.answer_sweep", "share NaN", lambda: SNS.answer_sweep(pd.DataFrame(), shares=[NAN]),
     r"shares = .*nan.* is invalid")
case("study.sensitivity.to_record", "result a str", lambda: SNS.to_record("bad"), r"result = 'bad' is invalid")
case("study.sensitivity.load_shipped", "no such file", lambda: SNS.load_shipped("/nonexistent/s.json"),
     r"path = '/nonexistent/s\.json' is invalid: no such file")
case("study.sensitivity.cost_estimate", "cores = 0", lambda: SNS.cost_estimate({"cpu_s": 1.0, "trials": 1}, 0),
     r"cores = 0")
case("study.sensitivity.cost_estimate", "cost without cpu_s", lambda: SNS.cost_estimate({"trials": 1}),
     r"cost = .* is invalid")
case("study.sensitivity.full_design_estimate", "cpu_s NaN",
     lambda: SNS.full_design_estimate({"cpu_s": NAN, "trial_points": 1, "participants": 4}), r"cost\['cpu_s'\] = nan")
case("study.sensitivity.add_parser", "subparsers None", lambda: SNS.add_parser(None), r"subparsers")
case("study.sensitivity.cmd_sensitivity", "args None", lambda: SNS.cmd_sensitivity(None), r"\bargs = None is invalid")
case("study.sensitivity.answers_record", "sweep a str", lambda: SNS.answers_record("bad", "", {}),
     r"sweep = 'bad' is invalid")
RE = M("study.response")
case("study.response.InstrumentSpec", "gamma NaN", lambda: RE.InstrumentSpec(NAN, 1.0, 1.0, 1.0, [0.0] * 4), r"gamma")
case("study.response.ResponseModel", "kind unknown", lambda: RE.ResponseModel(kind="between"), r"kind")
case("study.response.ResponseModel.from_dict", "a list", lambda: RE.ResponseModel.from_dict([1]), r"model")
RS = M("study.resume")
case("study.resume.TrialStore", "manifest empty", lambda: RS.TrialStore(scratch("hrc-never-store"), {}), r"manifest")
case("study.resume.TrialStore.load", "key with a slash", lambda: _store().load("../x"), r"key")
case("study.resume.TrialStore.path", "key empty", lambda: _store().path(""), r"key")
case("study.resume.TrialStore.save", "record a list", lambda: _store().save("k", [1]), r"record")
case("study.resume.TrialStore.view", "prefix with a slash", lambda: _store().view("a/b"), r"prefix")
case("study.resume.count_kept", "folder a number", lambda: RS.count_kept(3), r"folder")
case("study.resume.describe", "fn not callable", lambda: RS.describe(3), r"\bfn\b")
case("study.resume.params_hash", "params a dict", lambda: RS.params_hash({}), r"params")
case("study.resume.trial_key", "condition C9", lambda: RS.trial_key(0, "C9"), r"condition")
case("study.resume.write_atomic", "text a number", lambda: RS.write_atomic(scratch("hrc-never.txt"), 3), r"text")
case("trial.loop.TrialLoop.result", "max_time NaN", lambda: _loop().result(NAN, 0.0), r"max_time")
case("trust.load_v_ref", "no such file", lambda: M("trust").load_v_ref("/nonexistent/v.json"), r"v\.json|path")
case("scene.viewer.hex_color", "rgb of two", lambda: M("scene.viewer").hex_color((0.1, 0.2)), r"rgb")
case("scene.viewer.start_server", "zmq_port a string", lambda: M("scene.viewer").start_server("6000"), r"zmq_port")

case("book.bench_direct.direct_split", "problem unknown", lambda: M("book.bench_direct").direct_split("lqr"), r"problem")
case("book.bench_direct.update_cost", "N a string", lambda: M("book.bench_direct").update_cost("15"), r"\bN\b")
case("book.bench_direct.update_ab", "N a string", lambda: M("book.bench_direct").update_ab("15"), r"\bN\b")


def _game():
    return PSN.Game("C1", scratch("hrc-never-game"), "anna", DEFAULT)


def _store():
    return RS.TrialStore(scratch("hrc-never-store"), {"n": 2})

# ---- hrc.figures.* (the plotting modules): a wrong data argument must be named, not fail inside matplotlib
FG = {m: M(f"figures.{m}") for m in ("cell", "conditions", "emotion", "human", "mpc", "overview", "paths", "study", "trust")}
case("figures.cell.draw_model", "view unknown", lambda: FG["cell"].draw_model(None, None, view="diagonal"), r"view|\bax\b|sim")
case("figures.cell.layout", "sim None", lambda: FG["cell"].layout(None), r"\bsim\b")
case("figures.cell.step_response", "t None", lambda: FG["cell"].step_response(None, None, None, ()), r"\bt\b")
case("figures.conditions.progress_panels", "results empty", lambda: FG["conditions"].progress_panels({}), r"results")
case("figures.conditions.velocity_and_trust", "results a list", lambda: FG["conditions"].velocity_and_trust([1]), r"results")
case("figures.conditions.face_timeline", "res None", lambda: FG["conditions"].face_timeline(None), r"\bres\b")
case("figures.emotion.fig7", "look of three", lambda: FG["emotion"].fig7((0.0, 0.0, 0.0)), r"look")
case("figures.emotion.rules_map", "L_S < 0", lambda: FG["emotion"].rules_map(-1.0), r"L_S")
case("figures.emotion.eyes_follow", "hands a list", lambda: FG["emotion"].eyes_follow([1]), r"hands")
case("figures.emotion.timeline", "log None", lambda: FG["emotion"].timeline(None, 0.15), r"\blog\b")
case("figures.human.hand_trace", "P None", lambda: FG["human"].hand_trace(np.zeros(3), None), r"\bP\b")
case("figures.human.rls_convergence", "theta None", lambda: FG["human"].rls_convergence(np.zeros(3), None, None), r"theta")
case("figures.human.forecast_errors", "errors a list", lambda: FG["human"].forecast_errors(np.zeros(3), [1]), r"errors")
case("figures.human.velocity_estimates", "estimates a list",
     lambda: FG["human"].velocity_estimates(np.zeros(3), np.zeros((3, 3)), [1]), r"estimates")
case("figures.human.forecast_snapshot", "P None",
     lambda: FG["human"].forecast_snapshot(np.zeros(3), None, [], 0, None, None, 1, 0.01), r"\bP\b")
case("figures.mpc.fig6", "r = 0", lambda: FG["mpc"].fig6(0), r"\br\b")
case("figures.mpc.closed_loop", "runs a list", lambda: FG["mpc"].closed_loop([1]), r"runs")
case("figures.mpc.plan", "res None", lambda: FG["mpc"].plan(None, 0.0, np.zeros(15), np.zeros(15)), r"\bres\b")
case("figures.mpc.comparison", "df None", lambda: FG["mpc"].comparison(None), r"\bdf\b")
case("figures.mpc.trust_plan", "res None", lambda: FG["mpc"].trust_plan(None, 0.55), r"\bres\b")
case("figures.overview.control_framework", "ax a string", lambda: FG["overview"].control_framework("ax"), r"\bax\b")
case("figures.paths.fig3", "library a list", lambda: FG["paths"].fig3([1]), r"library")
case("figures.paths.fig4", "density None", lambda: FG["paths"].fig4({}, None), r"density|library")
case("figures.paths.reach_profile", "density None", lambda: FG["paths"].reach_profile(None, path()), r"density")
case("figures.paths.exposure_plot", "density None", lambda: FG["paths"].exposure_plot({}, None), r"density|library")
case("figures.paths.tracking_summary", "log None", lambda: FG["paths"].tracking_summary(None), r"\blog\b")
case("figures.paths.fig5", "path None", lambda: FG["paths"].fig5(None, None, None), r"path|log_ref")
case("figures.paths.damping_plot", "sigmas a string", lambda: FG["paths"].damping_plot("abc", [0.1]), r"sigmas")
case("figures.paths.tracking_plot", "logs a list", lambda: FG["paths"].tracking_plot([1]), r"logs")
case("figures.study.fig12", "study_df None", lambda: FG["study"].fig12(None), r"study_df|\bdf\b")
case("figures.study.power_plot", "pc None", lambda: FG["study"].power_plot(None), r"\bpc\b")
case("figures.trust.replay_log", "participant a string", lambda: FG["trust"].replay_log("anna"), r"participant")
case("figures.trust.regions", "log None", lambda: FG["trust"].regions(None), r"\blog\b")
case("figures.trust.fig11", "log None", lambda: FG["trust"].fig11(None), r"\blog\b")
case("figures.trust.fig_v_ref", "samples a list", lambda: FG["trust"].fig_v_ref([1]), r"samples")
case("figures.trust.fig_identification", "err None", lambda: FG["trust"].fig_identification(None), r"\berr\b")
case("figures.study.condition_panels", "df None", lambda: FG["study"].condition_panels(None, [("v_avg", "v", None)]), r"\bdf\b")
case("figures.sensitivity.tornado", "design a str", lambda: M("figures.sensitivity").tornado("bad", pd.DataFrame()),
     r"design and outputs must be DataFrames")
case("figures.sensitivity.flip_map", "outputs of one row",
     lambda: M("figures.sensitivity").flip_map(_design(), pd.DataFrame({"decision|velocity|x": [1.0]})),
     r"design and outputs must be DataFrames with one row per point")

# ---- the trial's blocks (split from hrc/trial/loop.py in da0f0c5)
EV, SQ, SP, TK = M("trial.events"), M("trial.sequencer"), M("trial.speed"), M("trial.tracking")
case("trial.events.Events.add", "t NaN",
     lambda: EV.Events().add(NAN, "stop"), r"\bt\b")
case("trial.sequencer.initial_q", "params a dict", lambda: SQ.initial_q({}), r"params")
case("trial.sequencer.Sequencer", "params a dict", lambda: SQ.Sequencer(None, {}, False, EV.Events()), r"params|cell")
case("trial.sequencer.Sequencer.start_path", "T_avg a string",
     lambda: _sequencer().start_path("0.7", np.zeros(7)), r"T_avg")
case("trial.sequencer.Sequencer.gains", "N = 0",
     lambda: _sequencer().gains(0, 0.7), r"\bN\b")
case("trial.sequencer.Sequencer.tick", "v NaN",
     lambda: _sequencer().tick(np.zeros(7), NAN, False, 0.7, 0.0), r"\bv\b")
case("trial.speed.make_mpc", "condition C9",
     lambda: SP.make_mpc("C9", DEFAULT), r"condition")
case("trial.speed.WheelSpeed", "rng an int", lambda: SP.WheelSpeed(person(), None, 3, DEFAULT), r"rng")
case("trial.speed.WheelSpeed.decide", "line of two",
     lambda: SP.WheelSpeed(person(), None, rng(), DEFAULT).decide(_speed_inputs(line=np.zeros(2))), r"line")
case("trial.speed.MPCSpeed", "mpc_factory not callable",
     lambda: SP.MPCSpeed(M("conditions").C2, DEFAULT, EV.Events(), mpc_factory=3), r"mpc_factory")
case("trial.speed.MPCSpeed", "fail_rate 2",
     lambda: SP.MPCSpeed(M("conditions").C2, DEFAULT, EV.Events(), fail_rate=2.0, rng_fail=rng()), r"fail_rate")
case("trial.speed.MPCSpeed.decide", "x None (not the tick's SpeedInputs)",
     lambda: SP.MPCSpeed(M("conditions").C2, DEFAULT, EV.Events()).decide(None), r"\bx\b")
case("trial.speed.MPCSpeed.decide", "gains missing",
     lambda: SP.MPCSpeed(M("conditions").C2, DEFAULT, EV.Events()).decide(_speed_inputs()), r"gains")
case("trial.speed.PHRISpeed", "events None",
     lambda: SP.PHRISpeed(M("conditions").C2, DEFAULT, None), r"events")
case("trial.speed.TrustSpeed", "params a dict",
     lambda: SP.TrustSpeed(M("conditions").C3, {}, EV.Events()), r"params")
case("trial.speed.make_speed", "condition C9",
     lambda: SP.make_speed("C9", DEFAULT, participant=person(), hand=None, rng=rng(), events=EV.Events()), r"condition")
case("trial.tracking.HandTracker.forecast", "n = 0",
     lambda: _tracker().forecast(0, 10), r"\bn\b")
case("trial.tracking.HandTracker", "params a dict",
     lambda: TK.HandTracker({}, rng(), None, EV.Events()), r"params")
case("trial.tracking.HandTracker.tick", "p_true of two",
     lambda: _tracker().tick(0.0, np.zeros(2)), r"p_true")
case("trial.tracking.HandTracker.velocity_along", "line a string",
     lambda: _tracker().velocity_along("x"), r"line")


def _sequencer():
    return SQ.Sequencer(CE.CellSim(), DEFAULT, False, EV.Events())


def _tracker():
    return TK.HandTracker(DEFAULT, rng(), M("trial.faults").Faults(), EV.Events())


def _speed_inputs(line=None):
    """One tick's values for a speed source (no forecast, no gains: what the loop gives the wheel)."""
    line = np.ones(3) / np.sqrt(3) if line is None else line
    return SP.SpeedInputs(0.0, 0.0, 0.0, 0.0, 0.0, line, np.zeros(3), np.ones(3), 0, False, 0.8, 0.5, 0.5, None, None)

# ---- issue 31 / 30 (reliability round 2): hrc play's player, the class analysis, the kept trials
PLR = M("play.player")
case("play.player.gripper_clearance", "spot of two", lambda: PLR.gripper_clearance([0.7, 0.2], 0.1), r"\bspot\b")
case("play.player.assembly_spot", "params a dict", lambda: PLR.assembly_spot({}), r"params")
case("play.player.stop_reason", "loop an int", lambda: PLR.stop_reason(3), r"\bloop\b")
case("play.player.stop_episodes", "log a str", lambda: PLR.stop_episodes("log", pd.DataFrame()), r"\blog\b")
case("play.analysis.posthoc", "df a str", lambda: M("play.analysis").posthoc("bad", "v_avg"), r"\bdf\b")
case("play.classroom.partly_filled", "df a str", lambda: M("play.classroom").partly_filled("bad"), r"\bdf\b")
case("play.classroom.complete_row", "no such file", lambda: M("play.classroom").complete_row("nowhere.csv", {}), r"\bpath\b")
case("study.resume.fingerprint", "a list", lambda: M("study.resume").fingerprint([1]), r"manifest")
# new callables of this session's other issues whose first argument is already checked
case("book.bench_tick.loop_vs_physics", "condition unknown", lambda: M("book.bench_tick").loop_vs_physics("C9"), r"condition")
case("book.bench_tick.tick_levers", "condition unknown", lambda: M("book.bench_tick").tick_levers("C9"), r"condition")
case("book.bench_tick.side_by_side", "repeats 0", lambda: M("book.bench_tick").side_by_side(repeats=0), r"repeats")
case("book.booktools.chapter_number", "not NN_title", lambda: M("book.booktools").chapter_number("bad"), r"\bname\b")
case("book.booktools.cells_digest", "nb a str", lambda: M("book.booktools").cells_digest("bad"), r"\bnb\b")
case("study.constraint_effect.shadow_factory", "rows a str", lambda: M("study.constraint_effect").shadow_factory("bad"), r"rows")
case("study.constraint_effect.study_trials", "participants a str", lambda: M("study.constraint_effect").study_trials("bad"),
     r"participants")
case("study.constraint_effect.row_trial", "row a str", lambda: M("study.constraint_effect").row_trial("bad"), r"\brow\b")
case("study.constraint_effect.horizon_error", "ticks a str", lambda: M("study.constraint_effect").horizon_error("bad"), r"ticks")
case("figures.mpc.smoothness", "log a str", lambda: M("figures.mpc").smoothness("bad"), r"\blog\b")
case("figures.mpc.weighting_trials", "results empty", lambda: M("figures.mpc").weighting_trials({}), r"results")
case("nmpc.model.equal_effect_scale", "params a dict", lambda: M("nmpc.model").equal_effect_scale({}), r"params")
case("study.power.decision_classes", "study_df a str", lambda: M("study.power").decision_classes("bad"), r"study_df")
case("study.power.class_counts", "classes a str", lambda: M("study.power").class_counts("bad"), r"classes")
case("study.power.physics_effects", "study_df a str", lambda: M("study.power").physics_effects("bad"), r"df")
case("study.power.reproduction_report", "study_df a str", lambda: M("study.power").reproduction_report("bad"), r"study_df")
case("study.reproducibility.decisions", "study_df a str", lambda: M("study.reproducibility").decisions("bad"), r"study_df")
case("study.design.training_caps", "n_products a str", lambda: M("study.design").training_caps("bad"), r"n_products")
case("study.design.training_record", "block a str", lambda: M("study.design").training_record("bad"), r"\bblock\b")
case("trust.product_performance", "log a str", lambda: M("trust").product_performance("bad"), r"\blog\b")
case("trust.T_min_from_reports", "T_report a str", lambda: M("trust").T_min_from_reports("bad"), r"T_report")
# issue 27-31 callables that had no case (H9): the first argument of each, checked in the callable
case("book.booktools.exercise_numbers", "nb a str", lambda: M("book.booktools").exercise_numbers("bad", 3), r"\bnb\b")
case("book.booktools.plain_notebook", "name not NN_title", lambda: M("book.booktools").plain_notebook(nb(), "x"), r"\bname\b")
case("book.booktools.lab_edition", "edition unknown", lambda: M("book.booktools").lab_edition("bad", out_dir=scratch("lab")),
     r"\bedition\b")
case("study.calibration.realised_moments", "name unknown",
     lambda: M("study.calibration").realised_moments("mood", None, None, None, None, rng()), r"\bname\b")
case("study.constraint_effect.trial_with_shadow", "participant a str",
     lambda: M("study.constraint_effect").trial_with_shadow("bad", "C4", 0), r"participant")
case("study.constraint_effect.compare", "task a str", lambda: M("study.constraint_effect").compare("bad"), r"\btask\b")
case("study.constraint_effect.compare", "task a dict without params",
     lambda: M("study.constraint_effect").compare({"index": 0}), r"\btask\b.*study_trials")
case("study.constraint_effect.resolve", "tick a str", lambda: M("study.constraint_effect").resolve("bad", DEFAULT), r"\btick\b")
case("figures.conditions.constraint_timeline", "res a str",
     lambda: M("figures.conditions").constraint_timeline("bad", pd.DataFrame(), 0.5), r"\bres\b")
case("figures.conditions.constraint_moment", "res_T a str",
     lambda: M("figures.conditions").constraint_moment("bad", "bad", 0.5), r"res_T")
case("figures.trust.fig_training", "reports a str", lambda: M("figures.trust").fig_training("bad", (0.8, 0.1, 0.1)),
     r"reports")
case("params.PathSelectionParams.rows_for", "T_min a str", lambda: DEFAULT.paths.rows_for("0.55"), r"T_min")
case("params.PathSelectionParams.rows_for", "T_min NaN", lambda: DEFAULT.paths.rows_for(NAN), r"T_min")
case("study.response.draw_scores", "name unknown", lambda: M("study.response").draw_scores("mood", None, None, None, None, rng(), 10),
     r"\bname\b")
case("study.response.draw_scores", "model a list", lambda: M("study.response").draw_scores("trust", [1], None, None, None, rng(), 10),
     r"\bmodel\b")
case("study.response.null_features", "feat a str", lambda: M("study.response").null_features("bad", [], "participant_mean"),
     r"\bfeat\b")
case("trial.speed.constraint_state", "res a str", lambda: SP.constraint_state("bad", 0.5), r"\bres\b")
case("stats.decisions_batch", "Ys a str", lambda: S.decisions_batch("bad"), r"\bYs\b")
case("stats.decisions_batch", "Ys 2-D", lambda: S.decisions_batch(Y()), r"\bYs\b")
case("study.design.TrainingMPC", "caps a str", lambda: M("study.design").TrainingMPC("bad"), r"caps")
case("study.design.TrainingMPC", "caps lo > hi", lambda: M("study.design").TrainingMPC(((0.8, 0.2),)), r"caps")
case("study.design.training_block", "participant a str",
     lambda: M("study.design").training_block("bad", np.random.SeedSequence(0)), r"participant")
case("study.design.synthetic_training", "participant a str",
     lambda: M("study.design").synthetic_training("bad", np.random.SeedSequence(0)), r"participant")
case("study.design.trial_setup", "participant_index a str", lambda: M("study.design").trial_setup("bad", "C4"), r"participant_index")
case("trust.report_trust", "participant a str", lambda: T.report_trust("bad", [0.5], [0.5], rng()), r"participant")
case("trust.fit_profile", "reports a str", lambda: T.fit_profile("bad", [0.5], [0.5], [0.5]), r"reports")
case("book.bench_tick.pass_accuracy", "max_time a str", lambda: M("book.bench_tick").pass_accuracy("5"), r"max_time")
case("book.bench_tick.recorded_passes", "max_time negative", lambda: M("book.bench_tick").recorded_passes(-1.0), r"max_time")
case("rls.LinearKF", "dim_x a str", lambda: R.LinearKF("4", 3), r"dim_x")
case("rls.LinearKF", "dim_z = 0", lambda: R.LinearKF(4, 0), r"dim_z")
case("rls.LinearKF.update", "z of shape (3,)", lambda: R.LinearKF(4, 3).update(np.zeros(3)), r"\bz\b")
case("rls.LinearKF.update", "z with NaN", lambda: R.LinearKF(4, 3).update(np.full((3, 1), NAN)), r"\bz\b")
RP = M("study.reproducibility")
case("study.reproducibility.file_sha256", "no such file", lambda: RP.file_sha256("/nonexistent/x.csv"), r"\bpath\b")
case("study.reproducibility.provenance_path", "model_path an int", lambda: RP.provenance_path(3), r"model_path")
case("study.reproducibility.provenance", "command an int", lambda: RP.provenance(3, {}, {}), r"command")
case("study.reproducibility.provenance", "files a list", lambda: RP.provenance("hrc calibrate", {}, ["m.json"]), r"\bfiles\b")
case("study.reproducibility.write_provenance", "folder missing",
     lambda: RP.write_provenance("/nonexistent/dir/m.json", {}, {}), r"model_path")
case("study.reproducibility.load_provenance", "no such file", lambda: RP.load_provenance("/nonexistent/p.json"),
     r"no provenance at /nonexistent/p\.json")
case("study.reproducibility.provenance_line", "prov a str", lambda: RP.provenance_line("bad"), r"\bprov\b")
case("study.reproducibility.load_spread", "no such file", lambda: RP.load_spread("/nonexistent/s.json"),
     r"no measured spread at /nonexistent/s\.json")
case("study.reproducibility.tolerances", "spread a str", lambda: RP.tolerances("bad"), r"\bspread\b")
case("study.reproducibility.model_tolerances", "spread without calibration",
     lambda: RP.model_tolerances({"measures": {}}), r"\bspread\b.*calibration")
case("study.reproducibility.measure_columns", "df a str", lambda: RP.measure_columns("bad"), r"\bdf\b")
case("study.reproducibility.differences", "fresh a str", lambda: RP.differences("bad", table()), r"\bfresh\b")
case("study.reproducibility.different_decisions", "a a str", lambda: RP.different_decisions("bad", table()), r"\ba = ")
case("study.reproducibility.Comparison", "fresh a str", lambda: RP.Comparison("bad", table()), r"\bfresh\b")
case("study.reproducibility.compare_with_shipped", "fresh a str", lambda: RP.compare_with_shipped("bad"), r"\bfresh\b")
case("study.reproducibility.model_differences", "a a str", lambda: RP.model_differences("bad", {}), r"\ba = ")
case("study.reproducibility.perturbed_refits", "measures a str", lambda: RP.perturbed_refits("bad"), r"measures")
case("study.reproducibility.default_vs_shipped", "williams a str", lambda: RP.default_vs_shipped("bad", {}), r"williams")
case("study.reproducibility.measure", "args a str", lambda: RP.measure("bad"), r"\bargs\b")
case("study.reproducibility.main", "argv a str", lambda: RP.main("measure"), r"\bargv\b")

# ---- the CLI: every option of every subcommand (errors name the option; nothing runs before the check)
cli_case("trial", "--participant", ["trial", "--participant", "x", "--condition", "C2", "--out", "{out}"], r"--participant")
cli_case("trial", "--condition", ["trial", "--participant", 0, "--condition", "c2", "--out", "{out}"], r"--condition")
cli_case("trial", "--seed", ["trial", "--participant", 0, "--condition", "C2", "--seed", "-3", "--out", "{out}"], r"--seed")
cli_case("trial", "--population", ["trial", "--participant", 0, "--condition", "C2", "--population", 0, "--out", "{out}"],
         r"--population")
cli_case("trial", "--population-seed",
         ["trial", "--participant", 0, "--condition", "C2", "--population-seed", "1.5", "--out", "{out}"], r"--population-seed")
cli_case("trial", "--max-time", ["trial", "--participant", 0, "--condition", "C2", "--max-time", "nan", "--out", "{out}"],
         r"--max-time")
cli_case("trial", "--params", ["trial", "--participant", 0, "--condition", "C2", "--params", "/nonexistent/p.json",
                               "--out", "{out}"], r"--params")
cli_case("trial", "--html", ["trial", "--participant", 0, "--condition", "C2", "--html", "/nonexistent/dir/t.html",
                             "--out", "{out}"], r"--html")
cli_case("trial", "--out", ["trial", "--participant", 0, "--condition", "C2", "--out", " "], r"--out")
cli_case("trial", "--mpc-solver", ["trial", "--participant", 0, "--condition", "C2", "--mpc-solver", "ECOS", "--out", "{out}"],
         r"--mpc-solver.*must be one of CLARABEL")
cli_case("study", "--params", ["study", "--params", "/nonexistent/p.json", "--out", "{out}"], r"--params")
cli_case("study", "--mpc-solver", ["study", "--mpc-solver", "no-such-solver", "--out", "{out}"], r"--mpc-solver")
cli_case("calibrate", "--params", ["calibrate", "--params", "/nonexistent/p.json"], r"--params")
cli_case("calibrate", "--mpc-solver", ["calibrate", "--mpc-solver", "ECOS"], r"--mpc-solver")
cli_case("power", "--params", ["power", "--params", "/nonexistent/p.json", "--workers", "1", "--out", "{out}"], r"--params")
cli_case("power", "--mpc-solver", ["power", "--mpc-solver", "GUROBI", "--out", "{out}"], r"--mpc-solver")
cli_case("sensitivity", "--params", ["sensitivity", "--params", "/nonexistent/p.json", "--workers", "1", "--out", "{out}"],
         r"--params")
cli_case("sensitivity", "--mpc-solver", ["sensitivity", "--mpc-solver", "ECOS", "--out", "{out}"], r"--mpc-solver")
cli_case("study", "--out", ["study", "--participants", 2, "--out", ""], r"--out")
cli_case("study", "--participants", ["study", "--participants", "two", "--out", "{out}"], r"--participants")
cli_case("study", "--seed", ["study", "--seed", "-1", "--out", "{out}"], r"--seed")
cli_case("study", "--workers", ["study", "--workers", "many", "--out", "{out}"], r"--workers")
cli_case("study", "--max-time", ["study", "--max-time", "-1", "--out", "{out}"], r"--max-time")
cli_case("calibrate", "--participants", ["calibrate", "--participants", "0"], r"--participants")
cli_case("calibrate", "--seed", ["calibrate", "--seed", "x"], r"--seed")
cli_case("calibrate", "--workers", ["calibrate", "--workers", "0"], r"--workers")
cli_case("calibrate", "--model", ["calibrate", "--model", "/nonexistent/dir/m.json"], r"--model")
cli_case("calibrate", "--save-study", ["calibrate", "--save-study", "/nonexistent/dir/s.csv"], r"--save-study")
cli_case("calibrate", "--save-fixed", ["calibrate", "--save-fixed", "/nonexistent/dir/f.csv"], r"--save-fixed")
cli_case("figures", "--out", ["figures", "--out", ""], r"--out")
cli_case("fit-vref", "--v-ref", ["fit-vref", "--v-ref", "/nonexistent/dir/v.json"], r"--v-ref")
cli_case("fit-vref", "--seed", ["fit-vref", "--seed", "-1"], r"--seed")
cli_case("fit-vref", "--products", ["fit-vref", "--products", "0"], r"--products")
cli_case("fit-vref", "--harmonics", ["fit-vref", "--harmonics", "0"], r"--harmonics")
cli_case("power", "--ns", ["power", "--ns", "1,8", "--out", "{out}"], r"--ns")
cli_case("power", "--reps", ["power", "--reps", "0", "--out", "{out}"], r"--reps")
cli_case("power", "--participants-seed", ["power", "--participants-seed", "-1", "--out", "{out}"], r"--participants-seed")
cli_case("power", "--scheduler", ["power", "--scheduler", "not a url", "--out", "{out}"], r"--scheduler")
cli_case("power", "--workers", ["power", "--workers", "0", "--out", "{out}"], r"--workers")
cli_case("power", "--max-time", ["power", "--max-time", "0", "--out", "{out}"], r"--max-time")
cli_case("power", "--out", ["power", "--out", ""], r"--out")
_PLAY = ["play", "--condition", "C1", "--out", "{out}", "--name", "anna"]
cli_case("play", "--condition", ["play", "--condition", "C9", "--out", "{out}", "--name", "anna"], r"--condition")
cli_case("play", "--out", ["play", "--condition", "C1", "--out", "", "--name", "anna"], r"--out")
cli_case("play", "--name", ["play", "--condition", "C1", "--out", "{out}", "--name", "../anna"], r"--name")
cli_case("play", "--sequence", [*_PLAY, "--sequence", "C1-C1-C3-C4"], r"--sequence")
cli_case("play", "--port", [*_PLAY, "--port", "70000"], r"--port")
cli_case("play", "--seed", [*_PLAY, "--seed", "-1"], r"--seed")
cli_case("play", "--params", [*_PLAY, "--params", "/nonexistent/p.json"], r"--params")
cli_case("play", "--mpc-solver", [*_PLAY, "--mpc-solver", "ECOS"], r"--mpc-solver")
cli_case("play", "--assembly-time", [*_PLAY, "--assembly-time", "nan"], r"--assembly-time")
cli_case("play", "--time-scale", [*_PLAY, "--time-scale", "0"], r"--time-scale")
cli_case("analyze", "--out", ["analyze", "/nonexistent/class", "--out", ""], r"--out")
cli_case("analyze", "--alpha", ["analyze", str(Path(__file__).parent), "--alpha", "2"], r"--alpha")
_SENS = ["sensitivity", "--out", "{out}"]
cli_case("sensitivity", "--factors", [*_SENS, "--factors", "v_phys,warp_drive"], r"--factors 'v_phys,warp_drive' is invalid")
cli_case("sensitivity", "--trajectories", [*_SENS, "--trajectories", "1"], r"--trajectories")
cli_case("sensitivity", "--participants", [*_SENS, "--participants", "3"], r"--participants")
cli_case("sensitivity", "--seed", [*_SENS, "--seed", "-1"], r"--seed")
cli_case("sensitivity", "--scheduler", [*_SENS, "--scheduler", "not a url"], r"--scheduler")
cli_case("sensitivity", "--workers", [*_SENS, "--workers", "0"], r"--workers")
cli_case("sensitivity", "--max-time", [*_SENS, "--max-time", "nan"], r"--max-time")
cli_case("sensitivity", "--answer-draws", [*_SENS, "--answer-draws", "1"], r"--answer-draws")
cli_case("sensitivity", "--no-answer-sweep", [*_SENS, "--no-answer-sweep=yes"], r"--no-answer-sweep")
cli_case("sensitivity", "--answers-only", [*_SENS, "--answers-only", "--no-answer-sweep"],
         r"--answers-only is invalid with --no-answer-sweep")
cli_case("sensitivity", "--save", [*_SENS, "--save", "/nonexistent/dir/s.json"], r"--save")
cli_case("sensitivity", "--out", ["sensitivity", "--out", ""], r"--out")


# --------------------------------------------------------------------------- the tests
def _params():
    out = []
    for _target, cid, fn, exc, pattern, pending in CASES:
        marks = [pytest.mark.xfail(strict=True, reason=f"pending: {pending}")] if pending else []
        out.append(pytest.param(fn, exc, pattern, id=cid, marks=marks))
    return out


def test_every_public_callable_has_a_bad_input_case():
    covered = {c[0] for c in CASES}
    missing = [t for t in public_callables() if t not in covered and t not in EXEMPT]
    assert not missing, f"public callables without a bad-input case in tests/test_boundary.py: {missing}"


def test_every_cli_option_has_a_bad_input_case():
    covered = {c[0] for c in CASES}
    missing = [t for t in cli_options() if t not in covered]
    assert not missing, f"CLI options without a bad-input case in tests/test_boundary.py: {missing}"


def test_table_names_only_real_targets_and_ids_are_unique():
    real = set(public_callables()) | set(cli_options())
    assert not [c[0] for c in CASES if c[0] not in real], "cases for callables or options that do not exist"
    assert not [t for t in EXEMPT if t not in real], "exemptions for callables that do not exist"
    ids = [c[1] for c in CASES]
    assert len(ids) == len(set(ids))


def test_the_enumeration_finds_what_it_must():
    # a second method: names read off the source with ast, for two modules
    import ast

    for mod in ("progress", "emotion"):
        tree = ast.parse(inspect.getsource(M(mod)))
        names = {f"{mod}.{n.name}" for n in tree.body if isinstance(n, ast.FunctionDef) and not n.name.startswith("_")
                 and n.args.args}
        assert names <= set(public_callables())
    assert "trust.TrustState.update" in public_callables() and "human.HandModel" in public_callables()
    assert "cli study --workers" in cli_options() and "cli power --scheduler" in cli_options()


@pytest.mark.parametrize("fn, exc, pattern", _params())
def test_bad_input_at_the_boundary(fn, exc, pattern, tmp_path, monkeypatch):
    from test_bad_input import CURRENT_OUT

    out = tmp_path / "out"
    monkeypatch.setitem(CURRENT_OUT, "out", out)
    with pytest.raises(exc, match=pattern) as info:
        fn()
    assert "Traceback" not in str(info.value)
    assert not out.exists()


def test_numpy_scalars_are_accepted_where_python_numbers_are():
    """The other side of the table: numpy scalars pass the same checks and give the same numbers
    (worked out by hand where the formula is one line)."""
    E, PS, T, PR, H = M("emotion"), M("path_selection"), M("trust"), M("progress"), M("human")
    assert E.efficiency_index(np.float32(0.75), np.float64(0.25)) == 0.5           # I_E = S_R - S_H
    assert E.expression(np.float64(0.1), 0.0, np.float32(0.15)) == "worried"       # I_S <= L_S
    assert PS.path_kind(np.float64(0.9)) == PS.path_kind(0.9) == "efficient"
    assert PS.path_kind(np.float32(0.3)) == "safe"
    assert T.trust_step(np.float64(0.5), 1.0, 1.0, np.float32(0.5), np.float64(0.25), np.int64(0)) == 0.5
    st = T.TrustState(DEFAULT, np.float32(0.5), np.float64(0.25), np.float64(0.25), T0=np.float64(0.5))
    assert (st.a, st.b, st.c, st.T) == (0.5, 0.25, 0.25, 0.5)
    assert PR.fig6_profile(np.int64(1), np.int32(1), np.int64(3))[1][-1] == 1.0    # r = 1: one product = 2 paths, S_R = 1
    assert H.min_jerk(np.float64(0.5)) == 0.5                                      # 10/8 - 15/16 + 6/32
    assert M("paths").CubicPath(POIS, knot_spacing=np.float32(0.002)).length == pytest.approx(path().length)
    for bad in (True, "0.5", None):
        with pytest.raises(ValueError):
            E.efficiency_index(bad, 0.0)
