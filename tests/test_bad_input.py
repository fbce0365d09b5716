"""Bad input across the public API and the CLI: one table, each case must raise a clear error
that names the offending argument (``ValueError`` from the library; for the CLI a non-zero exit
with the option named on stderr), and a failing CLI command leaves no half-written output."""
from __future__ import annotations

import contextlib
import dataclasses as dc
import io
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hrc import __main__ as cli
from hrc import emotion, human, paths, stats
from hrc import params as P
from hrc.study import design as study
from hrc.study import questionnaires
from hrc.trial import loop as trial

NAN, INF = math.nan, math.inf
PERSON = human.population(1, seed=0)[0]
GOOD_POIS = [[0.6, 0.3, 0.0], [0.55, 0.5, 0.05], [0.45, 0.7, 0.0]]


class CLIFailed(Exception):
    """A CLI command that exited non-zero: the exception text is its stderr plus exit message."""


CURRENT_OUT: dict = {"out": None}
"""The --out folder substituted for "{out}" in the CLI cases (set per test)."""


def run_cli(argv) -> None:
    """Run ``python -m hrc <argv>`` in-process; raise CLIFailed(stderr) on a non-zero exit."""
    argv = [str(CURRENT_OUT["out"]) if a == "{out}" else a for a in argv]
    err = io.StringIO()
    code = 0
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main([str(a) for a in argv])
        except SystemExit as exc:
            code = exc.code
            if isinstance(code, str):     # SystemExit("error: ...") prints the message itself
                err.write(code)
                code = 1
    if code:
        raise CLIFailed(err.getvalue())


