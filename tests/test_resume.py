"""An interrupted study or power analysis loses nothing (issue 19): every finished trial is kept as it
completes (``hrc.study.resume``), a rerun with the same arguments runs only the missing trials and writes
the same table byte for byte, a rerun with other arguments is refused, and Ctrl-C in ``hrc study`` /
``hrc power`` prints one line and exits with 130."""
from __future__ import annotations

import functools
import json
import math
import signal
import subprocess
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pytest

from hrc import __main__ as cli
from hrc.study import design as study
from hrc.study import power, resume
from hrc.trial import loop as trial

ROOT = Path(__file__).resolve().parent.parent
SHORT = functools.partial(trial.run_trial, max_time=1.0)
RUN_TRIAL = trial.run_trial
TIMING = ["wall_time_s", "mpc_solve_ms_median"]
"""Wall-clock measures: they measure the machine, not the model (as in test_determinism)."""
ALL_KEYS = {f"P{p:02d}_C{c}" for p in range(2) for c in range(1, 5)}


def _csv(df) -> str:
    return df.drop(columns=[c for c in TIMING if c in df.columns]).to_csv(index=False)


class StopAfter:
    """``on_trial`` hook: records each trial that ran, and raises KeyboardInterrupt (as Ctrl-C would)
    once ``k`` have run."""

    def __init__(self, k: int | None = None):
        self.k, self.ran = k, []

    def __call__(self, key: str) -> None:
        self.ran.append(key)
        if self.k is not None and len(self.ran) >= self.k:
            raise KeyboardInterrupt


def _kept(folder: Path) -> set[str]:
    return {p.stem for p in folder.glob("*.json") if p.name != resume.MANIFEST}


# ----------------------------------------------------------------------------- the store
def test_store_round_trips_floats_and_keeps_order(tmp_path):
    store = resume.TrialStore(tmp_path / "s", {"n": 2, "order": ("a", "b")})
    record = {"z_last": 0.1 + 0.2, "a_tiny": 5e-324, "neg_zero": -0.0, "big": 1.7976931348623157e308,
              "third": 1 / 3, "nan": math.nan, "n": 3, "ok": True, "name": "C2"}
    back = store.save("P00_C2", record)
    again = store.load("P00_C2")
    for got in (back, again):
        assert list(got) == list(record)                       # the column order of the table
        for k, v in record.items():
            if isinstance(v, float) and math.isnan(v):
                assert math.isnan(got[k])
            else:
                assert got[k] == v and type(got[k]) is type(v), k
        assert math.copysign(1.0, got["neg_zero"]) == -1.0
    assert store.load("P01_C1") is None and store.count() == 1
    assert not [p for p in (tmp_path / "s").iterdir() if p.suffix == ".tmp"]     # no temporary left
    # the same manifest (tuples read back as lists) opens it again; another is refused by name
    assert resume.TrialStore(tmp_path / "s", {"n": 2, "order": ["a", "b"]}).load("P00_C2") == again
    with pytest.raises(resume.ManifestMismatch, match="n was 2 there and is 3 now") as err:
        resume.TrialStore(tmp_path / "s", {"n": 3, "order": ["a", "b"]})
    assert (err.value.key, err.value.kept, err.value.now) == ("n", 2, 3)
    with pytest.raises(resume.ManifestMismatch, match="extra"):
        resume.TrialStore(tmp_path / "s", {"n": 2, "order": ["a", "b"], "extra": 1})


def test_store_refuses_trials_without_a_manifest_and_bad_folders(tmp_path):
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "P00_C1.json").write_text("{}")
    with pytest.raises(ValueError, match="no manifest.json"):
        resume.TrialStore(tmp_path / "t", {"n": 2})
    (tmp_path / "f").write_text("x")
    for bad, msg in ((tmp_path / "f", "exists and is not a folder"), ("", "must name a folder"),
                     (3, "must name a folder")):
        with pytest.raises(ValueError, match=f"keep = .* is invalid: .*{msg}"):
            study.run_study(2, 0, trial_fn=SHORT, keep=bad, progress=False)


def test_describe_names_the_trial_function():
    assert resume.describe(SHORT) == "hrc.trial.loop.run_trial(max_time=1.0)"
    assert resume.describe(trial.run_trial) == "hrc.trial.loop.run_trial"
    assert resume.describe(functools.partial(trial.run_trial, max_time=2.0)) != resume.describe(SHORT)


# ----------------------------------------------------------------------------- run_study
@pytest.fixture(scope="module")
def uninterrupted():
    return study.run_study(2, 3, workers=1, trial_fn=SHORT, progress=False)


