"""hrc.study.reproducibility: tolerances from the measured spread, the comparison of fresh trials with shipped
rows (and its words), the decisions, the spread's bookkeeping and the provenance ``hrc calibrate`` writes.
The measurement itself (minutes of trials under several BLAS kernels) is ``MEASURE_COMMAND``; here its
pieces run on hand-made inputs whose answers are worked out by hand."""
import json
import re
from pathlib import Path

import pytest

from hrc import __main__ as cli
from hrc.study import calibration, reproducibility, response
from hrc.study import design as study

ROOT = Path(__file__).resolve().parent.parent
SPREAD = {"measures": {"v_avg": {"max_abs": 1e-8, "max_rel": 2e-8}, "wheel_changes": {"max_abs": 0.0, "max_rel": 0.0}},
          "calibration": {"max_share_of_step": 1e-4}}


@pytest.fixture(scope="module")
def rows():
    """The shipped rows of participants 0 and 1 (8 trials)."""
    df = study.load_default_study()
    return df[df.participant < 2].reset_index(drop=True)


def test_tolerances_are_safety_times_the_measured_spread():
    assert reproducibility.tolerances(SPREAD) == {"v_avg": pytest.approx(1e-7), "wheel_changes": 0.0}
    assert reproducibility.tolerances(SPREAD, safety=3) == {"v_avg": pytest.approx(3e-8), "wheel_changes": 0.0}
    # one share of an answer step for every instrument: workload steps by 5, trust and usability by 1
    assert reproducibility.model_tolerances(SPREAD) == pytest.approx({"workload": 5e-3, "trust": 1e-3,
                                                                      "usability": 1e-3})


def test_identical_rows_are_identical_in_words(rows):
    same = reproducibility.Comparison(rows, rows.sample(frac=1, random_state=1), spread=SPREAD).check()
    assert same.ok and same.n_trials == 8 and (same.diff["max_abs"] == 0).all()
    assert "identical to the shipped rows, digit for digit" in same.in_words()
    assert "every ANOVA, sphericity and Bonferroni decision is the same" in same.in_words()


def test_a_round_off_difference_within_the_tolerance_passes_and_is_told(rows):
    fresh = rows.copy()
    i = fresh.index[(fresh.participant == 1) & (fresh.condition == "C3")][0]
    fresh.loc[i, "v_avg"] += 5e-8                          # half the tolerance of 10 x 1e-8
    same = reproducibility.Comparison(fresh, rows, spread=SPREAD).check()
    assert same.diff.loc["v_avg", "max_abs"] == pytest.approx(5e-8, rel=1e-6)
    assert same.diff.loc["v_avg", "trials_differing"] == 1
    words = same.in_words()
    rel = 5e-8 / rows.loc[i, "v_avg"]                      # a v_avg in (0.05, 1): rel in (5e-8, 1e-6)
    assert "v_avg (participant 1, C3)" in words
    assert f"agree to about {6 if rel >= 1e-7 else 7} significant digits" in words
    assert f"one part in {reproducibility._in_words(1 / rel)}" in words and "all within" in words


@pytest.mark.parametrize("column, delta, pattern", [
    ("v_avg", 2e-7, r"v_avg: .* \(participant 1, C3\), \|difference\| 2e-07 > tolerance 1e-07"),
    ("wheel_changes", 1, r"wheel_changes: .* \|difference\| 1 > tolerance 0"),
])
def test_a_difference_beyond_the_tolerance_fails_loudly(rows, column, delta, pattern):
    fresh = rows.copy()
    i = fresh.index[(fresh.participant == 1) & (fresh.condition == "C3")][0]
    fresh.loc[i, column] += delta
    same = reproducibility.Comparison(fresh, rows, spread=SPREAD, with_decisions=False)
    assert not same.ok
    with pytest.raises(AssertionError, match=pattern) as err:
        same.check()
    assert "python -m hrc calibrate" in str(err.value) and "NOT all within" in same.in_words()


def test_other_trials_are_refused(rows):
    with pytest.raises(AssertionError, match="are not the shipped rows"):
        reproducibility.Comparison(rows[rows.participant == 0], rows[rows.participant == 1], spread=SPREAD)
    with pytest.raises(ValueError, match="must be a study table"):
        reproducibility.Comparison(rows.drop(columns="condition"), rows, spread=SPREAD)


