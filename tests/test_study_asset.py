"""The shipped default study table (assets/study_default.csv) is what the code produces now."""
import pandas as pd

from hrc import study

OBJECTIVE = ["participant", "condition", "order", "trial_seed", "v_avg", "assembly_time_s",
             "wheel_changes", "wait_human_s", "rms_sync", "safety_stops", "min_distance_m", "mean_trust"]


def test_shipped_study_matches_a_fresh_run():
    shipped = study.load_default_study()
    assert len(shipped) == 20 * 4 and shipped["finished"].all()
    live = study.run_study(n_participants=2, seed=0, workers=2, progress=False)
    cols = [c for c in OBJECTIVE if c in live.columns]
    pd.testing.assert_frame_equal(live[cols].reset_index(drop=True),
                                  shipped[shipped["participant"] < 2][cols].reset_index(drop=True),
                                  check_exact=False, rtol=1e-9)