def test_run_study_resumes_only_the_missing_trials(tmp_path, uninterrupted):
    keep = tmp_path / "B"
    hook = StopAfter(3)
    with pytest.raises(KeyboardInterrupt):                  # interrupted in a pool of two workers
        study.run_study(2, 3, workers=2, trial_fn=SHORT, progress=False, keep=keep, on_trial=hook)
    kept = _kept(keep)
    assert kept == set(hook.ran) and len(kept) == 3
    assert json.loads((keep / resume.MANIFEST).read_text()) == {
        "what": "trials of hrc.study.design.run_study", "n_participants": 2, "seed": 3, "order": "williams",
        "params_sha256": resume.params_hash(study.DEFAULT), "trial_fn": "hrc.trial.loop.run_trial(max_time=1.0)"}
    again = StopAfter()
    resumed = study.run_study(2, 3, workers=2, trial_fn=SHORT, progress=False, keep=keep, on_trial=again)
    assert sorted(again.ran) == sorted(ALL_KEYS - kept)      # only the five missing trials ran
    assert _csv(resumed) == _csv(uninterrupted)               # byte for byte
    done = StopAfter()                                        # a third run finds everything kept
    assert _csv(study.run_study(2, 3, workers=2, trial_fn=SHORT, progress=False, keep=keep, on_trial=done)) \
        == _csv(uninterrupted) and done.ran == []


def test_run_study_with_other_arguments_is_refused(tmp_path):
    keep = tmp_path / "B"
    with pytest.raises(KeyboardInterrupt):
        study.run_study(2, 3, workers=1, trial_fn=SHORT, progress=False, keep=keep, on_trial=StopAfter(1))
    before = {str(p.relative_to(keep)): p.read_bytes() for p in keep.rglob("*") if p.is_file()}   # trials/training too
    for kw, key in (({"seed": 4}, "seed"), ({"n_participants": 3}, "n_participants"), ({"order": "fixed"}, "order"),
                    ({"trial_fn": functools.partial(trial.run_trial, max_time=2.0)}, "trial_fn")):
        args = {"n_participants": 2, "seed": 3, "trial_fn": SHORT, **kw}
        with pytest.raises(resume.ManifestMismatch, match=f"{key} was .* there and is .* now"):
            study.run_study(workers=1, progress=False, keep=keep, **args)
    assert {str(p.relative_to(keep)): p.read_bytes() for p in keep.rglob("*") if p.is_file()} == before


# ----------------------------------------------------------------------------- power_curve
POWER = {"ns": [2], "n_rep": 2, "seed": 5, "resimulate": True, "trial_fn": SHORT, "return_trials": True}


def _power(**kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # assembly time is the cut in every 1 s trial
        return power.power_curve(None, **{**POWER, **kw})


def test_power_curve_resumes_only_the_missing_trials(tmp_path):
    keep = tmp_path / "P"
    ref_curve, ref_trials = _power()
    hook = StopAfter(5)
    with ProcessPoolExecutor(2) as pool, pytest.raises(KeyboardInterrupt):
        _power(executor=pool, keep=keep, on_trial=hook)
    kept = _kept(keep)
    assert kept == set(hook.ran) and len(kept) == 5
    everything = {f"n002_r{r:03d}_{k}" for r in range(2) for k in ALL_KEYS}
    assert power.n_trials([2], 2) == len(everything) == 16
    again = StopAfter()
    curve, trials = _power(keep=keep, on_trial=again)
    assert sorted(again.ran) == sorted(everything - kept)
    assert curve.equals(ref_curve) and _csv(trials) == _csv(ref_trials)
    with pytest.raises(resume.ManifestMismatch, match="n_rep was 2 there and is 3 now"):
        _power(keep=keep, n_rep=3)
    with pytest.raises(ValueError, match="keep = .* without resimulate=True"):
        power.power_curve(study.load_default_study(), ns=[2], n_rep=1, keep=keep)


# ----------------------------------------------------------------------------- the command line
def _stop_run_trial_after(monkeypatch, k: int | None) -> list:
    """Replace hrc.trial.loop.run_trial (in this process: --workers 1) by a counting wrapper that raises
    KeyboardInterrupt on call k + 1; the wrapper keeps run_trial's name, so the manifest is the same."""
    calls, real = [], RUN_TRIAL

    @functools.wraps(real)
    def wrapper(*a, **kw):
        if k is not None and len(calls) >= k:
            raise KeyboardInterrupt
        calls.append(a[1])
        return real(*a, **kw)

    monkeypatch.setattr(trial, "run_trial", wrapper)
    return calls


def test_cli_study_ctrl_c_is_one_line_and_a_mismatched_rerun_is_refused(tmp_path, monkeypatch, capsys):
    out = tmp_path / "B"
    argv = ["study", "--participants", "2", "--max-time", "1", "--workers", "1", "--out", str(out)]
    calls = _stop_run_trial_after(monkeypatch, 2 + 3)           # the two training blocks run first (issue 28)
    assert cli.main(argv) == 130
    err = capsys.readouterr().err
    assert err == f"interrupted: 3 of 8 trials kept in {out}; rerun to resume\n" and len(calls) == 2 + 3
    assert len(_kept(out / "trials")) == 3 and sorted(p.name for p in out.iterdir()) == ["trials"]
    for opt, val in (("--seed", "1"), ("--participants", "3"), ("--max-time", "2")):
        bad = [*argv[:-2], opt, val, "--out", str(out)]
        assert cli.main(bad) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"error: --out {out} holds the kept trials of a run with other arguments: {opt} ")
        assert err.count("\n") == 1
    assert len(_kept(out / "trials")) == 3