def test_decisions_that_differ_are_named():
    """Centring v_avg per condition (each column minus its mean, plus the grand mean) leaves the four
    condition means equal, so by hand F = 0 and every Bonferroni t = 0: the velocity omnibus test and
    all its pairs are not significant; nothing else changes."""
    df = study.load_default_study()
    flat = df.copy()
    flat["v_avg"] = df.v_avg - df.groupby("condition").v_avg.transform("mean") + df.v_avg.mean()
    before = reproducibility.decisions(df)
    after = reproducibility.decisions(flat)
    assert not after["velocity: omnibus significant"]
    assert not after[[k for k in after.index if k.startswith("velocity: Bonferroni")]].any()
    differ = reproducibility.different_decisions(df, flat)
    assert differ and all(k.startswith("velocity: ") for k in differ)
    assert set(differ) == {k for k in before.index if before[k] != after[k]}
    assert ("velocity: omnibus significant" in differ) == before["velocity: omnibus significant"]


def test_the_spread_keeps_the_largest_difference_and_its_trial(rows):
    other = rows.copy()
    other.loc[3, "v_avg"] += 3e-8
    other.loc[5, "v_avg"] += 1e-8
    ref = {"williams": rows, "fixed": None}
    spread = reproducibility._spread(ref, {"Sandybridge": {"williams": other, "fixed": None}})
    v = spread["v_avg"]
    assert v["max_abs"] == pytest.approx(3e-8, rel=1e-6) and v["trials_differing"] == 2 and v["comparisons"] == 8
    assert (v["worst"]["participant"], v["worst"]["condition"]) == (int(rows.participant[3]), rows.condition[3])
    assert v["worst"]["kernel"] == "Sandybridge" and spread["wheel_changes"]["max_abs"] == 0
    other.loc[0, "trial_seed"] += 1
    with pytest.raises(AssertionError, match="trial_seed differ"):
        reproducibility._spread(ref, {"Sandybridge": {"williams": other, "fixed": None}})


def test_calibrate_writes_the_provenance_of_its_files(tmp_path, monkeypatch, rows):
    """``hrc calibrate`` into files of its own: beside the model, the provenance with each file's sha256,
    the arguments, the fingerprints and the machine (the physics and the fit stubbed: this checks the
    bookkeeping)."""
    monkeypatch.setattr(study, "run_study", lambda *a, **k: rows.copy())
    monkeypatch.setattr(calibration, "calibrate", lambda *a, **k: response.load_model())
    model, table = tmp_path / "m.json", tmp_path / "s.csv"
    assert cli.main(["calibrate", "--participants", "2", "--seed", "3", "--model", str(model),
                     "--save-study", str(table)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.json", "m_provenance.json", "s.csv"]
    prov = json.loads((tmp_path / "m_provenance.json").read_text())
    assert prov["files"] == {"model": {"name": "m.json", "sha256": reproducibility.file_sha256(model)},
                             "study": {"name": "s.csv", "sha256": reproducibility.file_sha256(table)}}
    assert prov["arguments"] == {"participants": 2, "seed": 3} and prov["command"] == response.REFIT_COMMAND
    assert prov["params_sha256"] == reproducibility.params_sha256()
    assert re.fullmatch(r"[0-9a-f]{64}", prov["code_sha256"]) and prov["machine"]["machine"]
    assert set(reproducibility.ENV_VARS) == set(prov["machine"]["env"])


def test_the_measure_command_checks_its_arguments(tmp_path, capsys):
    for argv, msg in ((["measure", "--participants", "1", "--out", str(tmp_path / "x.json")], "--participants"),
                      (["measure", "--out", str(tmp_path)], "must be a file in an existing folder"),
                      (["measure", "--out", str(tmp_path / "no" / "x.json")], "must be a file in an existing folder"),
                      (["measure", "--jobs", "0", "--out", str(tmp_path / "x.json")], "--jobs")):
        assert reproducibility.main(argv) == 2
        assert msg in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_numbers_in_words():
    assert [reproducibility._in_words(x) for x in (950, 2.08e6, 1.5e7, 3.2e9)] == \
        ["950", "2 million", "15 million", "3 billion"]


def test_the_makefile_sets_the_thread_counts():
    """What README's Reproducibility section says the Makefile sets (one BLAS/OpenMP thread)."""
    text = (ROOT / "Makefile").read_text()
    for var in reproducibility.THREAD_VARS:
        assert re.search(rf"^export {var} \?= 1$", text, re.M), var
