"""A trial is a record you can replay: Params round-trips through JSON (nested, typed, validated on
load), ``hrc trial`` writes it as params.json beside run.json, ``hrc trial --params`` re-runs it to the
same log.csv byte for byte, and ``--html`` writes the self-contained 3D replay."""
from __future__ import annotations

import base64
import dataclasses
import json
import re
import shlex

import pytest
import umsgpack

from hrc import __main__ as cli
from hrc.params import DEFAULT, Params


# --------------------------------------------------------------------------- Params <-> JSON
def _variant() -> Params:
    return dataclasses.replace(
        DEFAULT, mpc=dataclasses.replace(DEFAULT.mpc, N=12, Q=0.1 + 0.2, backend="cvxpy"),
        paths=dataclasses.replace(DEFAULT.paths, table=((0.0, "safe"), (0.7, "efficient"))),
        cell=dataclasses.replace(DEFAULT.cell, shared_ws=(0.68, 0.3 + 1e-12, -0.1)))


@pytest.mark.parametrize("params", [DEFAULT, _variant()], ids=["default", "variant"])
def test_params_round_trip_through_json(params):
    d = params.to_dict()
    assert set(d) == {f.name for f in dataclasses.fields(Params)}
    assert Params.from_dict(d) == params
    text = params.to_json()
    assert Params.from_json(text) == params                     # every bit of every float
    assert json.loads(text) == json.loads(json.dumps(d))
    assert Params.from_json(text).to_json() == text


def test_params_from_dict_keeps_defaults_and_converts_types():
    p = Params.from_dict({"mpc": {"N": 10}, "control": {"K": 1}, "cell": {"human_ws": [0.78, 0.22, -0.15]}})
    assert p.mpc.N == 10 and p.mpc.Q == DEFAULT.mpc.Q and p.task == DEFAULT.task
    assert isinstance(p.control.K, float) and p.control.K == 1.0
    assert p.cell.human_ws == (0.78, 0.22, -0.15)
    assert Params.from_dict({}) == DEFAULT


@pytest.mark.parametrize("text, pattern", [
    ('{"mpc": {"NN": 3}}', r"f\.json: unknown field\(s\) \['mpc\.NN'\]; mpc has \["),
    ('{"mpcc": {}}', r"f\.json: unknown parameter group\(s\) \['mpcc'\]"),
    ('{"mpc": {"N": 1.5}}', r"f\.json: mpc\.N = 1\.5 is invalid: must be an integer"),
    ('{"mpc": {"N": true}}', r"mpc\.N = True is invalid: must be an integer"),
    ('{"mpc": {"Q": "1"}}', r"mpc\.Q = '1' is invalid: must be a number"),
    ('{"mpc": {"Q": false}}', r"mpc\.Q = False is invalid: must be a number"),
    ('{"mpc": {"solver": 3}}', r"mpc\.solver = 3 is invalid: must be a string"),
    ('{"cell": {"shared_ws": 0.5}}', r"cell\.shared_ws = 0\.5 is invalid: must be a list"),
    ('{"paths": {"table": 0.5}}', r"paths\.table = 0\.5 is invalid: must be a list or null"),
    ('{"mpc": {"N": 0}}', r"f\.json: MPCParams\.N = 0 is invalid"),             # __post_init__'s rules
    ('{"cell": {"shared_ws": [1, 2]}}', r"CellParams\.shared_ws = \(1, 2\) is invalid: must be a 3-tuple"),
    ('{"control": {"rho1": 0.7}}', r"f\.json: ControlParams\.rho1 \+ rho2"),
    ('{"mpc": {"Q": NaN}}', r"f\.json: not valid JSON \(NaN is not a finite number\)"),
    ('{"mpc": ', r"f\.json: not valid JSON"),
    ('[1, 2]', r"f\.json: must be a JSON object"),
    ('{"mpc": [1]}', r"f\.json: mpc must be a JSON object"),
])
def test_params_from_json_refuses_bad_fields(text, pattern):
    with pytest.raises(ValueError, match=pattern):
        Params.from_json(text, source="f.json")


def test_params_from_json_refuses_a_non_string():
    with pytest.raises(ValueError, match="must be a str"):
        Params.from_json({"mpc": {}})


# --------------------------------------------------------------------------- hrc trial as a record
TRIAL = ["trial", "--participant", "3", "--condition", "C4", "--seed", "1", "--max-time", "3"]


