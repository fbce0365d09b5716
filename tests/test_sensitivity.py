"""hrc sensitivity (issue 33): the Morris screening of the chosen parameters.

The analysis is checked against answers worked out by hand (elementary effects of a linear and of a
product function on SALib's own design, the flips of a step function, S_scale's equal-effect value
at another v_phys), the run for determinism (a tiny design on 1 process and on a 2-worker dask
LocalCluster gives the same table) and for resuming, and the doors for bad input.
"""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from hrc import params as hparams
from hrc.study import sensitivity as sens

TWO = ["v_phys", "share_experience"]
TINY = {"n_participants": 4, "seed": 0, "max_time": 2.0, "n_draws": 10, "refine": 0}
"""A tiny design: 2 factors, 2 trajectories (6 points, 2 of them with distinct trials), 4
participants, 2 s trials, 10 answer draws and the response model's fit without refinement passes
(the plumbing, not the study: training identifies nothing, assembly time is the cut and its test
undefined)."""


# --------------------------------------------------------------------------- the design and the analysis
def test_design_is_a_morris_design_on_the_grid():
    d = sens.morris_design(["v_phys", "pace_cv", "n_training"], trajectories=3, seed=1)
    assert d.shape == (3 * 4, 3)
    # every value on the 4-level grid of its range; the integer factor's levels are 9, 11, 13, 15
    for n in d.columns:
        f = sens.FACTORS[n]
        grid = f.lo + (f.hi - f.lo) * np.arange(4) / 3
        assert np.isclose(d[n].to_numpy(float)[:, None], grid[None, :]).any(axis=1).all()
    assert set(d["n_training"]) <= {9, 11, 13, 15}
    assert len(sens.steps(d)) == 3 * 3                       # k steps per trajectory, one factor each
    assert d.equals(sens.morris_design(["v_phys", "pace_cv", "n_training"], trajectories=3, seed=1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_factor_design_stays_in_its_box(seed):
    # SALib's scaling put mocap_noise's top level at 0.005000000000000001, outside [0.0005, 0.005]: the shipped
    # command (all factors, 2 trajectories, seed 0) then refused its own design. Bounds are hit exactly.
    d = sens.morris_design(None, trajectories=2, seed=seed)
    assert d.equals(sens._check_design(d))
    for n in d.columns:
        f = sens.FACTORS[n]
        assert d[n].min() >= f.lo and d[n].max() <= f.hi
        grid = f.lo + (f.hi - f.lo) * np.arange(4) / 3
        assert np.isclose(d[n].to_numpy(float)[:, None], grid[None, :], rtol=0, atol=1e-12 * (f.hi - f.lo)).any(axis=1).all()


def test_morris_mu_star_of_a_linear_function_by_hand():
    # y = 10 v_phys - 5 pace_cv: on [0, 1]-scaled factors the elementary effect of v_phys is
    # 10 x (0.5 - 0.3) = 2 and of pace_cv -5 x (0.30 - 0.12) = -0.9 at every step, so mu = mu* = those, sigma = 0
    d = sens.morris_design(["v_phys", "pace_cv"], trajectories=4, seed=3)
    y = pd.DataFrame({"y": 10 * d["v_phys"] - 5 * d["pace_cv"]})
    ind = sens.morris_indices(d, y).set_index("factor")
    assert ind.loc["v_phys", "mu"] == pytest.approx(2.0, abs=1e-9)
    assert ind.loc["pace_cv", "mu"] == pytest.approx(-0.9, abs=1e-9)
    assert ind.loc["pace_cv", "mu_star"] == pytest.approx(0.9, abs=1e-9)
    assert ind["sigma"].abs().max() < 1e-9


def test_morris_of_a_product_next_to_our_elementary_effects():
    # y = v_phys x pace_cv: the elementary effect of v_phys is 0.2 x pace_cv at the step's point, so
    # mu* is 0.2 x the mean pace_cv over the v_phys steps, worked out from the design here; SALib's
    # analysis and our elementary_effects must both give it
    d = sens.morris_design(["v_phys", "pace_cv"], trajectories=6, seed=5)
    y = (d["v_phys"] * d["pace_cv"]).to_numpy()
    by_hand = [0.2 * d["pace_cv"].iloc[a] for a, b, n in sens.steps(d) if n == "v_phys"]
    ee = sens.elementary_effects(d, y)
    assert np.allclose(np.sort(ee["v_phys"]), np.sort(by_hand))
    ind = sens.morris_indices(d, pd.DataFrame({"y": y})).set_index("factor")
    assert ind.loc["v_phys", "mu_star"] == pytest.approx(np.mean(np.abs(by_hand)), rel=1e-9)
    assert ind.loc["v_phys", "sigma"] == pytest.approx(np.std(by_hand, ddof=1), rel=1e-9)


def test_flips_of_a_step_decision():
    # a decision that agrees with the paper iff v_phys > 0.4: it flips exactly at the v_phys steps
    # that cross 0.4, never at a pace_cv step
    d = sens.morris_design(["v_phys", "pace_cv"], trajectories=6, seed=7)
    out = pd.DataFrame({"decision|velocity|omnibus significant": (d["v_phys"] > 0.4).astype(float)})
    fl = sens.flips(d, out)
    crossing = [(a, b) for a, b, n in sens.steps(d) if n == "v_phys"
                and (d["v_phys"].iloc[a] > 0.4) != (d["v_phys"].iloc[b] > 0.4)]
    assert len(fl) == len(crossing) > 0
    assert set(fl["factor"]) == {"v_phys"}
    assert all((r["to"] > 0.4) == bool(r["agree_after"]) for _, r in fl.iterrows())
    h = sens.holds_share(out).iloc[0]
    assert h["holds_share"] == pytest.approx(float((d["v_phys"] > 0.4).mean()))


def test_s_scale_follows_v_phys_by_its_rule():
    # eq. (13)'s gain is Ts v_phys / (2 r l): the equal-effect scale is proportional to v_phys, so at
    # 0.5 m/s it is 0.5 / 0.4 of the default's 0.1835 (params' source text), and the factor doubles it
    p = sens.point_params({"v_phys": 0.5, "S_scale_factor": 0.0})
    assert p.mpc.S_scale == pytest.approx(0.1835 * 0.5 / 0.4, rel=2e-3)
    assert sens.point_params({"v_phys": 0.5, "S_scale_factor": 1.0}).mpc.S_scale == pytest.approx(2 * p.mpc.S_scale)
    q = sens.point_params({"pace_cv": 0.12, "L_S": 0.2, "n_training": 9, "mocap_dropout": 0.0})
    assert (q.human.pace_cv, q.emotion.L_S, q.task.n_training, q.mocap.dropout) == (0.12, 0.2, 9, 0.0)
    assert sens.point_params({}).mpc.S_scale == pytest.approx(hparams.DEFAULT.mpc.S_scale, rel=2e-3)


def test_every_factor_has_a_reasoned_range():
    for f in sens.FACTORS.values():
        assert f.why.startswith("chosen range:") and f.lo <= f.default <= f.hi
    assert 10 <= len(sens.FACTORS) <= 15
    assert {f.stage for f in sens.FACTORS.values()} == {"trials", "answers"}


# --------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kw, msg", [
    ({"names": ["v_phys", "nope"]}, "distinct names"),
    ({"names": ["v_phys"]}, "at least two"),
    ({"names": "v_phys"}, "list of factor names"),
    ({"names": TWO, "trajectories": 1}, "trajectories"),
    ({"names": TWO, "levels": 1}, "levels"),
])
def test_design_bad_input(kw, msg):
    with pytest.raises(ValueError, match=msg):
        sens.morris_design(**kw)


