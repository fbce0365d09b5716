"""An installable package with one command line.

A wheel is built from a copy of the checkout (offline, no build isolation), installed into a fresh
virtual environment outside the checkout, and its ``hrc`` console script runs a short trial and a
2-participant study there: the data in ``hrc/assets/`` travels inside the wheel and is read through
``importlib.resources``, not from the checkout. The fresh environment reuses this environment's
installed dependencies (a ``.pth`` file; nothing is downloaded) but not its editable ``hrc``.
Also here: the in-process parts of the one command line (``fit-vref``, ``calibrate``'s checks).
"""
from __future__ import annotations

import json
import os
import re
import shutil
import site
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from hrc import __main__ as cli
from hrc import trust
from hrc.study import design as study
from hrc.study import reproducibility, response

ROOT = Path(__file__).resolve().parent.parent
ASSET_FILES = ["cross_machine.json", "paper_results.json", "response_model.json", "response_model_provenance.json",
               "sensitivity.json", "study_default.csv", "study_fixed_order.csv", "v_ref.json"]
PLAY_FILES = ["play/index.html", "play/play.css", "play/play.js"]    # hrc play's page
OBJECTIVE = ["participant", "condition", "order", "trial_seed", "v_avg", "assembly_time_s",
             "wheel_changes", "wait_human_s", "rms_sync", "safety_stops", "min_distance_m", "mean_trust"]