def test_trial_reruns_from_its_params_json_byte_for_byte(tmp_path, capsys):
    """A short C4 trial under non-default parameters (a partial --params file), then the re-run that
    its run.json names, from its params.json: the same log.csv, byte for byte."""
    custom = tmp_path / "custom.json"
    custom.write_text('{"mpc": {"N": 12}, "trust": {"T0": 0.7}}')
    first = tmp_path / "first"
    assert cli.main([*TRIAL, "--params", str(custom), "--out", str(first)]) == 0
    assert sorted(p.name for p in first.iterdir()) == ["log.csv", "measures.json", "params.json", "run.json"]
    params = Params.from_json((first / "params.json").read_text())
    assert params.mpc.N == 12 and params.trust.T0 == 0.7 and params.control == DEFAULT.control
    assert (first / "params.json").read_text() == params.to_json()
    run = json.loads((first / "run.json").read_text())
    assert {k: run[k] for k in ("participant", "population", "population_seed", "condition", "seed",
                                "max_time_s", "params")} == {
        "participant": 3, "population": 20, "population_seed": 1, "condition": "C4", "seed": 1,
        "max_time_s": 3.0, "params": "params.json"}
    assert run["versions"]["numpy"]
    rerun = shlex.split(run["rerun"])
    assert rerun[:4] == ["python", "-m", "hrc", "trial"]
    assert rerun[rerun.index("--params") + 1] == str(first / "params.json")
    again = tmp_path / "first-rerun"
    assert rerun[rerun.index("--out") + 1] == str(again)
    capsys.readouterr()
    assert cli.main(rerun[3:]) == 0
    assert (again / "log.csv").read_bytes() == (first / "log.csv").read_bytes()
    assert (again / "params.json").read_bytes() == (first / "params.json").read_bytes()
    assert json.loads((again / "run.json").read_text())["log_csv_sha256"] == run["log_csv_sha256"]
    assert json.loads(capsys.readouterr().out)["condition"] == "C4"      # the measures, as before


@pytest.mark.parametrize("extra, pattern", [
    (["--params", "{tmp}/missing.json"], r"missing\.json"),
    (["--params", "{tmp}/bad.json"], r"--params .*bad\.json: unknown field\(s\) \['mpc\.NN'\]"),
    (["--max-time", "0.001"], r"--max-time 0\.001 is invalid: must be >= Ts_clik"),
    (["--html", "{tmp}/no/such/folder/x.html"], r"--html .* is invalid: must be a file in an existing folder"),
    (["--html", "{tmp}"], r"--html .* is invalid"),
    (["--html", "{tmp}/out/log.csv"], r"log\.csv is one of the trial's own files"),
])
def test_trial_record_options_refuse_bad_input(tmp_path, capsys, extra, pattern):
    (tmp_path / "bad.json").write_text('{"mpc": {"NN": 3}}')
    extra = [e.format(tmp=tmp_path) for e in extra]
    before = sorted(tmp_path.iterdir())
    assert cli.main([*TRIAL, *extra, "--out", str(tmp_path / "out")]) == 2
    assert re.search(pattern, capsys.readouterr().err)
    assert sorted(tmp_path.iterdir()) == before                # nothing written


def test_max_time_is_checked_by_the_parser(capsys):
    for bad in ("abc", "-1", "inf", "nan"):
        with pytest.raises(SystemExit):
            cli.parser().parse_args([*TRIAL[:-2], "--max-time", bad, "--out", "x"])
        assert "--max-time" in capsys.readouterr().err


def test_trial_html_is_a_self_contained_replay(tmp_path, capsys):
    """--html FILE writes the meshcat replay beside (not inside) --out; no external URL; the recorded
    animation and the faces are in it."""
    page = tmp_path / "replay.html"
    assert cli.main([*TRIAL[:-1], "2", "--out", str(tmp_path / "out"), "--html", str(page)]) == 0
    assert f"3D replay written to {page}" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "replay.html"]   # no temporary left
    html = page.read_text()
    assert len(html) > 1_000_000                                                  # meshes and viewer inlined
    refs = re.findall(r"""(?:src|href)\s*=\s*["']?([^"'\s>]+)""", html, flags=re.I)
    assert not [r for r in refs if re.match(r"(https?:)?//", r)], refs
    assert not re.search(r"<script[^>]*\ssrc=", html, flags=re.I)
    assert "MeshCat.Viewer" in html
    # the page replays meshcat commands: the cell's objects, then the trial's animation
    blob = re.search(r"var hrcCommands = \[\n(.*?)\n\];", html, flags=re.S).group(1)
    commands = [umsgpack.unpackb(base64.b64decode(s.strip().strip('"'))) for s in blob.split(",\n")]
    kinds = [c["type"] for c in commands]
    assert kinds.count("set_object") > 20 and kinds[-1] == "set_animation"
    clips = {a["path"]: a["clip"] for a in commands[-1]["animations"]}
    assert any(p.endswith("/face/happy") for p in clips) and any("/robot/" in p for p in clips)
    assert any(p.endswith("/hand") for p in clips)
    frames = {key["time"] for clip in clips.values() for track in clip["tracks"] for key in track["keys"]}
    assert max(frames) >= 19                        # 2 s of trial at 10 frames per second: 21 frames