def tidy(n=3, dv="v_avg", rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    rows = [{"participant": i, "condition": c, dv: float(rng.normal())} for i in range(n) for c in stats.CONDITIONS]
    return pd.DataFrame(rows)


def tidy_additive(n=4):
    """Scores = participant effect + condition effect, exactly: no error term."""
    rows = [{"participant": i, "condition": c, "v_avg": float(i) + 0.1 * j}
            for i in range(n) for j, c in enumerate(stats.CONDITIONS)]
    return pd.DataFrame(rows)


def _kin():
    from hrc import kinematics

    return kinematics


def _rls():
    from hrc import rls

    return rls


def _progress():
    from hrc import progress

    return progress


def _trust():
    from hrc import trust

    return trust


def _mpc(**kw):
    from hrc.nmpc import problems as nmpc

    return nmpc.PHRIMPC(P.DEFAULT, **kw)


def _nan_table():
    df = tidy()
    df.loc[2, "v_avg"] = NAN
    return df


def _dup_table():
    df = tidy()
    return pd.concat([df, df.iloc[[0]]], ignore_index=True)


def _unknown_condition():
    df = tidy()
    df.loc[0, "condition"] = "C9"
    return df


# id, callable, exception type, regex the message must match (names the argument)
CASES = [
    # --- parameters (hrc.params)
    ("params: N_p = 0", lambda: P.TaskParams(N_p=0), ValueError, r"TaskParams\.N_p"),
    ("params: Ts_clik < 0", lambda: P.ControlParams(Ts_clik=-0.01), ValueError, r"ControlParams\.Ts_clik"),
    ("params: v_phys NaN", lambda: P.ControlParams(v_phys=NAN), ValueError, r"ControlParams\.v_phys"),
    ("params: L_S = 0", lambda: P.EmotionParams(L_S=0.0), ValueError, r"EmotionParams\.L_S"),
    ("params: T_min > T_bar", lambda: P.MPCParams(T_min=2.0), ValueError, r"MPCParams\.T_min"),
    ("params: horizon N = 0", lambda: P.MPCParams(N=0), ValueError, r"MPCParams\.N"),
    ("params: backend unknown", lambda: P.MPCParams(backend="gpu"), ValueError, r"MPCParams\.backend"),
    ("params: mocap dropout = 1", lambda: P.MocapParams(dropout=1.0), ValueError, r"MocapParams\.dropout"),
    ("params: mocap noise < 0", lambda: P.MocapParams(noise=-1.0), ValueError, r"MocapParams\.noise"),
    ("params: group of wrong type", lambda: P.Params(task=3), ValueError, r"Params\.task"),
    # --- paths (hrc.paths)
    ("paths: one POI", lambda: paths.CubicPath([[0.0, 0.0, 0.0]]), ValueError, r"pois"),
    ("paths: POIs with NaN", lambda: paths.CubicPath([[0, 0, 0], [NAN, 1, 0]]), ValueError, r"pois"),
    ("paths: 2-D POIs", lambda: paths.CubicPath([[0, 0], [1, 1], [2, 0]]), ValueError, r"pois"),
    ("paths: repeated POI", lambda: paths.CubicPath([GOOD_POIS[0], GOOD_POIS[0], GOOD_POIS[2]]), ValueError, r"pois"),
    ("paths: knot_spacing = 0", lambda: paths.CubicPath(GOOD_POIS, knot_spacing=0.0), ValueError, r"knot_spacing"),
    ("paths: position(NaN)", lambda: paths.CubicPath(GOOD_POIS).position(NAN), ValueError, r"\bs\b"),
    ("paths: project a 2-vector", lambda: paths.CubicPath(GOOD_POIS).project([1.0, 2.0]), ValueError, r"\bx\b"),
    ("paths: HandDensity radius < 0", lambda: paths.HandDensity(np.zeros((20, 3)), radius=-1.0), ValueError, r"radius"),
    ("paths: library(params={})", lambda: paths.library({}), ValueError, r"params"),
    # --- participants (hrc.human)
    ("human: attention = 0", lambda: dc.replace(PERSON, attention=0.0), ValueError, r"Participant\.attention"),
    ("human: a >= 1", lambda: dc.replace(PERSON, a=1.2), ValueError, r"Participant\.a\b"),
    ("human: wheel_style unknown", lambda: dc.replace(PERSON, wheel_style="lazy"), ValueError, r"wheel_style"),
    ("human: assembly_time inf", lambda: dc.replace(PERSON, assembly_time=INF), ValueError, r"assembly_time"),
    ("human: population n = -1", lambda: human.population(-1, 0), ValueError, r"\bn\b"),
    ("human: population seed = -1", lambda: human.population(3, -1), ValueError, r"seed"),
    ("human: sample with an int rng", lambda: human.sample_participant(1, 0), ValueError, r"rng"),
    ("human: Human of a string", lambda: human.Human("anna", P.DEFAULT, np.random.default_rng(0)), ValueError,
     r"participant"),
    ("human: mocap NaN position", lambda: human.Mocap(P.DEFAULT.mocap, np.random.default_rng(0)).measure([NAN] * 3),
     ValueError, r"\bp\b"),
    # --- study arguments (hrc.study.design.run_study): all validated before any trial runs
    ("study: n_participants = 1", lambda: study.run_study(n_participants=1), ValueError, r"n_participants"),
    ("study: n_participants float", lambda: study.run_study(n_participants=2.5), ValueError, r"n_participants"),
    ("study: seed = -1", lambda: study.run_study(n_participants=2, seed=-1), ValueError, r"seed"),
    ("study: workers = 0", lambda: study.run_study(n_participants=2, workers=0), ValueError, r"workers"),
    ("study: executor without submit", lambda: study.run_study(n_participants=2, executor=object()), ValueError,
     r"executor"),
    ("study: params a dict", lambda: study.run_study(n_participants=2, params={}), ValueError, r"params"),
    # --- stats inputs (hrc.stats)
    ("stats: not a DataFrame", lambda: stats.rm_anova([[1, 2]], "v_avg"), ValueError, r"\bdf\b"),
    ("stats: missing measure column", lambda: stats.rm_anova(tidy(), "trust_jian"), ValueError, r"trust_jian"),
    ("stats: NaN in measure", lambda: stats.rm_anova(_nan_table(), "v_avg"), ValueError, r"v_avg.*NaN"),
    ("stats: duplicated row", lambda: stats.rm_anova(_dup_table(), "v_avg"), ValueError, r"unbalanced"),
    ("stats: unknown condition", lambda: stats.rm_anova(_unknown_condition(), "v_avg"), ValueError, r"condition.*C9"),
    ("stats: one participant", lambda: stats.rm_anova(tidy(n=1), "v_avg"), ValueError, r"participants"),
    # --- trial arguments (hrc.trial.loop)
    ("trial: unknown condition", lambda: trial.run_trial(PERSON, "no-such-condition", 0), ValueError, r"condition"),
    ("trial: seed = -1", lambda: trial.run_trial(PERSON, "C2", -1), ValueError, r"seed"),
    ("trial: max_time = 0", lambda: trial.run_trial(PERSON, "C2", 0, max_time=0.0), ValueError, r"max_time"),
    ("trial: params a dict", lambda: trial.run_trial(PERSON, "C2", 0, params={"N": 3}), ValueError, r"params"),
    ("trial: Faults nan_rate = 2", lambda: trial.Faults(nan_rate=2.0), ValueError, r"nan_rate"),
    ("trial: Faults qdot_scale inf", lambda: trial.Faults(qdot_scale=INF), ValueError, r"qdot_scale"),
    ("trial: Faults blackout < 0", lambda: trial.Faults(blackout=(0.0, -1.0)), ValueError, r"blackout"),
    ("emotion: L_S < 0", lambda: emotion.expression(0.1, 0.0, L_S=-1.0), ValueError, r"L_S"),
    # --- found by probing the public API (third session): type, range and degenerate-data rules
    ("params: a string for a number", lambda: P.ControlParams(v_phys="0.3"), ValueError, r"v_phys = '0.3'.*number"),
    ("params: None for a number", lambda: P.EmotionParams(L_S=None), ValueError, r"L_S = None.*number"),
    ("params: a bool for a count", lambda: P.TaskParams(N_p=True), ValueError, r"N_p = True"),
    ("trial: max_time below one tick",
     lambda: trial.run_trial(human.population(1, 0)[0], "C2", 0, max_time=0.004), ValueError, r"max_time.*Ts_clik"),
    ("trial: participant a string", lambda: trial.run_trial("anna", "C2", 0), ValueError, r"participant = 'anna'"),
    ("trial: faults a dict", lambda: trial.run_trial(human.population(1, 0)[0], "C2", 0, faults={"dropout": 0.5}),
     ValueError, r"faults = .*Faults"),
    ("trial: Faults T0 = 5", lambda: trial.Faults(T0=5.0), ValueError, r"T0 = 5.0.*\[0, 1\]"),
    ("trial: Faults blackout NaN", lambda: trial.Faults(blackout=(NAN, 1.0)), ValueError, r"blackout"),
    ("stats: additive table (no error variance)",
     lambda: stats.rm_anova(tidy_additive(), "v_avg"), ValueError, r"no error variance"),
    ("stats: decisions_numpy with NaN", lambda: stats.decisions_numpy(np.full((5, 4), NAN)), ValueError, r"NaN"),
    ("stats: decisions_numpy constant", lambda: stats.decisions_numpy(np.ones((5, 4))), ValueError,
     r"no error variance"),
    ("trust: identify from constant data", lambda: _trust().identify([0.7] * 8, [0.6] * 8, [0.6] * 8), ValueError,
     r"not identifiable"),
    ("kinematics: pinv_qdot with a NaN xdot", lambda: _kin().pinv_qdot(np.eye(6, 7), [NAN] * 6), ValueError, r"xdot"),
    ("kinematics: dls_qdot with a 5-vector", lambda: _kin().dls_qdot(np.eye(6, 7), np.ones(5), 0.05), ValueError,
     r"xdot has shape"),
    ("kinematics: solve_ik at a NaN point", lambda: _kin().solve_ik([NAN, 0.3, 0.0]), ValueError, r"p = .*finite"),
    ("kinematics: solve_ik iters = 0", lambda: _kin().solve_ik([0.6, 0.3, 0.0], iters=0), ValueError, r"iters"),
    ("kinematics: step of zero duration", lambda: _kin().KinematicCell().step(np.zeros(7), 0.0), ValueError,
     r"duration"),
    ("rls: constant-velocity forecast N = -2", lambda: _rls().constant_velocity_forecast(np.zeros(3), np.zeros(3), -2, 0.1),
     ValueError, r"N = -2"),
    ("progress: forecast on a NaN line", lambda: _progress().human_progress_forecast(
        np.zeros((3, 3)), [NAN, 0, 0], [1, 0, 0], 0, 2), ValueError, r"p_start"),
    ("stats: alpha = 2", lambda: stats.rm_anova(tidy(5), "v_avg", alpha=2.0), ValueError, r"alpha"),
    ("stats: eta2p from a negative F", lambda: stats.eta2p_from_F(-1.0, 3, 15), ValueError, r"F = -1.0"),
    ("trust: report off its scale", lambda: _trust().report_to_unit(150), ValueError, r"report = 150"),
    ("trust: scale with hi <= lo", lambda: _trust().unit_to_report(0.5, (10, 0)), ValueError, r"scale"),
    ("study: score a scalar", lambda: questionnaires.QUESTIONNAIRES["trust"].score(3), ValueError, r"12 items"),
    ("study: model not a response model", lambda: study.run_study(2, model={}), ValueError, r"model is invalid"),
    ("nmpc: unknown cvxpy solver", lambda: _mpc(backend="cvxpy", solver="FOO"), ValueError, r"solver = 'FOO'"),
    ("nmpc: a solver not installed", lambda: _mpc(backend="direct", solver="ECOS"), ValueError,
     r"solver = 'ECOS' is invalid: must be one of CLARABEL"),
    # --- CLI (python -m hrc ...): argparse / cmd_* errors, exit code != 0, option named on stderr
    ("cli: trial --condition C9",
     lambda: run_cli(["trial", "--participant", 0, "--condition", "C9", "--out", "{out}"]), CLIFailed, r"--condition"),
    ("cli: trial --participant -1",
     lambda: run_cli(["trial", "--participant", -1, "--condition", "C2", "--out", "{out}"]), CLIFailed,
     r"--participant"),
    ("cli: trial --seed abc",
     lambda: run_cli(["trial", "--participant", 0, "--condition", "C2", "--seed", "abc", "--out", "{out}"]),
     CLIFailed, r"--seed"),
    ("cli: trial without --out", lambda: run_cli(["trial", "--participant", 0, "--condition", "C2"]), CLIFailed,
     r"--out"),
    ("cli: study --participants 1", lambda: run_cli(["study", "--participants", 1, "--out", "{out}"]), CLIFailed,
     r"--participants"),
    ("cli: study --workers 0", lambda: run_cli(["study", "--workers", 0, "--out", "{out}"]), CLIFailed, r"--workers"),
    ("cli: unknown command", lambda: run_cli(["fly", "--out", "{out}"]), CLIFailed, r"command|fly"),
    ("cli: study --workers -1", lambda: run_cli(["study", "--workers", -1, "--out", "{out}"]), CLIFailed,
     r"--workers must be >= 1"),
    ("cli: trial --participant beyond the population",
     lambda: run_cli(["trial", "--participant", 20, "--condition", "C2", "--out", "{out}"]), CLIFailed,
     r"--participant 20 is invalid: the population has --population 20"),
    ("cli: calibrate --participants 1", lambda: run_cli(["calibrate", "--participants", 1]), CLIFailed,
     r"--participants must be >= 2"),
]

# Cases that expose a defect in a module (see the report): kept, expected to fail until fixed.
DEFECTS: dict = {}  # case id -> defect, for cases pinned as strict xfail (none open)


def _param(case):
    marks = [pytest.mark.xfail(strict=True, reason=DEFECTS[case[0]])] if case[0] in DEFECTS else []
    return pytest.param(*case, id=case[0], marks=marks)


def test_table_has_at_least_30_cases():
    assert len(CASES) >= 30
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("name, fn, exc, pattern", [_param(c) for c in CASES])
def test_bad_input(name, fn, exc, pattern, tmp_path, monkeypatch):
    out = tmp_path / "out"
    monkeypatch.setitem(CURRENT_OUT, "out", out)
    with pytest.raises(exc, match=pattern) as info:
        fn()
    msg = str(info.value)
    assert "Traceback" not in msg
    # nothing written: neither the output folder nor a staging folder beside it
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- atomic outputs
def test_atomic_dir_failure_leaves_no_output(tmp_path):
    out = tmp_path / "res"
    with pytest.raises(RuntimeError):
        with cli.atomic_dir(out) as stage:
            (stage / "log.csv").write_text("t,v\n0,0\n")
            raise RuntimeError("disk full halfway")
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_atomic_dir_failure_leaves_existing_output_unchanged(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    (out / "log.csv").write_text("old\n")
    with pytest.raises(RuntimeError):
        with cli.atomic_dir(out) as stage:
            (stage / "log.csv").write_text("new, half")
            raise RuntimeError("crash")
    assert [p.name for p in out.iterdir()] == ["log.csv"]
    assert (out / "log.csv").read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


def test_cli_trial_failing_while_writing_leaves_out_absent(tmp_path, monkeypatch):
    # A real (short) trial through the CLI; the measures file fails to serialise after log.csv
    # was staged: --out must not appear and the staging folder must be gone.
    real = trial.run_trial
    monkeypatch.setattr(trial, "run_trial", lambda *a, **k: real(*a, **{**k, "max_time": 0.3}))

    def broken_json(obj, path):
        raise ValueError("measures = <...> is invalid: cannot serialise (injected)")

    monkeypatch.setattr(cli, "_json", broken_json)
    out = tmp_path / "run"
    with pytest.raises(CLIFailed, match="measures"):
        run_cli(["trial", "--participant", 0, "--condition", "C2", "--out", out])
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


def test_cli_trial_success_writes_all_files(tmp_path, monkeypatch):
    real = trial.run_trial
    monkeypatch.setattr(trial, "run_trial", lambda *a, **k: real(*a, **{**k, "max_time": 0.3}))
    out = tmp_path / "run"
    run_cli(["trial", "--participant", 0, "--condition", "C2", "--out", out])
    assert sorted(p.name for p in out.iterdir()) == ["log.csv", "measures.json", "params.json", "run.json"]
    assert len(pd.read_csv(out / "log.csv")) == 30
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_cli_out_that_is_a_file_fails_before_any_work(tmp_path, monkeypatch):
    """--out naming an existing file (or a path under one): a one-line error, and no trial is run."""
    calls = []
    monkeypatch.setattr(trial, "run_trial", lambda *a, **k: calls.append(a))
    afile = tmp_path / "afile"
    afile.write_text("keep me")
    for out in (afile, afile / "sub"):
        with pytest.raises(CLIFailed, match="exists and is not a folder"):
            run_cli(["trial", "--participant", 0, "--condition", "C2", "--out", out])
    assert calls == [] and afile.read_text() == "keep me"


def test_cli_calibrate_bad_path_fails_before_the_physics(tmp_path, monkeypatch):
    from hrc.study import design as study

    calls = []
    monkeypatch.setattr(study, "run_study", lambda *a, **k: calls.append(a))
    for extra in (["--model", tmp_path / "no" / "m.json"], ["--model", tmp_path / "m.json", "--save-study", tmp_path]):
        with pytest.raises(CLIFailed, match="must be a file in an existing folder"):
            run_cli(["calibrate", "--participants", 2, *extra])
    assert calls == [] and list(tmp_path.iterdir()) == []


def test_cli_subprocess_bad_condition(tmp_path):
    out = tmp_path / "o"
    proc = subprocess.run([sys.executable, "-m", "hrc", "trial", "--participant", "0", "--condition", "C9",
                           "--out", str(out)], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).resolve().parent.parent)
    assert proc.returncode == 2
    assert "--condition" in proc.stderr and "C9" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()