def _run(cmd, cwd, env=None, timeout=600) -> subprocess.CompletedProcess:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert proc.returncode == 0, f"{cmd} failed ({proc.returncode}):\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv, env, wheel, run): hrc's wheel installed into a fresh venv in a temporary folder; run: a
    working folder there, outside the checkout."""
    tmp = tmp_path_factory.mktemp("packaging")
    src = tmp / "src"                               # a copy, so the build leaves nothing in the checkout
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "hrc", src / "hrc", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "--no-cache-dir",
          "-q", "-w", tmp / "dist", "./src"], cwd=tmp)
    (wheel,) = (tmp / "dist").glob("hrc-*.whl")

    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], cwd=tmp)
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index", "--no-cache-dir",
          "-q", wheel],
         cwd=tmp)
    # the dependencies: this environment's site-packages as a plain path (its .pth files, among them
    # the editable hrc's finder, are not run), then cmeel's own path hook (placo, pinocchio)
    ours = Path(sysconfig.get_paths()["purelib"])
    fresh = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                      cwd=tmp).stdout.strip())
    (fresh / "_hrc_test_dependencies.pth").write_text(f"{ours}\nimport cmeel_pth\n")
    # hrc.baxter finds example-robot-data's files under site.getsitepackages(): link them there
    (fresh / "cmeel.prefix").symlink_to(ours / "cmeel.prefix", target_is_directory=True)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(PYTHONNOUSERSITE="1", MPLBACKEND="Agg", PYTHONHASHSEED="0",
               PATH=f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}")
    (tmp / "run").mkdir()
    return venv, env, wheel, tmp / "run"


def test_wheel_carries_the_data_and_the_console_script(installed):
    venv, env, wheel, run = installed
    names = zipfile.ZipFile(wheel).namelist()
    assert sorted(n.removeprefix("hrc/assets/") for n in names if n.startswith("hrc/assets/")) == sorted(ASSET_FILES + PLAY_FILES)
    assert not [n for n in names if n.startswith(("hrc_book/", "tests/", "chapters/"))]
    entry = [n for n in names if n.endswith("entry_points.txt")]
    assert "hrc = hrc.__main__:main" in zipfile.ZipFile(wheel).read(entry[0]).decode()
    probe = ("import json, hrc, hrc.stats, hrc.study.response, hrc.trust; print(json.dumps({'hrc': hrc.__file__, "
             "'assets': str(hrc.stats.ASSETS), 'model': str(hrc.study.response.MODEL_PATH), "
             "'v_ref': str(hrc.trust.V_REF_PATH)}))")
    where = json.loads(_run([venv / "bin" / "python", "-c", probe], cwd=run, env=env).stdout)
    for key in ("hrc", "assets", "model", "v_ref"):
        assert Path(where[key]).is_relative_to(venv), (key, where[key])     # not the checkout
        assert not Path(where[key]).resolve().is_relative_to(ROOT), (key, where[key])
    for name in ASSET_FILES + PLAY_FILES:                                   # the same bytes as shipped
        assert (Path(where["assets"]) / name).read_bytes() == (response.MODEL_PATH.parent / name).read_bytes()


def test_installed_hrc_runs_a_trial(installed):
    venv, env, wheel, run = installed
    proc = _run([venv / "bin" / "hrc", "trial", "--participant", "0", "--condition", "C3", "--max-time", "2",
                 "--out", "trial"], cwd=run, env=env)
    measures = json.loads(proc.stdout)
    assert measures["condition"] == "C3"
    out = run / "trial"
    assert sorted(p.name for p in out.iterdir()) == ["log.csv", "measures.json", "params.json", "run.json"]
    assert len(pd.read_csv(out / "log.csv")) == 200
    run_json = json.loads((out / "run.json").read_text())
    assert run_json["versions"]["hrc"] == "0.1.0" and run_json["condition"] == "C3"


def test_installed_hrc_runs_the_study(installed):
    """``hrc study`` with two participants in the installed package: its trials are the shipped table's
    rows within the measured cross-machine tolerance, with the same decisions (the v_ref, paper numbers
    and response model it reads are the package's own)."""
    venv, env, wheel, run = installed
    # the timeout guards against a hang, it times nothing: 8 trials took over 600 s at a load of 22 here
    _run([venv / "bin" / "hrc", "study", "--participants", "2", "--seed", "0", "--workers", "2", "--out", "study"],
         cwd=run, env=env, timeout=1800)
    out = run / "study"
    assert sorted(p.name for p in out.iterdir()) == ["anova.csv", "fig12.png", "reproduction.md", "study.csv"]
    df = pd.read_csv(out / "study.csv")
    same = reproducibility.compare_with_shipped(df).check()
    assert set(OBJECTIVE) - set(reproducibility.KEYS) <= set(same.diff.index)
    print(same.in_words())


def test_python_m_hrc_is_the_one_command_line():
    """``python -m hrc.study.design`` and ``python -m hrc.trust`` are no command lines any more: the
    calibration and the v_ref refit are ``hrc calibrate`` and ``hrc fit-vref``."""
    assert not hasattr(study, "main")
    for module in (study, trust):
        assert "__main__" not in Path(module.__file__).read_text()


# --------------------------------------------------------------------------- fit-vref, calibrate
def test_fit_vref_writes_the_shipped_series(tmp_path, capsys):
    """``hrc fit-vref`` into a file of its own: the shipped v_ref.json is what it computes now."""
    out = tmp_path / "v.json"
    assert cli.main(["fit-vref", "--v-ref", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.json"]         # no temporary left
    fresh, shipped = json.loads(out.read_text()), json.loads(trust.V_REF_PATH.read_text())
    assert fresh.keys() == shipped.keys()
    for key in ("a0", "cos", "sin"):
        assert fresh[key] == pytest.approx(shipped[key], abs=1e-9)


@pytest.mark.parametrize("argv, pattern", [
    (["fit-vref", "--v-ref", "{tmp}/no/such/v.json"], r"--v-ref .* is invalid: must be a file in an existing folder"),
    (["fit-vref", "--v-ref", "{tmp}"], r"--v-ref .* is invalid"),
    (["calibrate", "--model", "{tmp}/no/such/m.json"], r"m\.json is invalid: must be a file in an existing folder"),
    (["calibrate", "--save-study", "{tmp}"], r"is invalid: must be a file in an existing folder"),
    (["calibrate", "--save-fixed", "{tmp}/no/f.csv"], r"f\.csv is invalid"),
])
def test_file_targets_are_checked_before_any_work(tmp_path, capsys, monkeypatch, argv, pattern):
    calls = []
    monkeypatch.setattr(study, "run_study", lambda *a, **k: calls.append(a))
    monkeypatch.setattr(trust, "refit_v_ref_asset", lambda *a, **k: calls.append(a))
    assert cli.main([a.format(tmp=tmp_path) for a in argv]) == 2
    assert re.search(pattern, capsys.readouterr().err)
    assert calls == [] and list(tmp_path.iterdir()) == []


def test_site_packages_of_this_environment_hold_the_dependencies():
    """The fixture's assumption: this interpreter's purelib is where numpy and cmeel's prefix live."""
    ours = Path(sysconfig.get_paths()["purelib"])
    assert (ours / "cmeel.prefix").is_dir() and (ours / "cmeel_pth.py").is_file()
    assert str(ours) in site.getsitepackages()
