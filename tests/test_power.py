"""Power from new participants (``hrc.study.power.power_curve(..., resimulate=True)`` and ``hrc power``): every
replicate is a fresh seeded population run through ``run_study``, so the objective measures come from
the physics. A tiny real case: sample sizes 2 and 3, 2 replicates each (40 trials), each trial
``hrc.trial.loop.run_trial`` cut at ``MAX_TIME``; the same curve and the same trial tables in this process,
on a ProcessPoolExecutor, on a dask LocalCluster (its Client's executor, and ``hrc power --scheduler``)
and from ``hrc power --workers 2``."""
from __future__ import annotations

import functools
import io
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pandas as pd
import pytest

from hrc import __main__ as cli
from hrc import stats
from hrc.params import DEFAULT
from hrc.study import design as study
from hrc.study import power
from hrc.trial import loop as trial

MAX_TIME = 1.0
SHORT = functools.partial(trial.run_trial, max_time=MAX_TIME)
NS, N_REP, SEED = (2, 3), 2, 5
TIMING = ["wall_time_s", "mpc_solve_ms_median"]
"""Wall-clock measures: they measure the machine, not the model (as in test_determinism)."""
OBJECTIVE = {"velocity": "v_avg", "assembly_time": "assembly_time_s"}


def _curve(ns=NS, n_rep=N_REP, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # assembly time is the cut in every 1 s trial
        return power.power_curve(None, ns=ns, n_rep=n_rep, seed=SEED, resimulate=True, trial_fn=SHORT,
                                 return_trials=True, **kw)


def _same(a, b):
    (ca, ta), (cb, tb) = a, b
    pd.testing.assert_frame_equal(ca, cb, check_exact=True)
    pd.testing.assert_frame_equal(ta.drop(columns=TIMING), tb.drop(columns=TIMING), check_exact=True)


@pytest.fixture(scope="module")
def serial():
    return _curve()


def test_seeds_are_derived_up_front():
    seeds = power.power_seeds(NS, N_REP, SEED)
    for n in NS:
        want = np.random.SeedSequence([SEED, power.POWER_SEED_KEY, n]).generate_state(N_REP)
        assert seeds[n] == [int(s) for s in want]
    assert power.power_seeds([3], 5, SEED)[3][:N_REP] == seeds[3]          # more replicates extend the list
    assert power.power_seeds([3, 9], N_REP, SEED)[3] == seeds[3]           # a point ignores the other ns
    assert power.power_seeds(NS, N_REP, SEED + 1) != seeds
    flat = [s for v in seeds.values() for s in v]
    assert len(set(flat)) == len(flat)


def test_curve_shape_and_rates(serial):
    curve, trials = serial
    assert list(curve.columns) == ["n", "n_rep", *stats.MEASURES]
    assert list(curve.n) == list(NS) and (curve.n_rep == N_REP).all()
    for m in stats.MEASURES:       # a share of the replicates: in [0, 1], a multiple of 1 / n_rep
        assert curve[m].between(0, 1).all()
        assert np.allclose(curve[m] * N_REP, np.round(curve[m] * N_REP))
    assert len(trials) == 4 * N_REP * sum(NS)
    assert set(TIMING) <= set(trials.columns)


def test_replicates_are_fresh_populations_from_the_physics(serial):
    _, trials = serial
    seeds = power.power_seeds(NS, N_REP, SEED)
    shipped = study.load_default_study()
    reps = {}
    for (n, r), g in trials.groupby(["n", "replicate"]):
        assert g.population_seed.nunique() == 1 and g.population_seed.iloc[0] == seeds[n][r]
        assert g.participant.nunique() == n and len(g) == 4 * n
        assert set(g.groupby("participant").condition.apply(frozenset)) == {frozenset(trial.CONDITIONS)}
        reps[(n, r)] = g.drop(columns=["n", "replicate", "population_seed"]).reset_index(drop=True)
    cols = ["a_hat", "trial_seed", "v_avg", "workload_tlx"]
    keys = sorted(reps)
    for i, a in enumerate(keys):                      # no two replicates share participants or trials
        for b in keys[i + 1:]:
            assert not np.isin(reps[a].trial_seed, reps[b].trial_seed).any(), (a, b)
            # identified coefficients are the replicate's own; a training block cut too short by SHORT
            # (fewer than 6 products) falls back to the population's (hrc.study.design.training_block)
            pop = (DEFAULT.trust.a, DEFAULT.trust.b, DEFAULT.trust.c)
            abc = [set(map(tuple, reps[k][["a_hat", "b_hat", "c_hat"]].to_numpy())) - {pop} for k in (a, b)]
            assert not abc[0] & abc[1], (a, b)
        ship = shipped[shipped.participant < a[0]].reset_index(drop=True)   # nor with the shipped study
        assert not np.isin(reps[a].trial_seed, shipped.trial_seed).any()
        assert not reps[a][cols].equals(ship[cols])
    # each replicate is exactly run_study of its population seed: the trials were re-simulated
    n, r = NS[0], 1
    again = study.run_study(n, seeds[n][r], workers=1, trial_fn=SHORT, progress=False)
    pd.testing.assert_frame_equal(reps[(n, r)].drop(columns=TIMING), again.drop(columns=TIMING), check_exact=True)
    # the objective measures vary with the population and the condition (physics, not copies)
    assert trials.v_avg.nunique() > len(trials) // 2


def test_power_is_the_share_of_significant_replicates_by_pingouin(serial):
    """Each replicate's omnibus decision redone with the pingouin pipeline (hrc.stats.rm_anova); the
    curve is the share of significant replicates; an undefined test (every assembly time equal to the
    cut) counts as not significant."""
    curve, trials = serial
    dec = power.replicate_decisions(trials)
    assert len(dec) == N_REP * len(NS)
    for _, row in dec.iterrows():
        g = trials[(trials.n == row.n) & (trials.replicate == row.replicate)]
        for name in ("velocity", *stats.SUBJECTIVE):
            assert row[name] == stats.rm_anova(g, stats.MEASURES[name])["significant"], (row.n, name)
        assert row["assembly_time"] in (None, True, False)
        if g.assembly_time_s.nunique() == 1:
            assert row["assembly_time"] is None
    for n in NS:
        d = dec[dec.n == n]
        for name in stats.MEASURES:
            assert curve.loc[curve.n == n, name].item() == (d[name] == True).sum() / N_REP  # noqa: E712


def test_undefined_tests_warn():
    with pytest.warns(RuntimeWarning, match="assembly_time"):
        power.power_curve(None, ns=[2], n_rep=1, seed=SEED, resimulate=True, trial_fn=SHORT, measures=OBJECTIVE)


def test_same_with_a_process_pool(serial):
    # one point of the curve and its first replicate: seeds do not depend on the other ns or on n_rep
    with ProcessPoolExecutor(2) as pool:
        curve, trials = _curve(ns=(3,), n_rep=1, executor=pool)
    _, ref = serial
    ref = ref[(ref.n == 3) & (ref.replicate == 0)].reset_index(drop=True)
    pd.testing.assert_frame_equal(trials.drop(columns=TIMING), ref.drop(columns=TIMING), check_exact=True)
    dec = power.replicate_decisions(ref)
    assert curve.velocity.item() == float(dec.velocity.iloc[0] == True)  # noqa: E712


def _read(out):
    return pd.read_csv(out / "power.csv"), pd.read_csv(out / "trials.csv")


def test_same_on_a_dask_local_cluster_and_through_the_cli(serial, tmp_path, capsys):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  host="127.0.0.1") as lc, distributed.Client(lc) as client:
        assert lc.scheduler_address.startswith("tcp://127.0.0.1:")
        got = _curve(executor=client.get_executor())
        _same(serial, got)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rc = cli.main(["power", "--ns", ",".join(map(str, NS)), "--reps", str(N_REP), "--participants-seed",
                           str(SEED), "--max-time", str(MAX_TIME), "--scheduler", lc.scheduler_address,
                           "--out", str(tmp_path / "power")])
    assert rc == 0
    assert "dask cluster at tcp://127.0.0.1:" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "power").iterdir()) == sorted(cli.POWER_FILES)
    curve, trials = _read(tmp_path / "power")
    pd.testing.assert_frame_equal(curve, serial[0], check_dtype=False)
    ref = serial[1].drop(columns=TIMING)
    assert list(trials.columns) == list(ref.columns)
    pd.testing.assert_frame_equal(trials, pd.read_csv(io.StringIO(ref.to_csv(index=False))))


