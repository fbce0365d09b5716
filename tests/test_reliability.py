"""Reliability at the whole boundary (issue 19): resources bounded, output paths checked before any
work, every public argument checked whole (domain, type, bools and numpy scalars)."""
from __future__ import annotations

import logging
import os

import numpy as np
import pytest
from test_bad_input import CLIFailed, run_cli, tidy

from hrc import __main__ as cli
from hrc import _checks, human, paths, stats, trust
from hrc.nmpc import problems as nmpc
from hrc.params import DEFAULT
from hrc.study import design as study
from hrc.study import power, response
from hrc.trial import loop as trial

POIS = [[0.6, 0.3, 0.0], [0.55, 0.5, 0.05], [0.45, 0.7, 0.0]]
PERSON = human.population(1, seed=0)[0]


class _Stop(Exception):
    pass


# ----------------------------------------------------------------------------- resources
def test_workers_capped_at_the_cores(caplog):
    cap = max(2, os.cpu_count() or 1)
    with caplog.at_level(logging.WARNING, logger="hrc"):
        assert _checks.workers(10 ** 6) == cap
    assert "clamped" in caplog.text
    assert _checks.workers(2) == 2 and _checks.workers(np.int64(1)) == 1
    for bad in (0, True, 2.0, "4"):
        with pytest.raises(ValueError, match="workers"):
            _checks.workers(bad)


def test_run_study_never_forks_more_than_the_cap(monkeypatch):
    seen = {}

    class Pool:
        def __init__(self, max_workers, **kw):
            seen["max_workers"] = max_workers
            raise _Stop

    monkeypatch.setattr(study.cf, "ProcessPoolExecutor", Pool)
    with pytest.raises(_Stop):
        study.run_study(2, 0, workers=10 ** 6, progress=False)
    assert seen["max_workers"] == max(2, os.cpu_count() or 1)


def test_population_member_is_bit_identical_and_population_bounded():
    pop = human.population(25, 11)
    for i in (0, 7, 24):
        assert human.population_member(i, 25, 11) == pop[i]
    assert human.population_member(3, 10 ** 6, 0) == human.population(4, 0)[3]   # spawn order, not n
    with pytest.raises(ValueError, match="MAX_POPULATION"):
        human.population(10 ** 12, 0)
    with pytest.raises(ValueError, match="index"):
        human.population_member(5, 5, 0)


def test_cli_trial_draws_only_its_participant(monkeypatch, tmp_path):
    got = {}

    def no_population(*a, **k):
        raise AssertionError("hrc trial built the whole population")

    def fake_trial(participant, *a, **k):
        got["p"] = participant
        raise _Stop

    monkeypatch.setattr(human, "population", no_population)
    monkeypatch.setattr(trial, "run_trial", fake_trial)
    with pytest.raises(_Stop):
        cli.main(["trial", "--participant", "3", "--population", "500000", "--condition", "C1",
                  "--out", str(tmp_path / "t")])
    monkeypatch.undo()
    assert got["p"] == human.population(4, 0)[3]


def test_cli_population_bounded(tmp_path):
    with pytest.raises(CLIFailed, match="--population"):
        run_cli(["trial", "--participant", "0", "--population", str(10 ** 12), "--condition", "C1",
                 "--out", str(tmp_path / "t")])


def test_tiny_knot_spacing_refused_quickly():
    with pytest.raises(ValueError, match="knot_spacing.*MAX_KNOTS"):
        paths.CubicPath(POIS, knot_spacing=1e-9)
    for bad in (True, "0.002", 0.0):
        with pytest.raises(ValueError, match="knot_spacing"):
            paths.CubicPath(POIS, knot_spacing=bad)
    assert paths.CubicPath(POIS).length == paths.CubicPath(POIS, knot_spacing=0.002).length


# ----------------------------------------------------------------------------- output paths
def test_cli_empty_out_refused(tmp_path):
    for cmd in (["trial", "--participant", "0", "--condition", "C1"], ["study"], ["figures"]):
        with pytest.raises(CLIFailed, match="--out"):
            run_cli([*cmd, "--out", ""])


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_cli_unwritable_out_refused_before_any_work(monkeypatch):
    def no_trial(*a, **k):
        raise AssertionError("the trial ran before --out was checked")

    monkeypatch.setattr(trial, "run_trial", no_trial)
    with pytest.raises(CLIFailed, match=r"--out /proc/hrc-no/out is invalid: cannot write in /proc"):
        run_cli(["trial", "--participant", "0", "--condition", "C1", "--out", "/proc/hrc-no/out"])


# ----------------------------------------------------------------------------- arguments checked whole
def test_gain_vector_checks_pause_like_pause_left():
    with pytest.raises(ValueError, match="pause = -1"):
        nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=-1.0)
    with pytest.raises(ValueError, match="N ="):
        nmpc.gain_vector(0.8, 0.2, DEFAULT, N=True)
    with pytest.raises(ValueError, match="params"):
        nmpc.gain_vector(0.8, 0.2, {"mpc": {}})
    np.testing.assert_array_equal(nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=np.float64(1.0)),
                                  nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=1.0))


@pytest.mark.parametrize("abc", [(-0.5, 0.1, 0.1), (1.0, 0.0, 0.0), (0.5, -0.1, 0.1), (0.5, 0.1, True),
                                 (0.5, "0.1", 0.1)])
def test_trust_step_refuses_what_trust_state_refuses(abc):
    with pytest.raises(ValueError):
        trust.TrustState(DEFAULT, *abc)
    with pytest.raises(ValueError):
        trust.trust_step(0.5, 0.5, 0.5, *abc)
    with pytest.raises(ValueError):
        trust.simulate_reports(abc, 5, np.random.default_rng(0))


def test_trust_step_accepts_numpy_scalars():
    assert trust.trust_step(0.8, 0.5, 1.0, np.float32(0.5), np.float64(0.1), np.int64(0)) == pytest.approx(0.45)


def test_nan_T0_refused():
    with pytest.raises(ValueError, match="T0"):
        trust.TrustState(DEFAULT, T0=float("nan"))
    with pytest.raises(ValueError, match="T0"):
        trust.simulate_reports((0.7, 0.2, 0.1), 5, np.random.default_rng(0), T0=float("nan"))


