"""hrc.study.design: Williams square, questionnaire scoring, calibration, determinism across executors, bad input."""
import concurrent.futures as cf
import dataclasses
import json
import math
import multiprocessing as mp
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from hrc import stats
from hrc.study import calibration, power, questionnaires, response
from hrc.study import design as study

# ------------------------------------------------------------------ a tiny fake trial (tests only)
STYLE_CHANGES = {"competitive": 2, "distracted": 1, "careful": 8}


@dataclass
class FakeResult:
    measures: dict


def fake_trial(participant, condition, seed, params=None, trust_coeffs=None, products_before=None, **kw):
    """Measures that depend on the participant, the condition and the seed only (no physics; no log,
    so a training block run through it identifies nothing: the population coefficients)."""
    rng = np.random.default_rng([seed, 7])
    j = int(condition[1]) - 1
    T = 90 + 10 * rng.random() + participant.assembly_time
    return FakeResult({
        "condition": condition,
        "v_avg": [0.73, 0.5, 0.55, 0.52][j] + 0.1 * rng.normal(),
        "assembly_time_s": T,
        "wheel_changes": STYLE_CHANGES[participant.wheel_style] + int(rng.integers(0, 3)) if j == 0 else 0,
        "wait_human_s": 5 + 5 * rng.random(), "wait_robot_s": 4 * rng.random(),
        "rms_sync": [0.3, 0.2, 0.18, 0.17][j] + 0.05 * rng.random(),
        "safety_stops": int(rng.integers(0, 3)),
        "time_worried_s": 3 * rng.random(), "time_bored_s": 2 * rng.random(),
        "min_distance_m": 0.2 + 0.1 * rng.random(),
        "mean_trust": [0.6, 0.7, 0.8, 0.82][j] + 0.05 * rng.normal() + 0.1 * ((trust_coeffs or (0.8,))[0] - 0.8),
    })


@pytest.fixture(scope="module")
def model():
    # calibrated on the fake table here, so the tests do not depend on the shipped asset
    return calibration.calibrate(fake_study_table(), stats.load_paper(), refine=1)


@pytest.fixture(scope="module")
def within_model():
    return calibration.calibrate_within(fake_study_table(), stats.load_paper(), refine=1)


# ------------------------------------------------------------------ design
@pytest.mark.parametrize("k", [2, 4, 6, 8])
def test_williams_square_properties(k):
    sq = np.array(study.williams_square(k))
    assert sq.shape == (k, k)
    for r in range(k):                    # every sequence uses every condition once
        assert sorted(sq[r]) == list(range(k))
    for c in range(k):                    # every condition once per position
        assert sorted(sq[:, c]) == list(range(k))
    pairs = [(row[i], row[i + 1]) for row in sq for i in range(k - 1)]
    assert len(set(pairs)) == len(pairs) == k * (k - 1)   # each ordered pair adjacent once


def test_williams_k4_by_hand_and_orders():
    assert study.williams_square(4) == [[0, 1, 3, 2], [1, 2, 0, 3], [2, 3, 1, 0], [3, 0, 2, 1]]
    orders = study.condition_orders(20)
    assert orders[0] == ("C1", "C2", "C4", "C3")
    for pos in range(4):
        counts = pd.Series([o[pos] for o in orders]).value_counts()
        assert (counts == 5).all() and len(counts) == 4
    with pytest.raises(ValueError, match="even"):
        study.williams_square(3)


# ------------------------------------------------------------------ questionnaires
def test_scoring_by_hand():
    Q = questionnaires.QUESTIONNAIRES
    # Jian: items 1-5 reversed (8 - x): 6, 5, 7, 4, 3 -> 25; the rest 6+6+7+5+6+7+4 = 41; 66/12 = 5.5
    assert Q["trust"].score([2, 3, 1, 4, 5, 6, 6, 7, 5, 6, 7, 4]) == pytest.approx(5.5)
    # full distrust answered consistently: distrust items 7, trust items 1 -> all 1 after reversal
    assert Q["trust"].score([7] * 5 + [1] * 7) == pytest.approx(1.0)
    assert Q["trust"].score([1] * 5 + [7] * 7) == pytest.approx(7.0)
    # raw TLX: unweighted mean of six subscales
    assert Q["workload"].score([50, 20, 60, 30, 70, 40]) == pytest.approx(45.0)
    assert Q["usability"].score([5] * 19) == 5.0
    assert Q["usability"].score([7] * 10 + [1] * 9) == pytest.approx(79 / 19)
    with pytest.raises(ValueError, match="lie in"):
        Q["usability"].score([8] + [5] * 18)
    with pytest.raises(ValueError, match="grid"):
        Q["workload"].score([52, 20, 60, 30, 70, 40])
    with pytest.raises(ValueError, match="12 items"):
        Q["trust"].score([4] * 11)