def test_cli_local_cluster_writes_the_same_point(serial, tmp_path):
    pytest.importorskip("dask.distributed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        rc = cli.main(["power", "--ns", "2", "--reps", str(N_REP), "--participants-seed", str(SEED),
                       "--max-time", str(MAX_TIME), "--workers", "2", "--out", str(tmp_path / "p")])
    assert rc == 0
    curve, _ = _read(tmp_path / "p")
    ref = serial[0][serial[0].n == 2].reset_index(drop=True)
    pd.testing.assert_frame_equal(curve, ref, check_dtype=False)
    from PIL import Image

    assert Image.open(tmp_path / "p" / "power.png").size[0] > 100


@pytest.mark.parametrize("argv, message", [
    (["--ns", "8,x"], "--ns must be comma-separated integers"),
    (["--ns", "1,8"], "--ns must all be >= 2"),
    (["--ns", "8,8"], "--ns must be distinct"),
    (["--reps", "0"], "--reps must be >= 1"),
    (["--participants-seed", "-1"], "--participants-seed must be >= 0"),
    (["--workers", "0"], "--workers must be >= 1"),
    (["--max-time", "0"], "--max-time must be a finite number > 0"),
    (["--scheduler", "not an address"], "--scheduler must be a dask scheduler address"),
    (["--scheduler", "tcp://127.0.0.1:99999"], "--scheduler must be a dask scheduler address"),
    (["--out", ""], "--out must name a folder"),
])
def test_cli_refuses_bad_options(argv, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["power", *argv, "--out", str(tmp_path / "p")])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "p").exists()