def test_run_bad_input():
    d = sens.morris_design(TWO, 2, 0)
    with pytest.raises(ValueError, match="design column v_phys"):
        sens.run_sensitivity(d.assign(v_phys=0.9))
    with pytest.raises(ValueError, match="non-empty DataFrame"):
        sens.run_sensitivity(pd.DataFrame())
    with pytest.raises(ValueError, match="n_participants"):
        sens.run_sensitivity(d, n_participants=3)
    with pytest.raises(ValueError, match="executor"):
        sens.run_sensitivity(d, executor=object())
    with pytest.raises(ValueError, match="not a Morris design"):
        sens.elementary_effects(d.iloc[[0, 2, 1]].reset_index(drop=True), np.zeros(3))


def test_cli_bad_factors(tmp_path, capsys):
    from hrc.__main__ import main

    assert main(["sensitivity", "--factors", "v_phys,warp_drive", "--out", str(tmp_path / "o")]) == 2
    assert "--factors" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:                 # argparse refuses it before any work, exit code 2
        main(["sensitivity", "--participants", "3", "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and "Mauchly" in capsys.readouterr().err
    assert main(["sensitivity", "--trajectories", "500", "--out", str(tmp_path / "o")]) == 2
    assert "at most 200" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- the run
@pytest.fixture(scope="module")
def serial():
    return sens.run_sensitivity(sens.morris_design(TWO, 2, 0), executor=None, **TINY)


def test_tiny_run_shapes(serial):
    out, cost = serial["outputs"], serial["cost"]
    assert len(out) == 6 and cost["trial_points"] == 2 and cost["trials"] == 2 * 4 * 5
    assert cost["cpu_s"] > 0
    assert {"mean|v_avg|C2", "F|velocity", "decision|velocity|omnibus significant",
            "share|trust|omnibus significant"} <= set(out.columns)
    # points that differ only in share_experience ran the same trials: the physics outputs are equal
    d = serial["design"]
    for a, b, n in sens.steps(d):
        if n == "share_experience":
            assert out["mean|v_avg|C2"].iloc[a] == out["mean|v_avg|C2"].iloc[b]
    assert set(sens.flip_table(serial).columns) == {"measure", "decision", "holds_share", "flipped by"}


def test_same_table_on_a_two_worker_local_cluster(serial):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as lc, distributed.Client(lc) as client:
        got = sens.run_sensitivity(sens.morris_design(TWO, 2, 0), executor=client, **TINY)
    pd.testing.assert_frame_equal(got["outputs"], serial["outputs"])
    pd.testing.assert_frame_equal(got["indices"], serial["indices"])
    pd.testing.assert_frame_equal(sens.flip_table(got), sens.flip_table(serial))


def test_cli_writes_the_record(serial, tmp_path, monkeypatch):
    import functools

    from hrc.__main__ import main

    monkeypatch.setattr(sens, "run_sensitivity", functools.partial(sens.run_sensitivity, refine=0))   # as TINY
    out = tmp_path / "s"
    argv = ["sensitivity", "--factors", ",".join(TWO), "--trajectories", "2", "--participants", "4",
            "--max-time", "2", "--workers", "1", "--no-answer-sweep", "--answer-draws", "10", "--out", str(out)]
    assert main(argv) == 0
    rec = json.loads((out / "sensitivity.json").read_text())
    got = pd.DataFrame(rec["outputs"])
    pd.testing.assert_frame_equal(got, serial["outputs"], check_dtype=False)
    assert rec["cost"]["trials"] == 40 and rec["params_sha256"]
    assert {"flips.csv", "morris.csv", "sensitivity.json"} <= {p.name for p in out.iterdir()}
    loaded = sens.load_shipped(out / "sensitivity.json")
    assert isinstance(loaded["flip_table"], pd.DataFrame)


def test_shipped_result_reads():
    rec = sens.load_shipped()
    assert rec["provenance"]["salib"] and rec["params_sha256"]
    sweep = rec["answer_sweep"]
    assert list(sweep["share_experience"]) == pytest.approx(np.arange(0.10, 0.5001, 0.05))
    assert ((sweep.filter(like="share|") >= 0) & (sweep.filter(like="share|") <= 1)).all().all()
    if "outputs" in rec:        # a trial-stage screening: its flips are the ones its stored points give
        assert rec["cost"]["trials"] > 0 and len(rec["outputs"]) == len(rec["design"])
        assert len(sens.flips(rec["design"], rec["outputs"])) == len(rec["flips"])
