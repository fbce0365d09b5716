"""The shipped default study table (assets/study_default.csv) is what the code produces now."""
import pandas as pd

from hrc import study

OBJECTIVE = ["participant", "condition", "order", "trial_seed", "v_avg", "assembly_time_s",
             "wheel_changes", "wait_human_s", "rms_sync", "safety_stops", "min_distance_m", "mean_trust"]


def test_shipped_study_matches_a_fresh_cli_run(tmp_path):
    """``python -m hrc study`` end to end with two participants: its rows equal the shipped table's
    (so the asset is current), and it writes the four files, the table's columns and the
    reproduction report with its robustness section."""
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
    cols = [c for c in OBJECTIVE if c in df.columns]
    pd.testing.assert_frame_equal(df[cols], shipped[shipped["participant"] < 2][cols].reset_index(drop=True),
                                  check_exact=False, rtol=1e-9)
    report = (out / "reproduction.md").read_text()
    assert "Bonferroni C1-C2 significant" in report and "How robust is each questionnaire decision?" in report
    assert "all of the above" in report


def test_shipped_fixed_order_table_is_current():
    """The fixed-order comparison table (participants 0 and 1 re-run in the order C1..C4) is what
    the code produces now, and it shares the Williams table's trial seeds per participant and
    condition (only the practice before each trial differs)."""
    fresh = study.run_study(n_participants=2, seed=0, workers=2, order="fixed", progress=False)
    shipped = study.load_fixed_order_study()
    assert len(shipped) == 20 * 4 and (shipped["sequence"] == "C1-C2-C3-C4").all()
    cols = [c for c in OBJECTIVE if c in fresh.columns]
    pd.testing.assert_frame_equal(fresh[cols], shipped[shipped["participant"] < 2][cols].reset_index(drop=True),
                                  check_exact=False, rtol=1e-9)
    williams = study.load_default_study()
    key = ["participant", "condition"]
    both = williams[key + ["trial_seed"]].merge(shipped[key + ["trial_seed"]], on=key)
    assert (both.trial_seed_x == both.trial_seed_y).all()