def fake_study_table(n=20, seed=0):
    from hrc import human

    people = human.population(n, seed)
    rows = []
    for i, p in enumerate(people):
        for c in stats.CONDITIONS:
            m = fake_trial(p, c, seed=1000 * i + int(c[1]), trust_coeffs=(0.8, 0.1, 0.1)).measures
            rows.append({"participant": i, **m})
    return pd.DataFrame(rows)


def _z_by_hand(df, name):
    """Experience index: each feature standardised within its condition, weighted, re-standardised."""
    z = np.zeros(len(df))
    feat = response.features(df)
    for c in stats.CONDITIONS:
        m = (df.condition == c).to_numpy()
        for f, w in response.EXPERIENCE[name].items():
            x = feat[f].to_numpy(float)[m]
            if x.std() > 0:
                z[m] += w * (x - x.mean()) / x.std()
        if z[m].std() > 0:
            z[m] /= z[m].std()
    return z


def test_calibration_recovers_known_coefficients():
    """Paper numbers generated forward (numpy, by hand) from known coefficients; the within-condition
    ("by construction") calibration inverts them."""
    df = fake_study_table()
    n, k, share = 20, 4, 0.3
    g = np.array([0, 0, 1, 1.0])                          # the display slope (C3, C4)
    assert response.SLOPE_FLAG == "display"
    truth = {"workload": ([30.0, -10.0, -2.0, -1.5], 6.0, 5.0, [9.0, 7.0, 6.0, 5.0]),
             "trust": ([4.0, 0.5, 0.8, 0.2], 0.3, 0.35, [0.6, 0.5, 0.4, 0.3]),
             "usability": ([4.0, 0.8, 0.4, 1.0], 0.4, 0.3, [0.7, 0.5, 0.45, 0.3])}
    paper = {"n_participants": n, "measures": {}}
    flags = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 1, 1, 0], [1, 1, 1, 1]], float)
    C = np.eye(k) - 1 / k
    gammas = {}
    for name, (beta, su, sv, tau) in truth.items():
        Z = pd.DataFrame({"p": df.participant, "c": df.condition, "z": _z_by_hand(df, name)}).pivot(
            index="p", columns="c", values="z").to_numpy()
        R = np.cov(Z, rowvar=False, ddof=0)
        ins = questionnaires.QUESTIONNAIRES[name]
        item_var = (response.ITEM_NOISE[name] ** 2 + ins.step ** 2 / 12) / ins.n_items
        # the mean within-condition variance fixes gamma: solve gamma^2 = share * mean(diag S)
        rest = su ** 2 + sv ** 2 * g.mean() + np.mean(np.square(tau)) + item_var
        gamma = math.sqrt(share * rest / (1 - share))
        gammas[name] = gamma
        S = gamma ** 2 * R + su ** 2 + sv ** 2 * np.outer(g, g) + np.diag(np.square(tau)) + item_var * np.eye(k)
        Sc = C @ S @ C
        ms_err = np.trace(Sc) / (k - 1)
        eps = np.trace(Sc) ** 2 / ((k - 1) * np.trace(Sc @ Sc))
        mu = flags @ np.array(beta)
        F = n * ((mu - mu.mean()) ** 2).sum() / (k - 1) / ms_err
        paper["measures"][name] = {"mean": dict(zip(stats.CONDITIONS, mu)), "F": F, "gg_epsilon": eps,
                                   "spread_printed_as_SD": dict(zip(stats.CONDITIONS, np.sqrt(np.diag(S) / n)))}
    model = calibration.calibrate_within(df, paper, share=share, refine=0)
    for name, (beta, su, sv, tau) in truth.items():
        spec = model["instruments"][name]
        got = [spec["beta"][q] for q in ("intercept", "autonomy", "display", "faces")]
        np.testing.assert_allclose(got, beta, rtol=1e-9, atol=1e-9)
        assert spec["gamma"] == pytest.approx(gammas[name], rel=1e-10)
        assert spec["sigma_u"] == pytest.approx(su, rel=1e-5)
        assert spec["sigma_v"] == pytest.approx(sv, rel=1e-5)
        np.testing.assert_allclose([spec["tau"][c] for c in stats.CONDITIONS], tau, rtol=1e-5)


def test_calibration_rejects_an_unbalanced_table():
    df = fake_study_table().iloc[:-1]
    with pytest.raises(ValueError, match="balanced"):
        calibration.calibrate(df, stats.load_paper(), refine=0)
    with pytest.raises(ValueError, match="balanced"):
        calibration.calibrate_within(df, stats.load_paper(), refine=0)