def test_cli_power_interrupted_then_resumed_writes_the_same_files(tmp_path, monkeypatch, capsys):
    argv = ["power", "--ns", "2", "--reps", "2", "--participants-seed", "5", "--max-time", "1", "--workers", "1"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert cli.main([*argv, "--out", str(tmp_path / "A")]) == 0
        capsys.readouterr()
        calls = _stop_run_trial_after(monkeypatch, 2 + 6)       # replicate 0's two training blocks, then trials
        assert cli.main([*argv, "--out", str(tmp_path / "B")]) == 130
        assert capsys.readouterr().err == f"interrupted: 6 of 16 trials kept in {tmp_path / 'B'}; rerun to resume\n"
        calls = _stop_run_trial_after(monkeypatch, None)
        assert cli.main([*argv, "--out", str(tmp_path / "B")]) == 0
    assert len(calls) == 16 - 6 + 2                            # only the missing trials ran (+ replicate 1's training)
    for name in ("power.csv", "trials.csv"):
        assert (tmp_path / "B" / name).read_bytes() == (tmp_path / "A" / name).read_bytes()
    assert sorted(p.name for p in (tmp_path / "B").iterdir()) == sorted(cli.POWER_FILES)   # trials/ removed


def _interrupt_cli(argv, out: Path, k: int) -> subprocess.CompletedProcess:
    """Run ``python -m hrc`` in a subprocess and send it SIGINT (Ctrl-C) once ``k`` trials are kept in
    out/trials. The child restores Python's SIGINT handler, which a shell leaves ignored in
    background jobs."""
    code = ("import signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
            f"from hrc.__main__ import main; sys.exit(main({argv!r}))")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    while proc.poll() is None and len(_kept(out / "trials")) < k:
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=600)
    return subprocess.CompletedProcess(argv, proc.returncode, stdout, stderr)


def test_cli_study_sigint_then_rerun_equals_an_uninterrupted_run(tmp_path, monkeypatch):
    """The real thing: the default trials in a pool of two workers, SIGINT once two are kept; the
    rerun (here, counting its trials) runs only the missing ones and writes the same study.csv."""
    base = ["study", "--participants", "2", "--seed", "0"]
    assert cli.main([*base, "--workers", "2", "--out", str(tmp_path / "A")]) == 0
    out = tmp_path / "B"
    res = _interrupt_cli([*base, "--workers", "2", "--out", str(out)], out, 2)
    kept = len(_kept(out / "trials"))
    assert res.returncode == 130, res.stderr
    assert res.stderr == f"interrupted: {kept} of 8 trials kept in {out}; rerun to resume\n"
    assert 2 <= kept < 8
    calls = _stop_run_trial_after(monkeypatch, None)
    assert cli.main([*base, "--workers", "1", "--out", str(out)]) == 0
    assert len(calls) == 8 - kept
    assert (out / "study.csv").read_bytes() == (tmp_path / "A" / "study.csv").read_bytes()
    assert sorted(p.name for p in out.iterdir()) == ["anova.csv", "fig12.png", "reproduction.md", "study.csv"]


@pytest.mark.parametrize("call, pattern", [
    (lambda s: resume.trial_key("3", "C1"), r"participant = '3' is invalid"),
    (lambda s: resume.trial_key(3, "C9"), r"condition = 'C9' is invalid"),
    (lambda s: resume.describe(3), r"fn = 3 is invalid"),
    (lambda s: resume.params_hash({}), r"params = \{\} is invalid"),
    (lambda s: resume.count_kept(""), r"folder = '' is invalid"),
    (lambda s: resume.write_atomic(s.folder / "x.json", 3.5), r"text = 3.5 is invalid"),
    (lambda s: resume.TrialStore(s.folder, {}), r"manifest = \{\} is invalid"),
    (lambda s: s.load("../outside"), r"key = '../outside' is invalid"),
    (lambda s: s.save("P00_C1", [1.0]), r"record = \[1.0\] is invalid"),
    (lambda s: s.view("a/b"), r"prefix = 'a/b' is invalid"),
    (lambda s: power.n_trials([1], 2), r"each of ns = 1 is invalid"),
    (lambda s: power.n_trials([2], True), r"n_rep = True is invalid"),
])
def test_resume_refuses_bad_input(tmp_path, call, pattern):
    store = resume.TrialStore(tmp_path / "s", {"n": 2})
    with pytest.raises(ValueError, match=pattern):
        call(store)
    assert power.n_trials([2, 3], 2) == 4 * (2 + 3) * 2