def test_identify_refuses_reports_on_a_0_100_slider():
    d = trust.simulate_reports((0.7, 0.2, 0.1), 20, np.random.default_rng(1))
    with pytest.raises(ValueError, match="report_to_unit"):
        trust.identify(d.report, d.P_R, d.P_H)
    trust.identify(d.T_report, d.P_R, d.P_H)          # the same reports mapped: fine


@pytest.mark.parametrize("alpha", [2, 0, 1, -0.1, True, "0.05", float("nan")])
def test_alpha_checked_everywhere(alpha):
    df = tidy(4)
    Y = df.pivot(index="participant", columns="condition", values="v_avg").to_numpy()
    for call in (lambda: stats.rm_anova(df, "v_avg", alpha=alpha), lambda: stats.posthoc(df, "v_avg", alpha=alpha),
                 lambda: stats.decisions_numpy(Y, alpha), lambda: power.fast_decision(Y, alpha),
                 lambda: stats.anova_table(df, {"v": "v_avg"}, alpha=alpha)):
        with pytest.raises(ValueError, match="alpha"):
            call()


def test_numpy_float_alpha_accepted():
    df = tidy(4)
    a = stats.rm_anova(df, "v_avg", alpha=np.float32(0.05))
    assert a["significant"] == stats.rm_anova(df, "v_avg", alpha=0.05)["significant"]


# ----------------------------------------------------------------------------- types
def test_params_as_dict():
    with pytest.raises(ValueError, match="params"):
        trial.run_trial(PERSON, "C1", 0, params={"mpc": {}})
    with pytest.raises(ValueError, match="params"):
        human.population(2, 0, params={})
    with pytest.raises(ValueError, match="params"):
        trust.TrustState({})
    with pytest.raises(ValueError, match="params = .*Params.from_dict"):
        study.run_study(2, 0, params={}, progress=False)
    with pytest.raises(ValueError, match="params"):
        study.run_study(2, 0, params=[1], progress=False)


def test_incomplete_model_refused():
    model = response.load_model()
    broken = {**model, "instruments": {k: {"gamma": 1.0} for k in model["instruments"]}}
    with pytest.raises(ValueError, match="model is invalid.*lacks"):
        study.run_study(2, 0, model=broken, progress=False)
    df = study.load_default_study()
    with pytest.raises(ValueError, match="model is invalid"):
        response.rescore(df, broken)
    with pytest.raises(ValueError, match="model is invalid"):
        power.agreement_rates(df, broken, n_draws=1)


@pytest.mark.parametrize("coeffs", [(0.8, 0.1), (0.8, 0.1, 0.1, 0.0), "abc", (-0.5, 0.1, 0.1)])
def test_trust_coeffs_must_be_three_in_the_domain(coeffs):
    with pytest.raises(ValueError, match="trust_coeffs|a ="):
        trial.run_trial(PERSON, "C1", 0, trust_coeffs=coeffs)


@pytest.mark.parametrize("call", [
    lambda: trial.run_trial(PERSON, "C1", True),
    lambda: study.run_study(2, True, progress=False),
    lambda: human.population(2, True),
    lambda: human.population_member(0, 2, True),
    lambda: response.rescore(None, response.load_model(), seed=True),
])
def test_bool_seed_refused(call):
    with pytest.raises(ValueError, match="seed"):
        call()


def test_faults_take_numpy_scalars_and_sequences():
    f = trial.Faults(dropout=np.float32(0.1), T0=np.float64(0.4), qdot_scale=np.int64(1),
                     blackout=np.array([1.0, 2.0]))
    assert f.blackout == (1.0, 2.0)
    assert trial.Faults(blackout=[np.float64(1.0), 2]).blackout == (1.0, 2.0)
    for bad in ({"dropout": True}, {"dropout": "0.1"}, {"blackout": "ab"}, {"blackout": (1.0, True)}):
        with pytest.raises(ValueError, match="Faults"):
            trial.Faults(**bad)


def test_participant_takes_numpy_scalars_and_refuses_bools():
    import dataclasses as dc

    p = dc.replace(PERSON, peak_speed=np.float32(PERSON.peak_speed), learning_rate=np.float32(0.9),
                   a=np.float32(0.5))
    assert p.learning_rate == np.float32(0.9)
    for bad in ({"peak_speed": True}, {"learning_rate": True}, {"a": "0.5"}, {"learning_rate": "0.9"}):
        with pytest.raises(ValueError, match="Participant"):
            dc.replace(PERSON, **bad)


def test_population_recovery_refuses_bool_seed():
    with pytest.raises(ValueError, match="seed"):
        trust.population_recovery([PERSON], [5], seed=True)


@pytest.mark.parametrize("n_draws", [10 ** 9, True, 2.0])
def test_agreement_rates_draws_bounded(n_draws):
    with pytest.raises(ValueError, match="n_draws"):
        power.agreement_rates(study.load_default_study(), response.load_model(), n_draws=n_draws)


# =============================================================================== issue 31: round 2
# One mechanism per class (ARCHITECTURE.md, "Reliability mechanisms"); the cases below are this file's own.
import json as _json  # noqa: E402
import signal as _signal  # noqa: E402
import socket as _socket  # noqa: E402
import subprocess as _subprocess  # noqa: E402
import sys as _sys  # noqa: E402
import threading as _threading  # noqa: E402
import time as _time  # noqa: E402
from pathlib import Path as _Path  # noqa: E402

import pandas as _pd  # noqa: E402

from hrc import params as P  # noqa: E402
from hrc.play import analysis as class_analysis  # noqa: E402
from hrc.play import classroom  # noqa: E402
from hrc.study import resume  # noqa: E402

ROOT = _Path(__file__).resolve().parent.parent


def _scaled(seconds: float) -> float:
    """A deadline that grows with the machine's load (a loaded 2-core runner is slower, not hung); at most
    4 times ``seconds``, so a real hang still fails."""
    load = os.getloadavg()[0] / (os.cpu_count() or 1)
    return seconds * min(4.0, max(1.0, load))