def test_shipped_model_is_the_calibration_of_the_shipped_study():
    """Refit on the shipped table, the model is the shipped one: every coefficient within the refit
    tolerance measured between BLAS kernels (``hrc.study.reproducibility.model_tolerances``: SAFETY x the
    spread in assets/cross_machine.json; the chosen gamma exactly), and scored with either model the
    table gives every decision alike. On the machine that wrote the model the two are identical."""
    from hrc.study import reproducibility

    shipped = response.load_model()
    table, paper = study.load_default_study(), stats.load_paper()
    fresh = calibration.calibrate(table, paper)
    assert set(shipped["instruments"]) == set(fresh["instruments"]) == set(questionnaires.QUESTIONNAIRES)
    beyond = reproducibility.model_differences(shipped, fresh)
    assert not beyond, f"{beyond}; {reproducibility.provenance_line()}"
    assert reproducibility.different_decisions(response.rescore(table, shipped, 0),
                                               response.rescore(table, fresh, 0), paper) == []


def test_shipped_scores_are_the_shipped_model_answers():
    """The table's questionnaire columns are what ``hrc study`` writes with the shipped model: seed-0
    answers, scored; not left over from the neutral model that ran the physics."""
    shipped = study.load_default_study()
    again = response.rescore(shipped.drop(columns=["workload_tlx", "trust_jian", "usability_ibm"]), response.load_model(), 0)
    cols = ["workload_tlx", "trust_jian", "usability_ibm"]
    pd.testing.assert_frame_equal(shipped[cols], again[cols], check_exact=False, rtol=1e-12)
    # and the paper's reading of them: C1 carries the most workload and the least trust and usability
    means = shipped.groupby("condition")[cols].mean()
    assert means["workload_tlx"].idxmax() == "C1" and means[["trust_jian", "usability_ibm"]].idxmin().eq("C1").all()


def test_calibrated_model_reproduces_paper_means_on_average():
    # the within-condition model meets the four means by construction (four coefficients)
    df = fake_study_table()
    paper = stats.load_paper()
    model = calibration.calibrate_within(df, paper, refine=6)
    draws = [response.rescore(df, model, seed=s) for s in range(30)]
    allr = pd.concat(draws)
    for name in questionnaires.QUESTIONNAIRES:
        col = questionnaires.QUESTIONNAIRES[name].column
        got = allr.groupby("condition")[col].mean()
        want = pd.Series(paper["measures"][name]["mean"])
        rng_ = questionnaires.QUESTIONNAIRES[name].hi - questionnaires.QUESTIONNAIRES[name].lo
        assert (got - want).abs().max() < 0.02 * rng_, (name, got, want)


def test_items_on_grid_and_reverse_items_answered_mirrored(model):
    df = fake_study_table(n=8)
    scores, items = response.answer_questionnaires(df, model, 3)
    for name, ins in questionnaires.QUESTIONNAIRES.items():
        a = items[items.instrument == name]
        assert a.answer.between(ins.lo, ins.hi).all()
        assert np.allclose((a.answer - ins.lo) % ins.step, 0)
        # rescoring the item table by hand gives the score column
        A = a.pivot(index="row", columns="item", values="answer").to_numpy(dtype=float, copy=True)
        if ins.reverse:
            A[:, np.array(ins.reverse) - 1] = ins.lo + ins.hi - A[:, np.array(ins.reverse) - 1]
        np.testing.assert_allclose(A.mean(1), scores[ins.column].to_numpy())
    t = items[items.instrument == "trust"].pivot(index="row", columns="item", values="answer")
    # distrust items move opposite to trust items across trials
    assert np.corrcoef(t[[1, 2, 3, 4, 5]].mean(1), t[[6, 7, 8, 9, 10, 11, 12]].mean(1))[0, 1] < 0


# ------------------------------------------------------------------ run_study
def test_run_study_deterministic_whatever_the_executor(model):
    kw = dict(n_participants=4, seed=3, trial_fn=fake_trial, model=model, progress=False)
    a = study.run_study(workers=1, **kw)
    with cf.ProcessPoolExecutor(2, mp_context=mp.get_context("fork")) as ex:
        b = study.run_study(executor=ex, **kw)
    with cf.ThreadPoolExecutor(2) as ex:
        c = study.run_study(executor=ex, **kw)
    pd.testing.assert_frame_equal(a, b)
    pd.testing.assert_frame_equal(a, c)
    assert len(a) == 16 and list(a.participant.unique()) == [0, 1, 2, 3]
    for col in ("participant", "condition", "order", "v_avg", "assembly_time_s", "workload_tlx",
                "trust_jian", "usability_ibm", "wheel_changes", "mean_trust"):
        assert col in a.columns
    # order follows the Williams rows
    p1 = a[a.participant == 1].set_index("condition")["order"]
    assert [p1[c] for c in ("C2", "C3", "C1", "C4")] == [1, 2, 3, 4]
    d = study.run_study(workers=1, **{**kw, "seed": 4})
    assert not np.allclose(a.v_avg, d.v_avg)