@pytest.mark.parametrize("argv, message", [
    (["--scheduler", "tcp://127.0.0.1:8786", "--workers", "2"], "--workers is invalid with --scheduler"),
    (["--max-time", "0.001"], "--max-time 0.001 is invalid"),
])
def test_cli_refuses_conflicting_options(argv, message, tmp_path, capsys):
    assert cli.main(["power", *argv, "--out", str(tmp_path / "p")]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "p").exists()


def test_bad_power_arguments():
    kw = dict(resimulate=True, trial_fn=SHORT)
    for bad, match in [(dict(ns=[1, 4]), "each of ns"), (dict(ns=[4, 4]), "distinct"), (dict(ns=[]), "distinct"),
                       (dict(ns=[2.0]), "each of ns"), (dict(ns=[2], n_rep=0), "n_rep"),
                       (dict(ns=[2], seed=-1), "seed"), (dict(ns=[2], in_flight=0), "in_flight"),
                       (dict(ns=[2], executor=object()), "executor"), (dict(ns=[2], measures={}), "measures"),
                       (dict(ns=[2], params={}), "params"), (dict(ns=[2], model={"scaling": {}}), "model"),
                       (dict(ns=[2], trial_fn=3), "trial_fn"), (dict(ns=[2], seed=True), "seed")]:
        with pytest.raises(ValueError, match=match):
            power.power_curve(None, **{**kw, **bad})
    with pytest.raises(ValueError, match="resimulate"):
        power.power_curve(None, ns=[2], resimulate="yes")
    with pytest.raises(ValueError, match="return_trials needs resimulate"):
        power.power_curve(study.load_default_study(), ns=[2], n_rep=1, return_trials=True)
    with pytest.raises(ValueError, match="no_such_column"):
        power.power_curve(None, ns=[2], n_rep=1, resimulate=True, measures={"x": "no_such_column"},
                          trial_fn=functools.partial(trial.run_trial, max_time=0.05))