def _poll(what, seconds: float, every: float = 0.05):
    """Wait until ``what()`` is truthy (its value is returned) within the scaled deadline, else fail."""
    t_end = _time.monotonic() + _scaled(seconds)
    while True:
        got = what()
        if got:
            return got
        assert _time.monotonic() < t_end, f"not true within {_scaled(seconds):.0f} s: {what}"
        _time.sleep(every)


def _cli(argv, capsys):
    """``hrc <argv>`` in-process: (exit code, stderr)."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


# ----------------------------------------------------------------------------- class 1: bounded work
def _over(key):
    lo, hi, _ = P.WORK_BOUNDS[key]
    return hi * 10 if isinstance(hi, float) else hi + 1


@pytest.mark.parametrize("key", sorted(P.WORK_BOUNDS))
def test_every_work_bound_refuses_above_and_says_why(key):
    group, field = key.split(".")
    kind = getattr(P, group)
    with pytest.raises(ValueError, match=rf"{key} = .* must lie in \[") as err:
        kind(**{field: _over(key)})
    assert P.WORK_BOUNDS[key][2] in str(err.value) and len(str(err.value)) < 400
    lo, hi, _ = P.WORK_BOUNDS[key]
    assert lo <= getattr(kind(), field) <= hi                           # the default lies inside
    row = next(r for r in P.DEFAULT.rows() if f"{type(getattr(P.DEFAULT, r['group'])).__name__}.{r['name']}" == key)
    assert f"bounded to [{lo:g}, {hi:g}]" in row["source"]               # said in the table's source column


@pytest.mark.parametrize("argv, message", [
    (["study", "--participants", "1001", "--out", "{out}"], "--participants must be <= 1000"),
    (["calibrate", "--participants", "5000"], "--participants must be <= 1000"),
    (["power", "--reps", "10001", "--out", "{out}"], "--reps must be <= 10000"),
    (["power", "--ns", "8,2000", "--out", "{out}"], "--ns must be at most 50 sizes, each <= 1000"),
    (["power", "--ns", ",".join(["8"] * 400), "--out", "{out}"], "--ns must be at most 50 sizes"),
    (["fit-vref", "--products", "100000"], "--products must be <= 1000"),
    (["fit-vref", "--harmonics", "51"], "--harmonics must be <= 50"),
    (["study", "--seed", "9" * 400, "--out", "{out}"], "--seed must be an integer of at most 20 digits"),
    (["study", "--max-time", "1e9", "--out", "{out}"], "must be <= 3600 s"),
    (["trial", "--participant", "0", "--condition", "C1", "--max-time", "1e300", "--out", "{out}"],
     "must be <= 3600 s"),
    (["power", "--max-time", "86400", "--out", "{out}"], "must be <= 3600 s"),
])
def test_cli_counts_and_times_are_bounded_before_any_work(argv, message, tmp_path, capsys, monkeypatch):
    def no_work(*a, **k):
        raise AssertionError("work started")

    monkeypatch.setattr(study, "run_study", no_work)
    monkeypatch.setattr(power, "power_curve", no_work)
    out = tmp_path / "out"
    code, err = _cli([str(out) if a == "{out}" else a for a in argv], capsys)
    assert code == 2 and message in err and len(err) < 400, err
    assert not out.exists()


def _silent_server():
    """A TCP server that accepts connections and never answers (the hang of issue 31)."""
    srv = _socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held = []

    def accept():
        while True:
            try:
                held.append(srv.accept()[0])
            except OSError:
                return
    _threading.Thread(target=accept, daemon=True).start()
    return srv, held


def test_scheduler_that_never_answers_meets_a_deadline():
    srv, held = _silent_server()
    try:
        with pytest.raises(ValueError, match=r"no dask scheduler answered within 0\.5 s"):
            cli._probe_scheduler(f"tcp://127.0.0.1:{srv.getsockname()[1]}", 0.5)
        assert held                                                  # it did connect: the handshake hung
    finally:
        srv.close()
    free = _socket.socket()
    free.bind(("127.0.0.1", 0))
    port = free.getsockname()[1]
    free.close()                                                     # nothing listens there now
    with pytest.raises(ValueError, match="cannot reach a dask scheduler|no dask scheduler answered"):
        cli._probe_scheduler(f"tcp://127.0.0.1:{port}", 0.5)
    assert cli.SCHEDULER_TIMEOUT_S == 30.0


# ----------------------------------------------------------------------------- class 2: signals
def test_sigterm_inside_interruptible_is_a_keyboard_interrupt_and_handlers_come_back():
    before = _signal.getsignal(_signal.SIGTERM)
    with pytest.raises(KeyboardInterrupt):
        with cli.interruptible():
            os.kill(os.getpid(), _signal.SIGTERM)
            _time.sleep(5)                                           # interrupted long before
    assert cli.interrupt_code() == 143 and _signal.getsignal(_signal.SIGTERM) is before
    with pytest.raises(KeyboardInterrupt):
        with cli.interruptible():
            os.kill(os.getpid(), _signal.SIGINT)
            _time.sleep(5)
    assert cli.interrupt_code() == 130


@pytest.mark.parametrize("sig, code, line", [
    (_signal.SIGTERM, 143, "interrupted (SIGTERM): 0 of 8 trials kept in {out}; rerun to resume\n"),
    (_signal.SIGINT, 130, "interrupted: 0 of 8 trials kept in {out}; rerun to resume\n"),
])
def test_cli_study_signal_one_line_and_exit_code(sig, code, line, tmp_path, capsys, monkeypatch):
    def killed(*a, **k):
        os.kill(os.getpid(), sig)
        _time.sleep(5)

    monkeypatch.setattr(study, "run_study", killed)
    out = tmp_path / "s"
    got, err = _cli(["study", "--participants", "2", "--out", out], capsys)
    assert got == code and err == line.format(out=out)
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("sig, code, word", [(_signal.SIGTERM, 143, "SIGTERM"), (_signal.SIGINT, 130, "Ctrl-C")])
def test_cli_trial_signal_during_html_export_leaves_no_temporary(sig, code, word, tmp_path, capsys, monkeypatch):
    """The signal arrives while the replay is being written: its hidden temporary file is removed,
    --out is not written, one line, 128 + the signal (no KeyboardInterrupt traceback)."""
    from hrc.scene import cell_scene as scene

    def fake_trial(*a, **k):
        raise _Stop

    def slow_export(log, path, **kw):
        _Path(path).write_text("half a page")
        os.kill(os.getpid(), sig)
        _time.sleep(5)

    real_trial = trial.run_trial

    class Result:
        log = _pd.DataFrame({"t": [0.0]})
        measures = {"finished": False}

    monkeypatch.setattr(trial, "run_trial", lambda *a, **k: Result())
    monkeypatch.setattr(scene, "export_trial_html", slow_export)
    try:
        from hrc.study import design as _study
        monkeypatch.setattr(_study, "trial_setup", lambda *a, **k: {
            "participant": PERSON, "seed": 0, "params": DEFAULT, "trust_coeffs": (0.8, 0.1, 0.1),
            "products_before": 0, "position": 1, "training": {}}, raising=False)
    except ImportError:
        pass
    html_dir = tmp_path / "pages"
    html_dir.mkdir()
    got, err = _cli(["trial", "--participant", "0", "--condition", "C1", "--max-time", "1",
                     "--html", html_dir / "r.html", "--out", tmp_path / "t"], capsys)
    assert real_trial is not None
    assert got == code and err.strip().splitlines() == [f"interrupted ({word}): stopped; no half-written file is left"]
    assert list(html_dir.iterdir()) == [] and not (tmp_path / "t").exists()


def _children(pid: int) -> set[int]:
    kids = set()
    for stat in _Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.add(int(stat.parent.name))
    return kids


def _catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has installed a SIGTERM handler (its SigCgt mask, /proc/PID/status)."""
    try:
        for line in _Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("SigCgt:"):
                return bool(int(line.split()[1], 16) >> (_signal.SIGTERM - 1) & 1)
    except OSError:
        return False
    return False