def test_run_study_with_dask_executor(model):
    distributed = pytest.importorskip("distributed")
    kw = dict(n_participants=2, seed=5, trial_fn=fake_trial, model=model, progress=False)
    a = study.run_study(workers=1, **kw)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        b = study.run_study(executor=client.get_executor(), **kw)
    pd.testing.assert_frame_equal(a, b)


def test_bad_study_arguments(model):
    with pytest.raises(ValueError, match="n_participants"):
        study.run_study(n_participants=1, trial_fn=fake_trial, model=model)
    with pytest.raises(ValueError, match="seed"):
        study.run_study(n_participants=2, seed=-1, trial_fn=fake_trial, model=model)
    with pytest.raises(ValueError, match="workers"):
        study.run_study(n_participants=2, workers=0, trial_fn=fake_trial, model=model)
    with pytest.raises(ValueError, match="executor"):
        study.run_study(n_participants=2, executor=object(), trial_fn=fake_trial, model=model)


def test_power_curve_grows_with_n(model):
    df = response.rescore(fake_study_table(n=12), model, seed=1)
    pc = power.power_curve(df, ns=[4, 30], n_rep=10, seed=0, model=model,
                           measures={"usability": "usability_ibm"})
    assert list(pc.n) == [4, 30]
    assert pc.usability.between(0, 1).all()
    assert pc.usability.iloc[1] >= pc.usability.iloc[0]


def test_power_curve_equals_a_bootstrap_by_hand_with_pingouin(model):
    """For an objective measure the power is the share of bootstrap draws (participants with
    replacement, all four trials each) whose omnibus test is significant: redone here draw by draw
    with the same seeds and the pingouin pipeline (GG-corrected when Mauchly rejects)."""
    df = fake_study_table(n=12).sort_values(["participant", "condition"]).reset_index(drop=True)
    rng = np.random.default_rng(3)
    effect = df.condition.map({"C1": 1.2, "C2": 0.0, "C3": 0.4, "C4": 0.6}).to_numpy()
    df["y"] = np.repeat(rng.normal(0, 1, 12), 4) + effect + rng.normal(0, 0.8, len(df))
    ns, n_rep = [5, 10], 25
    pc = power.power_curve(df, ns=ns, n_rep=n_rep, seed=4, model=model, measures={"y": "y"})
    Y_all = df["y"].to_numpy().reshape(12, 4)
    for n, s in zip(ns, np.random.SeedSequence(4).generate_state(len(ns))):
        draws = np.random.default_rng(int(s))
        hits = 0
        for _ in range(n_rep):
            Y = Y_all[draws.integers(0, 12, size=n)]
            t = pd.DataFrame([(i, f"C{j + 1}", Y[i, j]) for i in range(n) for j in range(4)],
                             columns=["participant", "condition", "y"])
            hits += stats.rm_anova(t, "y")["significant"]
        assert pc.loc[pc.n == n, "y"].item() == pytest.approx(hits / n_rep)
    assert 0 < pc.y.min() < 1 and pc.y.iloc[1] > pc.y.iloc[0]   # not trivially 0 or 1; grows with n


def test_fast_decision_matches_pingouin_pipeline():
    rng = np.random.default_rng(2)
    for _ in range(5):
        Y = rng.normal(size=(15, 1)) + rng.normal(size=(15, 4)) * rng.uniform(0.2, 3, 4) + rng.normal(0, 0.6, 4)
        t = pd.DataFrame([(i, f"C{j + 1}", Y[i, j]) for i in range(15) for j in range(4)],
                         columns=["participant", "condition", "y"])
        assert power.fast_decision(Y) == stats.rm_anova(t, "y")["significant"]


def test_numpy_decisions_equal_the_pingouin_pipeline():
    rng = np.random.default_rng(5)
    for r in range(6):
        # a strong single contrast in some tables makes Mauchly reject, so both branches are hit
        Y = (rng.normal(size=(20, 1)) + rng.normal(size=(20, 4)) * rng.uniform(0.3, 2, 4)
             + rng.normal(0, 1, 4) + (r % 2) * 3 * rng.normal(size=(20, 1)) * np.array([1, -1, 0, 0]))
        t = pd.DataFrame([(i, f"C{j + 1}", Y[i, j]) for i in range(20) for j in range(4)],
                         columns=["participant", "condition", "y"])
        dn = stats.decisions_numpy(Y)
        a, ph = stats.rm_anova(t, "y"), stats.posthoc(t, "y")
        assert dn["significant"] == a["significant"] and dn["sphericity_violated"] == a["sphericity_violated"]
        assert [dn["pairs"][(q.A, q.B)] for q in ph.itertuples()] == list(ph.significant)


