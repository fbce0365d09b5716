"""The shipped study tables (assets/study_default.csv, study_fixed_order.csv) are what the code produces now.

Across machines "what the code produces" is within round-off: a fresh run is compared with the shipped
rows within the tolerance measured between BLAS kernels (``hrc.study.reproducibility``, SAFETY x the spread in
assets/cross_machine.json) and every decision must be the same; on the machine that wrote them the rows
are identical. The provenance beside the model says what wrote the three files."""
import pandas as pd

from hrc.study import design as study
from hrc.study import reproducibility, response

OBJECTIVE = ["participant", "condition", "order", "trial_seed", "v_avg", "assembly_time_s",
             "wheel_changes", "wait_human_s", "rms_sync", "safety_stops", "min_distance_m", "mean_trust"]


def test_shipped_study_matches_a_fresh_cli_run(tmp_path):
    """``python -m hrc study`` end to end with two participants: its rows are the shipped table's within
    the measured cross-machine tolerance, with the same decisions (so the asset is current), and it
    writes the four files, the table's columns and the reproduction report with its robustness section."""
    from hrc import __main__ as cli

    out = tmp_path / "study"
    assert cli.main(["study", "--participants", "2", "--seed", "0", "--workers", "2", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["anova.csv", "fig12.png", "reproduction.md", "study.csv"]
    df = pd.read_csv(out / "study.csv")
    for col in ("participant", "condition", "order", "v_avg", "assembly_time_s", "workload_tlx", "trust_jian",
                "usability_ibm"):
        assert col in df.columns
    assert sorted(df.condition.unique()) == ["C1", "C2", "C3", "C4"] and len(df) == 8
    shipped = study.load_default_study()
    assert len(shipped) == 20 * 4 and shipped["finished"].all()
    same = reproducibility.compare_with_shipped(df).check()
    assert set(OBJECTIVE) - set(reproducibility.KEYS) <= set(same.diff.index)   # every objective measure compared
    print(same.in_words())
    report = (out / "reproduction.md").read_text()
    assert "Bonferroni C1-C2 significant" in report and "How robust is each questionnaire decision?" in report
    assert "all of the above" in report


TRAINED = ["a_hat", "b_hat", "c_hat", "T_min"]
"""The columns of a study row that its participant's training block decides."""


def trained_as_in_the_williams_table(participant, ss, params, trial_fn) -> dict:
    """A ``training_fn`` for ``run_study``: the participant's training outcome as the shipped Williams
    table records it, instead of simulating the block again. The block is the same under either order
    (it comes from the participant's own stream, before any trial), and
    test_shipped_study_matches_a_fresh_cli_run runs participants 0 and 1's blocks live against these
    columns; a picklable module function, as the study's process pool needs."""
    rows = study.load_default_study()
    row = rows[rows.participant == participant.index].iloc[0]
    return {k: float(row[k]) for k in TRAINED}


def test_shipped_fixed_order_table_is_current():
    """The fixed-order comparison table (participants 0 and 1 re-run in the order C1..C4) is what
    the code produces now (within the measured tolerance, same decisions), and it shares the Williams
    table's trial seeds and training outcomes per participant and condition (only the practice before
    each trial differs). The training blocks are not simulated a second time here: their outcome is
    read from the Williams table (checked live by the test above), and the fixed-order table's own
    training columns must equal those exactly."""
    fresh = study.run_study(n_participants=2, seed=0, workers=2, order="fixed", progress=False,
                            training_fn=trained_as_in_the_williams_table)
    shipped = study.load_fixed_order_study()
    assert len(shipped) == 20 * 4 and (shipped["sequence"] == "C1-C2-C3-C4").all()
    print(reproducibility.compare_with_shipped(fresh, fixed=True).check().in_words())
    williams = study.load_default_study()
    key = ["participant", "condition"]
    both = williams[key + ["trial_seed"] + TRAINED].merge(shipped[key + ["trial_seed"] + TRAINED], on=key)
    assert len(both) == 20 * 4
    for col in ["trial_seed"] + TRAINED:
        assert (both[f"{col}_x"] == both[f"{col}_y"]).all(), col


def test_shipped_tables_carry_their_provenance():
    """The model and both tables were written together by the refit command (the provenance holds each
    file's sha256, so none was edited or replaced alone since), with today's parameters, for the default
    study (20 participants, seed 0); and it says which machine and BLAS wrote them."""
    prov = reproducibility.load_provenance()
    assert prov["command"] == response.REFIT_COMMAND
    assert prov["arguments"] == {"participants": 20, "seed": 0}
    paths = {"model": response.MODEL_PATH, "study": study.STUDY_PATH, "fixed": study.FIXED_PATH}
    assert sorted(prov["files"]) == sorted(paths)
    for role, path in paths.items():
        assert prov["files"][role] == {"name": path.name, "sha256": reproducibility.file_sha256(path)}, \
            f"{path.name} is not the file {response.REFIT_COMMAND!r} wrote: rerun it"
    assert prov["params_sha256"] == reproducibility.params_sha256(), \
        f"the parameters changed since the tables were written: rerun {response.REFIT_COMMAND!r}"
    assert prov["machine"]["cpu"] and prov["blas"], "the provenance names the machine and its BLAS"


def test_the_measured_spread_is_of_these_tables():
    """The cross-machine spread the tolerances come from was measured on today's parameters, against
    the shipped rows (its default kernel's trials are the shipped ones within its own tolerance), over
    at least one other kernel and every decision equal; and it is round-off: no continuous measure
    moved by 1e-5 of itself (a larger spread would mean a threshold flipped and must be looked at, not
    absorbed into a tolerance)."""
    spread = reproducibility.load_spread()
    assert spread["params_sha256"] == reproducibility.params_sha256(), \
        f"the parameters changed since the spread was measured: rerun {reproducibility.MEASURE_COMMAND!r}"
    assert len(spread["kernels_compared"]) >= 1 and spread["decisions"]["all_equal"]
    assert spread["trials"]["williams"] >= 8 and spread["trials"]["fixed"] >= 8
    assert set(OBJECTIVE) - set(reproducibility.KEYS) <= set(spread["measures"])
    assert max(m["max_rel"] for m in spread["measures"].values()) < 1e-5, spread["measures"]
    assert spread["default_vs_shipped_rows"]["within_tolerance"], spread["default_vs_shipped_rows"]