def _gone(pid: int) -> bool:
    try:
        state = _Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state in ("Z", "X")


def test_sigterm_ends_a_study_and_its_pool_workers(tmp_path):
    """The real thing: ``hrc study --workers 2`` in a subprocess, SIGTERM once its pool's workers run;
    exit 143, one line, and no worker left running (issue 31: they were orphaned and kept running)."""
    out = tmp_path / "s"
    proc = _subprocess.Popen([_sys.executable, "-m", "hrc", "study", "--participants", "2", "--workers", "2",
                              "--max-time", "20", "--out", str(out)], cwd=ROOT, stdout=_subprocess.PIPE,
                             stderr=_subprocess.PIPE, text=True)
    try:
        _poll(lambda: _catches_sigterm(proc.pid), 120)
        kids = _poll(lambda: _children(proc.pid) if len(_children(proc.pid)) >= 2 else None, 300, 0.2)
        proc.send_signal(_signal.SIGTERM)
        _, err = proc.communicate(timeout=_scaled(120))
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("interrupted (SIGTERM): ") and "rerun to resume" in lines[0]
    _poll(lambda: all(_gone(k) for k in kids), 60)
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]   # no staging folder


# ----------------------------------------------------------------------------- class 3: kept trials verified
MANIFEST = {"what": "test", "n": 2, "seed": 0}
IDENT = {"participant": 0, "condition": "C2", "seed": 11}


def _store(tmp_path):
    store = resume.TrialStore(tmp_path / "keep", MANIFEST)
    store.save("P00_C2", {"condition": "C2", "v_avg": 0.5}, IDENT)
    store.save("P01_C1", {"condition": "C1", "v_avg": 0.4}, {"participant": 1, "condition": "C1", "seed": 12})
    return store


def _doc(**change):
    doc = {"format": resume.FORMAT, "manifest_sha256": resume.fingerprint(MANIFEST), "key": "P00_C2",
           "identity": IDENT, "measures": {"condition": "C2", "v_avg": 0.5}}
    doc.update(change)
    return _json.dumps(doc)


@pytest.mark.parametrize("text, why", [
    (_doc(manifest_sha256="0" * 64), "run with other arguments"),
    (_doc(key="P00_C1"), "holds trial 'P00_C1', not P00_C2"),
    (_doc(identity={**IDENT, "seed": 12}), "its trial was"),
    (_doc(identity={**IDENT, "participant": 3}), "its trial was"),
    (_doc(measures={"condition": "C1", "v_avg": 0.5}), "of condition 'C1', not C2"),
    (_doc(measures=["a", "list"]), "measures are not a JSON object"),
    (_doc(measures={"v_avg": [1, 2]}), "is not a number"),
    (_doc(format="hrc.study.resume/1"), "format"),
    ('["a", "list"]', "not a hrc.study.resume/2 record: a list"),
    ('{"condition": "C2", "v_avg": 0.5}', "not a hrc.study.resume/2 record"),    # a bare record of before
    ('"a string"', "not a hrc.study.resume/2 record: a str"),
    (_doc()[:40], "not valid JSON"),                                        # truncated
    (b"\xff\xfe{}", "not UTF-8"),
    ("[" * 100_000 + "]" * 100_000, "nests arrays or objects more than"),
])
def test_a_bad_kept_trial_is_named_and_redone_and_the_others_kept(text, why, tmp_path, caplog):
    store = _store(tmp_path)
    path = store.path("P00_C2")
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    with caplog.at_level(logging.WARNING, logger="hrc"):
        assert store.load("P00_C2", IDENT) is None                       # run again
    assert str(path) in caplog.text and why in caplog.text and "run again" in caplog.text
    assert len(caplog.text) < 600
    assert store.load("P01_C1", {"participant": 1, "condition": "C1", "seed": 12}) == {"condition": "C1", "v_avg": 0.4}
    assert store.save("P00_C2", {"condition": "C2", "v_avg": 0.5}, IDENT) == {"condition": "C2", "v_avg": 0.5}
    assert store.load("P00_C2", IDENT) == {"condition": "C2", "v_avg": 0.5}   # redone, valid again