def test_agreement_rates(model):
    df = fake_study_table()
    r = power.agreement_rates(df, model, n_draws=30, seed=1)
    assert r.equals(power.agreement_rates(df, model, n_draws=30, seed=1))
    assert r.agree_share.between(0, 1).all() and len(r) == 3 * 9
    # "all of the above" cannot agree more often than its least robust decision
    for _, g in r.groupby("measure"):
        assert g.loc[g.decision == "all of the above", "agree_share"].item() <= g.agree_share.min() + 1e-12
    # the paper's decision on a pair the paper calls significant, e.g. workload C1-C2
    row = r[(r.measure == "workload") & (r.decision == "Bonferroni C1-C2 significant")]
    assert row.paper.item() is True
    with pytest.raises(ValueError, match="n_draws"):
        power.agreement_rates(df, model, n_draws=0)
    with pytest.raises(ValueError, match="every condition"):
        power.agreement_rates(df.iloc[:-1], model, n_draws=2)


# ------------------------------------------------------------------ the pooled response model
def _pooled_z_by_hand(df, name):
    """Pooled experience index: each feature standardised over the whole table, weighted, re-standardised."""
    feat = response.features(df)
    z = np.zeros(len(df))
    for f, w in response.EXPERIENCE[name].items():
        x = feat[f].to_numpy(float)
        if x.std() > 0:
            z += w * (x - x.mean()) / x.std()
    return z / z.std()


def test_pooled_calibration_recovers_known_coefficients():
    """Paper numbers generated forward by hand from known (b0, b_D, b_F, sd u, sd v, tau) and the
    pooled experience index: the pooled calibration recovers them, and its mean misfit is ~0."""
    df = fake_study_table()
    n, k, share = 20, 4, 0.3
    g = np.array([0, 0, 1, 1.0])
    flags = np.array([[1, 0, 0], [1, 0, 0], [1, 1, 0], [1, 1, 1]], float)
    truth = {"workload": ([30.0, -3.0, -1.5], 6.0, 5.0, 7.0), "trust": ([4.5, 0.8, 0.2], 0.3, 0.35, 0.5),
             "usability": ([4.5, 0.4, 1.0], 0.4, 0.3, 0.5)}
    C = np.eye(k) - 1 / k
    paper = {"n_participants": n, "measures": {}}
    for name, (beta, su, sv, tau) in truth.items():
        Z = pd.DataFrame({"p": df.participant, "c": df.condition, "z": _pooled_z_by_hand(df, name)}).pivot(
            index="p", columns="c", values="z").to_numpy()
        R, zbar = np.cov(Z, rowvar=False, ddof=0), Z.mean(axis=0)
        ins = questionnaires.QUESTIONNAIRES[name]
        item_var = (response.ITEM_NOISE[name] ** 2 + ins.step ** 2 / 12) / ins.n_items
        rest = su ** 2 + sv ** 2 * g.mean() + tau ** 2 + item_var
        gamma = math.sqrt(share * rest / (1 - share * np.mean(np.diag(R))))   # share * mean(diag S) = gamma^2
        S = gamma ** 2 * R + su ** 2 + sv ** 2 * np.outer(g, g) + (tau ** 2 + item_var) * np.eye(k)
        Sc = C @ S @ C
        ms_err, eps = np.trace(Sc) / (k - 1), np.trace(Sc) ** 2 / ((k - 1) * np.trace(Sc @ Sc))
        mu = flags @ np.array(beta) + gamma * zbar
        F = n * ((mu - mu.mean()) ** 2).sum() / (k - 1) / ms_err
        paper["measures"][name] = {"mean": dict(zip(stats.CONDITIONS, mu)), "F": F, "gg_epsilon": eps,
                                   "spread_printed_as_SD": dict(zip(stats.CONDITIONS, np.sqrt(np.diag(S) / n)))}
    model = calibration.calibrate(df, paper, share=share, refine=0)
    assert model["kind"] == "pooled" and model["flags"] == ["display", "faces"]
    for name, (beta, su, sv, tau) in truth.items():
        spec = model["instruments"][name]
        got = [spec["beta"][q] for q in ("intercept", "display", "faces")]
        np.testing.assert_allclose(got, beta, rtol=1e-8, atol=1e-8)
        assert spec["sigma_u"] == pytest.approx(su, rel=1e-4)
        assert spec["sigma_v"] == pytest.approx(sv, rel=1e-4)
        assert spec["tau"]["C1"] == pytest.approx(tau, rel=1e-4)