# --------------------------------------------------------------------------- the honest scoreboard
from hrc.study import calibration, response  # noqa: E402


def _measures_by_hand():
    """Two participants' four trials, every measure the response model reads, written out."""
    rows = []
    for p in (0, 1):
        for j, c in enumerate(stats.CONDITIONS):
            rows.append({"participant": p, "condition": c, "assembly_time_s": 60.0 + 10 * p + j,
                         "wheel_changes": (3 + p) if c == "C1" else 0, "wait_human_s": 6.0 + j, "wait_robot_s": 1.0 * p,
                         "rms_sync": 0.2 + 0.1 * j + 0.05 * p, "safety_stops": j + p, "time_worried_s": 3.0,
                         "time_bored_s": 5.0, "mean_trust": 0.6 + 0.05 * j})
    return pd.DataFrame(rows)


def test_face_exposure_counts_worried_time_only_and_the_wheel_its_changes():
    m = _measures_by_hand()
    f = response.features(m)
    # worried_seen: 3 s of a worried face over the trial, in C4 only (the 5 s bored do not count)
    np.testing.assert_allclose(f["worried_seen"], [0, 0, 0, 3 / 63, 0, 0, 0, 3 / 73])
    np.testing.assert_allclose(f["wheel_changes"], [3, 0, 0, 0, 4, 0, 0, 0])
    assert set(response.BY_CONSTRUCTION) == {"wheel_changes", "worried_seen", "display", "faces"}


def test_null_features_by_hand():
    m = _measures_by_hand()
    f, part = response.features(m), m["participant"].to_numpy()
    nm = response.null_features(f, part, "participant_mean")
    # participant 0: wait_human 6, 7, 8, 9 s over 60..63 s; wheel 3 in C1 only -> 0.75 everywhere
    np.testing.assert_allclose(nm["wheel_changes"], [0.75] * 4 + [1.0] * 4)
    np.testing.assert_allclose(nm["rms_sync"], [0.35] * 4 + [0.40] * 4)
    w0 = np.mean([6 / 60, 7 / 61, 8 / 62, 9 / 63])
    np.testing.assert_allclose(nm["wait_human"][:4], [w0] * 4)
    pd.testing.assert_frame_equal(nm[["display", "faces"]], f[["display", "faces"]])   # what was shown stays
    pm = response.null_features(f, part, "permuted", np.random.default_rng(1))
    for p in (0, 1):
        rows = part == p
        a = f.loc[rows, ["rms_sync", "wait_human"]].to_numpy()
        b = pm.loc[rows, ["rms_sync", "wait_human"]].to_numpy()
        assert sorted(map(tuple, a)) == sorted(map(tuple, b))       # the participant's own four trials
    pd.testing.assert_frame_equal(pm[["display", "faces"]], f[["display", "faces"]])
    with pytest.raises(ValueError, match="rng"):
        response.null_features(f, part, "permuted")
    with pytest.raises(ValueError, match="how"):
        response.null_features(f, part, "share0")


@pytest.fixture(scope="module")
def scored():
    """The shipped study's first 8 participants, and the shipped model."""
    df = study.load_default_study()
    return df[df["participant"] < 8].reset_index(drop=True), response.load_model()