@pytest.mark.parametrize("text, why", [
    ('["a", "list"]', "is not a manifest of kept trials"),
    ('{"what": "te', "not valid JSON"),
    ("{}", "is not a manifest of kept trials"),
    ('"n"', "is not a manifest of kept trials"),
    (b"\x80", "not UTF-8"),
])
def test_a_manifest_of_the_wrong_shape_is_refused_naming_the_file(text, why, tmp_path):
    store = _store(tmp_path)
    m = store.folder / resume.MANIFEST
    (m.write_bytes if isinstance(text, bytes) else m.write_text)(text)
    with pytest.raises(ValueError, match=why) as err:
        resume.TrialStore(store.folder, MANIFEST)
    assert str(m) in str(err.value) and len(str(err.value)) < 400
    assert len(list(store.folder.glob("P*.json"))) == 2                 # nothing deleted


def test_every_kept_record_carries_what_determines_it(tmp_path):
    store = _store(tmp_path)
    doc = _json.loads(store.path("P00_C2").read_text())
    assert doc["manifest_sha256"] == resume.fingerprint(MANIFEST) == store.sha256
    assert doc["key"] == "P00_C2" and doc["identity"] == IDENT and doc["format"] == resume.FORMAT
    view = store.view("n008_r000_")
    view.save("P00_C2", {"condition": "C2"}, IDENT)
    assert _json.loads(view.path("P00_C2").read_text())["key"] == "n008_r000_P00_C2"


# ----------------------------------------------------------------------------- class 4: validate before writing
def test_a_store_writes_nothing_until_its_first_trial(tmp_path):
    store = resume.TrialStore(tmp_path / "o" / "trials", MANIFEST)
    assert not (tmp_path / "o").exists() and store.count() == 0
    store.save("P00_C1", {"condition": "C1"}, None)
    assert sorted(p.name for p in (tmp_path / "o" / "trials").iterdir()) == ["P00_C1.json", resume.MANIFEST]


def test_a_study_refused_after_its_store_opened_leaves_no_manifest(tmp_path, capsys, monkeypatch):
    """The refusal comes from inside run_study (after its TrialStore opened): nothing is left, so the
    corrected command into the same --out is not refused for a stale manifest."""
    real = study.run_study

    def refuse(*a, keep=None, **k):
        resume.TrialStore(keep, {"what": "other"}, name="keep")
        raise ValueError("n_participants = 10**9 is invalid: too many")

    monkeypatch.setattr(study, "run_study", refuse)
    out = tmp_path / "s"
    code, err = _cli(["study", "--participants", "2", "--out", out], capsys)
    assert code == 2 and "too many" in err
    assert not (out / "trials" / resume.MANIFEST).exists()
    assert real is not refuse


@pytest.mark.parametrize("where", ["folder", "file's folder", "same folder spelled differently"])
def test_analyze_refuses_an_out_where_the_rows_are_read(where, tmp_path, capsys):
    rows = tmp_path / "class"
    rows.mkdir()
    (rows / "ana_C1.csv").write_text("x\n1\n")
    files = {"folder": [rows], "file's folder": [rows / "ana_C1.csv"],
             "same folder spelled differently": [rows]}[where]
    out = rows if where != "same folder spelled differently" else tmp_path / "class" / ".." / "class"
    code, err = _cli(["analyze", *files, "--out", out], capsys)
    assert code == 2 and "the rows are read from" in err and err.count("\n") == 1
    assert sorted(p.name for p in rows.iterdir()) == ["ana_C1.csv"]


@pytest.mark.parametrize("argv", [
    ["study", "--participants", "2", "--max-time", "5000", "--out", "{out}"],
    ["power", "--ns", "2,5000", "--out", "{out}"],
    ["trial", "--participant", "0", "--condition", "C1", "--params", "{bad}", "--out", "{out}"],
])
def test_refused_commands_leave_no_folder(argv, tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"task": {"N_p": 0}}')
    out = tmp_path / "o" / "deep"
    code, err = _cli([str(out) if a == "{out}" else str(bad) if a == "{bad}" else a for a in argv], capsys)
    assert code == 2 and not (tmp_path / "o").exists(), err


# ----------------------------------------------------------------------------- class 5: extremes at the door
@pytest.mark.parametrize("text, message", [
    ("[" * 100_000 + "]" * 100_000, "nests arrays or objects more than 16 deep"),
    ('{"a": ' * 20 + "1" + "}" * 20, "nests arrays or objects more than 16 deep"),
    ('{"x": ' + "9" * 300 + "}", "an integer of 300 digits"),
    ('{"x": -' + "9" * 25 + "}", "an integer of 25 digits"),
    ('{"x": 1e400}', "is not a finite number"),
    ('{"x": -1e999}', "is not a finite number"),
    ('{"x": NaN}', "NaN is not a finite number"),
    ('{"x": Infinity}', "Infinity is not a finite number"),
    (" " * 1_000_001, "more than the 1000000 allowed"),
    ('{"x": "[[[[[[[[[[[[[[[[[[[[[[[[["}', None),                        # brackets inside a string are text
])
def test_json_door_bounds_size_depth_digits(text, message):
    if message is None:
        assert _checks.json_document(text, "src") == {"x": "[" * 25}
        return
    with pytest.raises(ValueError, match=message) as err:
        _checks.json_document(text, "--params p.json")
    assert str(err.value).startswith("--params p.json: ") and len(str(err.value)) < 200


@pytest.mark.parametrize("doc, message", [
    ({"cell": {"hand_radius": 1e308}}, "at most 1e\\+06 in magnitude"),
    ({"trust": {"a": 10 ** 400}}, "at most 1e\\+06 in magnitude"),
    ({"mpc": {"N": 10 ** 400}}, "must lie in \\[1, 200\\]"),
    ({"control": {"dt_physics": 1e-7}}, "must lie in \\[0.0001, 0.01\\]"),
    ({"mocap": {"rate": 5000.0}}, "must lie in \\[1, 1000\\]"),
    ({"paths": {"table": [[0.0, "safe"], [0.5, "teleport"]]}}, "kind must be one of safe, efficient"),
    ({"cell": {"table_size": [1.0] * 100_000}}, "at most 16 entries"),
    ({"planning": {"pilot_seed": 10 ** 400}}, None),
])
def test_params_extremes_are_refused_at_the_door(doc, message):
    if message is None:                                      # an int seed is never turned into a float
        assert P.Params.from_dict(doc).planning.pilot_seed == 10 ** 400
        return
    with pytest.raises(ValueError, match=message) as err:
        P.Params.from_dict(doc, source="--params p.json")
    assert len(str(err.value)) < 400