def test_pooled_model_moves_with_lived_experience():
    """Calibrated on a table whose C2 trials were 0.2 product less in sync, the pooled model credits
    less of C2's workload relief to synchronisation; the within model credits none in either case
    (its experience index has mean 0 in every condition of its calibration table)."""
    df = fake_study_table()
    more = df.copy()
    more.loc[more.condition == "C2", "rms_sync"] += 0.2
    exp = {}
    for name, table in (("base", df), ("more", more)):
        m = calibration.calibrate(table, stats.load_paper(), refine=0)
        dec = calibration.effect_decomposition(m, table)
        exp[name] = float(dec.query("instrument == 'workload' and condition == 'C2'")["exp: rms_sync"].iloc[0])
        w = calibration.calibrate_within(table, stats.load_paper(), refine=0)
        feat, cond = response.features(table), table.condition.to_numpy()
        z = response.experience_index(feat, "workload", cond, w["scaling"], w["instruments"]["workload"]["z_sd"])
        assert max(abs(z[cond == c].mean()) for c in stats.CONDITIONS) < 1e-12
    assert exp["base"] < 0 < exp["more"]          # C2 in better sync than C1 (base), worse (more)


def test_effect_decomposition_adds_up(model):
    df = fake_study_table()
    dec = calibration.effect_decomposition(model, df)
    assert list(dec.condition) == ["C2", "C3", "C4"] * 3
    parts = dec.filter(like="exp: ").fillna(0.0).sum(axis=1)
    np.testing.assert_allclose(parts, dec["experience"], atol=1e-12)
    np.testing.assert_allclose(dec["experience"] + dec["flags"], dec["model"], atol=1e-12)
    # C2 has no flag of its own: its effect is all experience
    assert (dec.loc[dec.condition == "C2", "flags"] == 0).all()


def test_scoreboard_groups():
    assert stats.decision_group("trust", "omnibus significant") == "calibrated"
    assert stats.decision_group("trust", "Bonferroni C1-C2 significant") == "questionnaire pair"
    assert stats.decision_group("velocity", "omnibus significant") == "physics"


def test_response_model_is_a_frozen_record_of_its_asset(tmp_path):
    """The shipped model loads as a frozen ResponseModel that writes its asset back byte for byte, reads
    by key like its JSON, and answers exactly as the plain JSON dict does; what is not a model is refused."""
    m = response.load_model()
    raw = json.loads(response.MODEL_PATH.read_text())
    assert isinstance(m, response.ResponseModel) and isinstance(m.instruments["trust"], response.InstrumentSpec)
    assert m.to_dict() == raw and list(m) == list(raw)
    assert list(m.instruments["trust"]) == list(raw["instruments"]["trust"])
    assert m["instruments"]["trust"]["beta"] == raw["instruments"]["trust"]["beta"] == m.instruments["trust"].beta
    response.save_model(m, tmp_path / "m.json")
    assert (tmp_path / "m.json").read_bytes() == response.MODEL_PATH.read_bytes()
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.kind = "within"
    df = study.load_default_study()
    a, items_a = response.answer_questionnaires(df, m, 3)
    b, items_b = response.answer_questionnaires(df, raw, 3)
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    pd.testing.assert_frame_equal(items_a, items_b, check_exact=True)
    broken = {**raw, "instruments": {k: {**v, "gamma": 1.0} for k, v in raw["instruments"].items()}}
    del broken["instruments"]["trust"]["tau"]
    for bad, msg in (({**raw, "colour": "red"}, "unknown key.*'colour'"), (broken, "'trust' lacks tau"),
                     ([1, 2], "must be a response model"), ({**raw, "instruments": {}}, "must be a response model")):
        with pytest.raises(ValueError, match=f"model is invalid: .*{msg}"):
            response.rescore(df, bad)


def test_response_model_parts_check_their_fields():
    m = response.load_model()
    spec = dict(m.instruments["trust"])
    for bad, pattern in (({"sigma_u": -1.0}, r"sigma_u = -1.0 is invalid"), ({"gamma": "1"}, r"gamma = '1' is invalid"),
                         ({"tau": {"C1": 1.0}}, r"tau = .* must map each of C1, C2, C3, C4"),
                         ({"beta": {"display": 1.0}}, r"beta = .* 'intercept'")):
        with pytest.raises(ValueError, match=pattern):
            response.InstrumentSpec(**{**spec, **bad})
    with pytest.raises(ValueError, match="kind = 'mixed' is invalid"):
        dataclasses.replace(m, kind="mixed")
    with pytest.raises(ValueError, match="flags = .* must be some of autonomy, display, faces"):
        dataclasses.replace(m, flags=["colour"])
    with pytest.raises(ValueError, match="model is invalid: instrument 'trust': sigma_v = -2"):
        response.rescore(study.load_default_study(), {**m.to_dict(), "instruments": {
            **m.to_dict()["instruments"], "trust": {**spec, "sigma_v": -2.0}}})