def test_realised_moments_are_those_of_the_scored_draws(scored):
    """realised_moments against a second computation on the same draws: pingouin-free sums of
    squares (rm_anova_numpy) and numpy variances, table by table."""
    df, model = scored
    d = df.sort_values(["participant", "condition"]).reset_index(drop=True)
    feat, part, cond = response.features(d), d["participant"].to_numpy(), d["condition"].to_numpy()
    got = calibration.realised_moments("trust", model, feat, part, cond, np.random.default_rng(4), n_draws=30)
    sc = response.draw_scores("trust", model, feat, part, cond, np.random.default_rng(4), 30)
    Ys = sc.reshape(30, 8, 4)
    F = [stats.rm_anova_numpy(Y)["F"] for Y in Ys]
    mse = [stats.rm_anova_numpy(Y)["SS_error"] / 21 for Y in Ys]
    assert got["F"] == pytest.approx(np.median(F), rel=1e-10)
    assert got["ms_error"] == pytest.approx(np.mean(mse), rel=1e-10)
    np.testing.assert_allclose(got["mean"], Ys.mean(axis=(0, 1)), rtol=1e-12)
    np.testing.assert_allclose(got["var"], np.mean([Y.var(axis=0, ddof=1) for Y in Ys], axis=0), rtol=1e-12)


def test_the_fit_reaches_the_paper_on_the_scored_answers():
    """The paper's F and epsilon are numbers of scored answers: the calibration's realised median F
    (over fresh answer draws) is within 15 % of the paper's and its median epsilon within 0.03 for
    every instrument, and trust's spread shrinks from C1 to C4 as the paper's does (0.296, 0.225,
    0.137, 0.136)."""
    paper = stats.load_paper()
    model = calibration.calibrate(study.load_default_study(), paper)
    for name, spec in model.instruments.items():
        assert spec.fit["realised"]["F"] == pytest.approx(paper["measures"][name]["F"], rel=0.15), name
        assert spec.fit["realised"]["epsilon"] == pytest.approx(paper["measures"][name]["gg_epsilon"], abs=0.03), name
    v = model.instruments["trust"].fit["realised"]["var"]
    assert v["C1"] > v["C2"] > max(v["C3"], v["C4"])


def test_decision_classes_follow_their_rule(scored):
    df, model = scored
    paper = stats.load_paper()
    cl = power.decision_classes(df, model, paper, n_draws=24, n_perm=2, seed=3)
    q = cl[cl["class"] != "physics"]
    assert len(q) == 24 and len(cl) == 24 + 19
    calib = q["decision"].isin(stats.CALIBRATED_DECISIONS)
    assert (q.loc[calib, "class"] == "calibrated").all() and calib.sum() == 6
    for r in q[~calib].itertuples():
        null = max(r[6], r[7])                       # the two null models' shares
        want = "fitted" if null > 0.5 else ("emergent" if r.experience > 0.5 else "not reproduced")
        assert r[8] == want
    assert ((q[["experience", "null: participant mean", "null: permuted"]] * 24) % 1 == 0).all().all()
    t = stats.reproduction_table(df, paper)
    t = t[t["test"] & ~t["measure"].isin(stats.SUBJECTIVE)]
    ph = cl[cl["class"] == "physics"]
    assert list(ph["decision"]) == list(t["quantity"]) and list(ph["shipped"]) == list(t["agree"].astype(bool))
    counts = power.class_counts(cl)
    assert counts["decisions"].sum() == len(cl)
    assert counts.loc["physics", "agree in the shipped table"] == int(t["agree"].sum())


def test_physics_effects_by_hand(scored):
    df, _ = scored
    paper = stats.load_paper()
    eff = power.physics_effects(df, paper)
    for name, col in (("velocity", "v_avg"), ("assembly_time", "assembly_time_s")):
        F = stats.anova_rm_statsmodels(df, col)["F"]                  # a second ANOVA
        assert eff.loc[name, "F ratio"] == pytest.approx(F / paper["measures"][name]["F"], rel=1e-8)
        assert eff.loc[name, "eta2p package"] == pytest.approx(stats.eta2p_from_F(F, 3, 21), rel=1e-8)
        assert eff.loc[name, "flag"] == (not 0.5 <= F / paper["measures"][name]["F"] <= 2.0)