def _rows_table(n=3):
    """A class table by hand: n players x C1..C4, every measure 1.0 + small offsets, ratings 4."""
    rows = []
    for i in range(n):
        for j, c in enumerate(study.CONDITIONS):
            m = {k: (0 if k in classroom.COUNT_MEASURES else 1.0 + 0.1 * j + 0.01 * i * (j + 1))
                 for k in classroom.MEASURE_COLUMNS}
            m["finished"] = True
            seq = "C1-C2-C3-C4"
            rows.append(classroom.make_row(m, player=f"p{i}", condition=c, order=j + 1, sequence=seq, trial_seed=i,
                                           ratings={k: 4 for k in classroom.RATINGS}))
    return _pd.DataFrame(rows, columns=list(classroom.ROW_COLUMNS))


@pytest.mark.parametrize("value", [1e308, 1e7, -1.0, float("inf")])
def test_a_class_row_with_an_extreme_measure_is_refused_by_name(value):
    df = _rows_table()
    df.loc[2, "v_avg"] = value
    with pytest.raises(ValueError, match=r"measure v_avg must be a finite number in \[0, 1e\+06\]") as err:
        classroom.check_class_table(df)
    assert "p0/C3" in str(err.value)


# ----------------------------------------------------------------------------- class 6: short messages that name the input
@pytest.mark.parametrize("content, message", [
    (b'{"task": {"N_p": \xff}}', "is not UTF-8 text (byte 17 is 0xff)"),
    (b"\xef\xbb\xbf{}", "not valid JSON"),                                    # a BOM: named, not a traceback
    (('{"cell": {"table_size": [' + ",".join(["1"] * 120_000) + "]}}").encode(), "at most 16 entries"),
    (('{"cell": {"hand_radius": "' + "x" * 500_000 + '"}}').encode(), "must be a number"),
    (b'{"nogroup' + b"x" * 5000 + b'": {}}', "unknown parameter group"),
])
def test_params_file_messages_name_option_and_file_and_are_short(content, message, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(trial, "run_trial", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    f = tmp_path / "p.json"
    f.write_bytes(content)
    code, err = _cli(["trial", "--participant", "0", "--condition", "C1", "--params", f, "--out", tmp_path / "t"],
                     capsys)
    assert code == 2 and f"--params {f}" in err and message in err and len(err) < 500, err[:600]


@pytest.mark.parametrize("msg, message", [
    ({"type": "move"}, "a move message needs x and y (table coordinates in m, base frame); missing x, y"),
    ({"type": "move", "x": 0.5}, "missing y"),
    ({"type": "move", "x": "a" * 10_000, "y": 0.1}, "x = 'aaaa"),
    ({"type": "wheel"}, "a wheel message needs clicks"),
    ({"type": "nope" * 5000}, "unknown message type 'nopenope"),
    ({"type": ["a"]}, "unknown message type ['a']"),
    ({}, "unknown message type None"),
])
def test_page_messages_get_short_replies_naming_what_is_needed(msg, message):
    from hrc.play import session as play_session

    game = object.__new__(play_session.Game)
    game.hand = player.PlayerHand(DEFAULT)
    game.cond = __import__("hrc.conditions", fromlist=["get"]).get("C1")
    reply = game.handle(msg)
    assert reply["type"] == "error" and message in reply["message"] and len(reply["message"]) < 400, reply


from hrc.play import player  # noqa: E402


# ----------------------------------------------------------------------------- class 7: hrc trial --html
@pytest.mark.parametrize("argv, message", [
    (["--html", "{tmp}/nofolder/r.html"], "--html"),
    (["--html", "{tmp}/t/log.csv", "--out", "{tmp}/t"], "one of the trial's own files"),
    (["--html", "{tmp}"], "--html"),
    (["--html", "{ro}/r.html"], "cannot write in"),
])
def test_trial_html_options_checked_before_the_trial(argv, message, tmp_path, capsys, monkeypatch):
    if os.geteuid() == 0 and message == "cannot write in":
        pytest.skip("root writes anywhere")
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    monkeypatch.setattr(trial, "run_trial", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")))
    try:
        from hrc.study import design as _study
        monkeypatch.setattr(_study, "trial_setup", lambda *a, **k: (_ for _ in ()).throw(AssertionError("ran")),
                            raising=False)
        args = [a.format(tmp=tmp_path, ro=ro) for a in argv]
        if "--out" not in args:
            args += ["--out", str(tmp_path / "t")]
        code, err = _cli(["trial", "--participant", "0", "--condition", "C2", *args], capsys)
    finally:
        ro.chmod(0o700)
    assert code == 2 and message in err, err


@pytest.mark.parametrize("condition", ["C1", "C2", "C3"])
def test_replay_of_a_condition_without_faces(condition, tmp_path):
    """A C1-C3 log has an empty emotion column (no face shown): the replay is written, its face hidden."""
    from hrc.scene import cell_scene as scene

    log = scene.synthetic_log(duration=2.0, rate=5.0)
    log["emotion"] = ""
    size = scene.export_trial_html(log, tmp_path / f"{condition}.html")
    assert size > 1_000_000 and (tmp_path / f"{condition}.html").is_file()
    log.loc[1, "emotion"] = "angry"
    with pytest.raises(ValueError, match=r"log\['emotion'\] has values \['angry'\]"):
        scene.export_trial_html(log, tmp_path / "x.html")


# ----------------------------------------------------------------------------- class 8: a quick study run
def _study_table(const_assembly=None):
    df = study.load_default_study().copy()
    df = df[df["participant"] < 4].reset_index(drop=True)
    if const_assembly is not None:
        df["assembly_time_s"] = const_assembly
        df["finished"] = False
    return df


@pytest.mark.parametrize("cut", [0.05, 5.0, 20.0])
def test_a_quick_study_reports_what_it_can_instead_of_failing(cut):
    df = _study_table(cut)
    anova, report = cli._study_report(df, cut)
    assert report.startswith("# A quick check, not the study")
    assert f"16 of 16 trials were cut at --max-time {cut:g} s" in report
    assert "- assembly_time:" in report and "no error variance" in report
    assert "assembly_time" not in set(anova["name"]) and "velocity" in set(anova["name"])


# ----------------------------------------------------------------------------- class 9: smaller items
def test_submit_into_an_unwritable_out_replies_and_keeps_the_form(tmp_path, monkeypatch):
    from hrc.play import session as play_session

    game = object.__new__(play_session.Game)
    game.out, game.status = tmp_path / "out", "form"
    game.finished = _threading.Event()
    calls = []

    def save(g, ratings, instruments):
        calls.append(1)
        if len(calls) == 1:
            raise PermissionError(13, "Permission denied")
        return [tmp_path / "out" / "x_C1.csv"]

    monkeypatch.setattr(play_session, "save_session", save)
    ratings = {k: 4 for k in classroom.RATINGS}
    reply = game.handle({"type": "submit", "ratings": ratings})
    assert reply["type"] == "error" and "could not be written into" in reply["message"]
    assert "Permission denied" in reply["message"] and "submit again" in reply["message"]
    assert game.status == "form" and not game.finished.is_set()
    reply = game.handle({"type": "submit", "ratings": ratings})          # the retry saves the row
    assert reply["type"] == "saved" and game.status == "saved"


@pytest.mark.parametrize("mask", [0o022, 0o027, 0o077])
def test_written_files_follow_the_umask(mask, tmp_path):
    old = os.umask(mask)
    try:
        resume.write_atomic(tmp_path / "a.json", "{}")
        row = _rows_table(2).iloc[0].to_dict()
        row = {c: row[c] for c in classroom.ROW_COLUMNS}
        path = classroom.write_row(tmp_path, row)
    finally:
        os.umask(old)
    for p in (tmp_path / "a.json", path):
        assert (p.stat().st_mode & 0o777) == 0o666 & ~mask, p
    assert not list(tmp_path.glob(".*tmp"))


# ----------------------------------------------------------------------------- class 5/6: the play websocket
class _FakeGame:
    """What hrc.play.server's websocket handler asks of a Game, with the real Game.handle (no scene, no loop)."""
    state = None

    def __init__(self):
        from hrc import conditions

        self.hand, self.cond = player.PlayerHand(DEFAULT), conditions.get("C1")

    def init_message(self):
        return {"type": "init"}

    def scene_bytes(self):
        return b"\x00\x00\x00\x00"

    from hrc.play.session import Game as _G
    handle = _G.handle


def test_play_websocket_bounds_size_depth_numbers_and_names_fields():
    """The server's real app and socket handler (hrc.play.server._make_app): a 10 MB message closes the
    connection (1009) and is never echoed; deep nesting, 1e999, a 400-digit integer, a list and a move
    without coordinates get one short reply each, naming the rule."""
    import asyncio

    import tornado.httpclient
    import tornado.httpserver
    import tornado.netutil
    import tornado.websocket

    from hrc.play import server as play

    sent = ['[' * 20_000 + ']' * 20_000, '{"type": "move", "x": 1e999, "y": 0}', '{"type": "move"}',
            '{"type": "move", "x": 0.7, "y": ' + '9' * 400 + '}', '[1, 2]', '{"type": "move", "x": 0.7}']

    async def talk():
        sockets = tornado.netutil.bind_sockets(0, address="127.0.0.1")
        port = sockets[0].getsockname()[1]
        server = tornado.httpserver.HTTPServer(play._make_app(_FakeGame(), port))
        server.add_sockets(sockets)
        conn = await tornado.websocket.websocket_connect(tornado.httpclient.HTTPRequest(
            f"ws://127.0.0.1:{port}/ws", headers={"Origin": f"http://127.0.0.1:{port}"}),
            max_message_size=50 * 1024 * 1024)
        await conn.read_message()
        await conn.read_message()                                   # init, the scene
        replies = []
        for m in sent:
            await conn.write_message(m)
            replies.append(_json.loads(await asyncio.wait_for(conn.read_message(), _scaled(30)))["message"])
        try:
            await conn.write_message("x" * (10 * 1024 * 1024))
        except tornado.websocket.WebSocketClosedError:
            pass
        last = await asyncio.wait_for(conn.read_message(), _scaled(30))
        code = conn.close_code
        server.stop()
        return replies, last, code

    replies, last, code = asyncio.run(talk())
    assert "nests arrays or objects more than 4 deep" in replies[0]
    assert "1e999 is not a finite number" in replies[1]
    assert "a move message needs x and y (table coordinates in m, base frame); missing x, y" in replies[2]
    assert "an integer of 400 digits (at most 20)" in replies[3]
    assert "must be a JSON object, not a list" in replies[4]
    assert "missing y" in replies[5]
    assert all(len(r) < 300 for r in replies), replies
    assert last is None and code == 1009                              # closed, nothing echoed


# ----------------------------------------------------------------------------- issue 30: hrc play as a player saw it
def _log_events(stops, reasons, dt=0.01, t_end=10.0):
    """A trial log with ``stop`` True over each (t0, t1) of ``stops``, and one safety_stop event per
    stop start with its reason ('I_S = 0.140 m' or 'tracking lost')."""
    t = np.round(np.arange(0.0, t_end, dt), 4)
    on = np.zeros(len(t), bool)
    rows = []
    for (a, b), why in zip(stops, reasons):
        on[(t >= a - 1e-9) & (t < b - 1e-9)] = True
        rows.append((a, "safety_stop", "tracking lost" if why == "lost" else "I_S = 0.140 m"))
    return _pd.DataFrame({"t": t, "stop": on}), _pd.DataFrame(rows, columns=["t", "kind", "detail"])


@pytest.mark.parametrize("stops, reasons, want", [
    ([], [], []),
    ([(1.0, 1.5)], ["near"], [("hand too close", 1.0, 1.5)]),
    ([(1.0, 1.05)], ["lost"], [("tracking lost", 1.0, 1.05)]),
    # one intrusion hovering at L_S: 5 toggles 0.2 s apart are one episode, too close
    ([(2.0, 2.1), (2.3, 2.4), (2.6, 2.7), (2.9, 3.0), (3.2, 3.3)], ["near"] * 5, [("hand too close", 2.0, 3.3)]),
    # two dropouts 3 s apart: two episodes, both tracking lost
    ([(1.0, 1.03), (4.0, 4.02)], ["lost", "lost"], [("tracking lost", 1.0, 1.03), ("tracking lost", 4.0, 4.02)]),
    # a dropout during an intrusion: one episode, too close
    ([(5.0, 5.5), (5.8, 5.82)], ["near", "lost"], [("hand too close", 5.0, 5.82)]),
    ([(5.0, 5.02), (5.5, 6.0)], ["lost", "near"], [("hand too close", 5.0, 6.0)]),
])
def test_stop_episodes_by_hand(stops, reasons, want):
    log, ev = _log_events(stops, reasons)
    got = player.stop_episodes(log, ev)
    assert [(e["reason"], e["t"], e["end"]) for e in got] == [(r, pytest.approx(a), pytest.approx(b)) for r, a, b in want]


def test_stop_reason_of_the_loop():
    class Loop:
        stop, p_hat = False, np.zeros(3)
    assert player.stop_reason(Loop()) == ""
    Loop.stop = True
    assert player.stop_reason(Loop()) == "hand too close"
    Loop.p_hat = None
    assert player.stop_reason(Loop()) == "tracking lost"


def test_assembly_spot_is_safe_by_geometry_checked_on_a_grid():
    """Second method: a grid of ring points (1 cm) against the gripper's path points from the paths' own
    position(s) (1000 per path) and the vertical moves; every distance exceeds L_S + SPOT_MARGIN."""
    from hrc import paths

    spot = player.assembly_spot(DEFAULT)
    ring = [spot + [dx, dy, 0.0] for dx in np.arange(-0.1, 0.1001, 0.01) for dy in np.arange(-0.1, 0.1001, 0.01)
            if dx * dx + dy * dy <= player.WS_RADIUS ** 2 + 1e-12]
    grip = [p.position(s) for p in paths.library(DEFAULT).values() for s in np.linspace(0, 1, 1000) * p.length]
    for point in (DEFAULT.cell.shared_ws, DEFAULT.cell.robot_bin):
        grip += [np.add(point, [0.0, 0.0, h]) for h in np.linspace(0.0, DEFAULT.planning.hover, 50)]
    d = np.linalg.norm(np.asarray(ring)[:, None, :] - np.asarray(grip)[None, :, :], axis=2)
    assert d.min() > DEFAULT.emotion.L_S + player.SPOT_MARGIN
    old = np.array([*DEFAULT.cell.human_ws[:2], spot[2]])           # the synthetic worker's spot was not
    assert np.linalg.norm(np.asarray(grip) - old, axis=1).min() <= DEFAULT.emotion.L_S + 1e-9
    hand = player.PlayerHand(DEFAULT)
    np.testing.assert_allclose(hand.ws, spot)
    assert np.hypot(*(spot[:2] - np.asarray(DEFAULT.cell.human_bin[:2]))) > player.BIN_RADIUS + player.WS_RADIUS


def _zero_var_pair_table():
    """3 players: C2 - C1 is +1.0 for every player (zero variance of the differences); C3, C4 vary."""
    df = _rows_table(3)
    base = {"p0": 1.0, "p1": 2.0, "p2": 4.0}
    extra = {("p0", "C3"): 0.3, ("p1", "C3"): 1.7, ("p2", "C3"): 0.2, ("p0", "C4"): 2.5, ("p1", "C4"): 0.1,
             ("p2", "C4"): 1.1}
    for i, r in df.iterrows():
        df.loc[i, "v_avg"] = base[r["player"]] + {"C1": 0.0, "C2": 1.0}.get(r["condition"], 0.0) + \
            extra.get((r["player"], r["condition"]), 0.0)
    return df


def test_zero_variance_pair_is_undefined_not_significant():
    df = _zero_var_pair_table()
    post = class_analysis.posthoc(df, "v_avg")
    pair = post[(post["A"] == "C1") & (post["B"] == "C2")].iloc[0]
    assert np.isnan(pair["T"]) and np.isnan(pair["p_bonf"]) and not pair["significant"]
    other = post[(post["A"] == "C1") & (post["B"] == "C3")].iloc[0]
    from scipy import stats as sps
    w = df.pivot(index="player", columns="condition", values="v_avg")
    assert other["T"] == pytest.approx(sps.ttest_rel(w["C1"], w["C3"]).statistic)    # the others untouched


def test_a_partly_filled_instrument_is_skipped_and_can_be_completed_later(tmp_path):
    df = _zero_var_pair_table()
    d = tmp_path / "rows"
    for r in df.to_dict("records"):
        r = {c: r[c] for c in classroom.ROW_COLUMNS}
        r["trust_jian"] = 4.0 + 0.5 * (r["condition"] == "C4") + 0.3 * (r["player"] == "p1") \
            + 0.2 * (r["condition"] == "C2") * (r["player"] == "p2")
        if (r["player"], r["condition"]) == ("p1", "C3"):
            r["trust_jian"] = float("nan")                               # the optional form left blank
        classroom.write_row(d, r)
    table = classroom.check_class_table(classroom.read_rows(d))          # not refused any more
    assert classroom.partly_filled(table) == {"trust_jian": "p1/C3"}
    assert "trust" not in class_analysis.class_measures(table)
    res = class_analysis.analyze(table, tmp_path / "analysis")
    report = res["report"]
    assert "filled for some rows and not others: missing for p1/C3" in report and "complete_row" in report
    c1c2 = res["posthoc"][(res["posthoc"]["name"] == "velocity") & (res["posthoc"]["A"] == "C1")
                          & (res["posthoc"]["B"] == "C2")].iloc[0]
    assert np.isnan(c1c2["p_bonf"]) and not c1c2["significant"]          # zero variance: undefined in analyze
    classroom.complete_row(d / "p1_C3.csv", {"trust_jian": 4.3})
    table = classroom.check_class_table(classroom.read_rows(d))
    assert classroom.partly_filled(table) == {} and "trust" in class_analysis.class_measures(table)
    with pytest.raises(ValueError, match=r"instruments\['trust_jian'\] = 99"):
        classroom.complete_row(d / "p1_C3.csv", {"trust_jian": 99})