# ------------------------------------------------------------------ the training block (H3: issue 28)
def _training_log(perf, h=1):
    """A trial log of products with the given (P_R, P_H) each: 20 rows per product, the worker
    reaching out (c_h even), at the bin, back (c_h + 2) and assembling; the next reach ends it."""
    rows = []
    for j, (pr, ph) in enumerate(perf):
        for k in range(20):
            c_h = 2 * h * j + (0 if k < 5 else 1 if k < 10 else 2)
            phase = "reach_out" if k < 5 else "reach_back" if k < 10 else "assemble"
            rows.append((c_h, phase, pr, ph))
    rows.append((2 * h * len(perf), "done", perf[-1][0], perf[-1][1]))
    d = pd.DataFrame(rows, columns=["c_h", "human_phase", "P_R", "P_H"])
    return d.assign(t=0.01 * np.arange(len(d)))


class RecordingTrial:
    """A trial_fn that records its arguments and returns a hand-made log of known products."""

    def __init__(self, perf):
        self.perf, self.calls = perf, []

    def __call__(self, participant, condition, seed, params=None, trust_coeffs=None, products_before=None, **kw):
        self.calls.append(dict(condition=condition, seed=seed, params=params, trust_coeffs=trust_coeffs,
                               products_before=products_before, **kw))

        @dataclass
        class R:
            log: pd.DataFrame
            measures: dict
        return R(_training_log(self.perf), {"assembly_time_s": 1.0})


def test_training_caps_by_hand():
    free, slow, fast = (0, 1), (0, 0.2), (1, 1)
    assert study.training_caps(14) == (free,) * 4 + (slow, slow, free, free, fast, fast, free, free, slow, slow)
    assert study.training_caps(5, excite=False) == (free,) * 5
    with pytest.raises(ValueError, match="excite"):
        study.training_caps(5, excite="yes")


def test_capped_training_mpc_caps_the_solved_speed_per_robot_product():
    from hrc.nmpc.fallback import MPCResult

    class Inner:
        fail_next = False

        def solve(self, S_R0, S_H, g):
            return MPCResult(v=0.9, plan=np.full(3, 0.9), status="optimal", solve_time=0.0, fallback=False)

    m = study._CappedMPC(Inner(), ((0.0, 1.0), (0.0, 0.4), (1.0, 1.0)))
    assert [m.solve(S, None, None).v for S in (0.0, 0.99, 1.0, 1.7, 2.2, 7.0)] == [0.9, 0.9, 0.4, 0.4, 1.0, 1.0]
    m.fail_next = True
    assert m.inner.fail_next is True


def test_training_block_reports_fit_and_T_min_from_a_known_log():
    from hrc import human, trust
    # 12 products whose performances are known: the reports are eq. (20) on them, the fit and T_min
    # come from the reports only
    rng = np.random.default_rng(8)
    perf = list(zip(rng.uniform(0.3, 1.0, 12), rng.uniform(0.5, 1.0, 12)))
    fake = RecordingTrial(perf)
    p = human.population(2, 0)[1]
    params = dataclasses.replace(study.DEFAULT, task=dataclasses.replace(study.DEFAULT.task, n_training=12))
    blk = study.training_block(p, np.random.SeedSequence(5), params, trial_fn=fake)
    call = fake.calls[0]
    assert call["condition"] == "C2" and call["products_before"] == 0 and call["trust_coeffs"] is None
    assert call["params"].task.N_p == 12 and call["mpc_factory"] == study.TrainingMPC(study.training_caps(12))
    rep = blk["reports"]
    np.testing.assert_allclose(rep["P_R"], [x for x, _ in perf])
    np.testing.assert_allclose(rep["P_H"], [y for _, y in perf])
    T, T_prev = [], study.DEFAULT.trust.T0                     # eq. (20) per product, by hand
    for pr, ph in perf:
        T_prev = p.a * T_prev + p.b * pr + p.c * ph
        T.append(T_prev)
    np.testing.assert_allclose(rep["T_true"], T, atol=1e-12)
    fit = trust.identify(rep["T_report"], rep["P_R"], rep["P_H"], "constrained", lag=0)
    assert blk["identified"] and blk["abc"] == fit.abc
    nominal = rep["T_report"].to_numpy()[[lo == 0 and hi == 1 for lo, hi in study.training_caps(12)]]
    assert blk["T_min"] == pytest.approx(np.quantile(nominal, 0.25))
    rec = study.training(p, np.random.SeedSequence(5), params, trial_fn=fake)
    assert (rec["a_hat"], rec["b_hat"], rec["c_hat"]) == fit.abc and rec["n_train_products"] == 12


def test_training_without_enough_products_keeps_the_population_model():
    from hrc import human
    p = human.population(2, 0)[0]
    rec = study.training(p, np.random.SeedSequence(1), trial_fn=RecordingTrial([(0.8, 0.9)] * 3))
    assert not rec["identified"] and rec["n_train_products"] == 3
    tp = study.DEFAULT.trust
    assert (rec["a_hat"], rec["b_hat"], rec["c_hat"], rec["T_min"]) == (tp.a, tp.b, tp.c, study.DEFAULT.mpc.T_min)
    assert not study.training(p, np.random.SeedSequence(1), trial_fn=fake_trial)["identified"]     # no log


def fake_training(participant, ss, params, trial_fn):
    """Coefficients and T_min drawn from the participant's training stream only (no physics)."""
    u = np.random.default_rng(ss).random(4)
    return {"a_hat": 0.7 + 0.1 * u[0], "b_hat": 0.1 * u[1], "c_hat": 0.1 * u[2], "T_min": 0.5 + 0.2 * u[3],
            "identified": True, "n_train_products": 12}


def test_trial_setup_is_the_study_s_trial(model):
    """run_study's trials (their recorded arguments) and trial_setup's agree, row by row."""
    seen = []

    def recording(participant, condition, seed, params=None, trust_coeffs=None, products_before=None, **kw):
        seen.append((participant.index, condition, seed, params.mpc.T_min, trust_coeffs, products_before))
        return fake_trial(participant, condition, seed, params, trust_coeffs, products_before)

    for order in ("williams", "fixed"):
        seen.clear()
        df = study.run_study(3, 7, workers=1, trial_fn=recording, model=model, progress=False, order=order,
                             training_fn=fake_training)
        for pi, c, seed, T_min, coeffs, before in seen:
            s = study.trial_setup(pi, c, 3, 7, trial_fn=recording, order=order, training_fn=fake_training)
            assert (s["participant"].index, s["condition"], s["seed"], s["params"].mpc.T_min, s["trust_coeffs"],
                    s["products_before"]) == (pi, c, seed, T_min, coeffs, before)
            row = df[(df.participant == pi) & (df.condition == c)].iloc[0]
            assert (row.trial_seed, row.T_min, row.a_hat, row.order) == (seed, T_min, coeffs[0], s["position"])
    with pytest.raises(ValueError, match="participant_index"):
        study.trial_setup(3, "C1", 3, 7, training_fn=fake_training)


def test_the_study_draws_its_participants_from_params_human(model):
    """A trait mean given through ``params`` reaches the participants of run_study and trial_setup:
    the same streams, so each drawn peak speed moves by exactly the change of the mean (where the
    draw is above its floor ``peak_speed_min``); with the default params they are the default population's."""
    from hrc import human

    hp = study.DEFAULT.human
    moved = dataclasses.replace(study.DEFAULT, human=dataclasses.replace(hp, peak_speed_mean=hp.peak_speed_mean + 0.1))
    base = [p.peak_speed for p in human.population(3, 7)]
    assert sum(b > hp.peak_speed_min for b in base) >= 2                # the check below is not vacuous
    seen = {}

    def recording(participant, condition, seed, params=None, trust_coeffs=None, products_before=None, **kw):
        seen[participant.index] = participant.peak_speed
        return fake_trial(participant, condition, seed, params, trust_coeffs, products_before)

    for params, want in ((study.DEFAULT, base), (moved, [b + 0.1 if b > hp.peak_speed_min else None for b in base])):
        seen.clear()
        study.run_study(3, 7, workers=1, params=params, trial_fn=recording, model=model, progress=False,
                        training_fn=fake_training)
        assert sorted(seen) == [0, 1, 2]
        for i, w in enumerate(want):
            alone = study.trial_setup(i, "C1", 3, 7, params=params, training_fn=fake_training)["participant"]
            assert alone.peak_speed == seen[i]
            if w is not None:
                assert seen[i] == pytest.approx(w, abs=1e-12)


def test_hrc_trial_is_the_study_row(tmp_path):
    """``hrc trial`` (short trials, so the training falls back to the population model) gives the
    measures of the study's row, for every condition of a 2-participant study."""
    import functools

    from hrc import __main__ as cli
    from hrc.trial import loop as trial
    short = functools.partial(trial.run_trial, max_time=4.0)
    df = study.run_study(2, 11, workers=1, trial_fn=short, progress=False)
    for c in ("C1", "C3"):
        out = tmp_path / c
        assert cli.main(["trial", "--participant", "1", "--condition", c, "--seed", "11", "--population", "2",
                         "--max-time", "4", "--out", str(out)]) == 0
        m = json.loads((out / "measures.json").read_text())
        row = df[(df.participant == 1) & (df.condition == c)].iloc[0]
        for k, v in m.items():
            if k not in ("condition", "wall_time_s", "mpc_solve_ms_median"):
                assert row[k] == pytest.approx(v, abs=0, rel=0), k
        run = json.loads((out / "run.json").read_text())
        assert run["study_trial"]["T_min"] == row.T_min and run["study_trial"]["trial_seed"] == row.trial_seed
