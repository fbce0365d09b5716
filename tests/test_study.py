"""hrc.study: Williams square, questionnaire scoring, calibration, determinism across executors, bad input."""
import concurrent.futures as cf
import math
import multiprocessing as mp
from dataclasses import dataclass

import numpy as np
import pandas as pd
import pytest

from hrc import stats, study

# ------------------------------------------------------------------ a tiny fake trial (tests only)
STYLE_CHANGES = {"competitive": 2, "distracted": 1, "careful": 8}


@dataclass
class FakeResult:
    measures: dict


def fake_trial(participant, condition, seed, params=None, trust_coeffs=None):
    """Measures that depend on the participant, the condition and the seed only (no physics)."""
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
        "mean_trust": [0.6, 0.7, 0.8, 0.82][j] + 0.05 * rng.normal() + 0.1 * (trust_coeffs[0] - 0.8),
    })


@pytest.fixture(scope="module")
def model():
    # calibrated on the fake table here, so the tests do not depend on the shipped asset
    return study.calibrate(fake_study_table(), stats.load_paper(), refine=1)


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
    Q = study.QUESTIONNAIRES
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


def test_calibration_recovers_known_coefficients():
    df = fake_study_table()
    feat = study.features(df)
    scaling = {f: (float(feat[f].mean()), float(feat[f].std(ddof=0))) for f in feat.columns}
    n, share = 20, 0.4
    truth = {"workload": [30.0, -10.0, -2.0, -1.5], "trust": [4.0, 0.5, 0.8, 0.2], "usability": [4.0, 0.8, 0.4, 1.0]}
    paper = {"n_participants": n, "measures": {}}
    expect = {}
    for name, beta in truth.items():
        z = study.experience_index(feat, name, scaling)
        Z = pd.DataFrame({"p": df.participant, "c": df.condition, "z": z}).pivot(index="p", columns="c", values="z")
        Zy = Z.to_numpy()
        zw = Zy.var(axis=0, ddof=1).mean()
        R = Zy - Zy.mean(0) - Zy.mean(1, keepdims=True) + Zy.mean()
        zr = (R ** 2).sum() / (3 * (n - 1))
        V = {"workload": 250.0, "trust": 1.2, "usability": 1.0}[name]
        gamma = math.sqrt(share * V / zw)
        # condition means of the linear predictor: flags are 0/1 by condition
        flags = np.array([[1, 0, 0, 0], [1, 1, 0, 0], [1, 1, 1, 0], [1, 1, 1, 1]], float)
        mu = flags @ np.array(beta) + gamma * Z.mean(0).to_numpy()
        ms_err = 0.4 * V
        F = n * ((mu - mu.mean()) ** 2).sum() / 3 / ms_err
        se = math.sqrt(V / n)
        paper["measures"][name] = {"mean": dict(zip(stats.CONDITIONS, mu)), "F": F,
                                   "spread_printed_as_SD": dict.fromkeys(stats.CONDITIONS, se)}
        ins = study.QUESTIONNAIRES[name]
        item_var = (study.ITEM_NOISE[name] ** 2 + ins.step ** 2 / 12) / ins.n_items
        se2 = max(ms_err - gamma ** 2 * zr - item_var, 0)
        expect[name] = (beta, gamma, math.sqrt(se2), math.sqrt(max(V - gamma ** 2 * zw - se2 - item_var, 0)))
    model = study.calibrate(df, paper, share=share, refine=0)
    for name, (beta, gamma, sig_e, sig_u) in expect.items():
        spec = model["instruments"][name]
        got = [spec["beta"][k] for k in ("intercept", "autonomy", "display", "faces")]
        np.testing.assert_allclose(got, beta, rtol=1e-9, atol=1e-9)
        assert spec["gamma"] == pytest.approx(gamma, rel=1e-10)
        assert spec["sigma_e"] == pytest.approx(sig_e, rel=1e-9, abs=1e-12)
        assert spec["sigma_u"] == pytest.approx(sig_u, rel=1e-9, abs=1e-12)
        assert spec["cond_scale"]["C2"] == pytest.approx(1.0)


def test_calibrated_model_reproduces_paper_means_on_average():
    df = fake_study_table()
    paper = stats.load_paper()
    model = study.calibrate(df, paper, refine=3)
    draws = [study.rescore(df, model, seed=s) for s in range(30)]
    allr = pd.concat(draws)
    for name in study.QUESTIONNAIRES:
        col = study.QUESTIONNAIRES[name].column
        got = allr.groupby("condition")[col].mean()
        want = pd.Series(paper["measures"][name]["mean"])
        rng_ = study.QUESTIONNAIRES[name].hi - study.QUESTIONNAIRES[name].lo
        assert (got - want).abs().max() < 0.02 * rng_, (name, got, want)


def test_items_on_grid_and_reverse_items_answered_mirrored(model):
    df = fake_study_table(n=8)
    scores, items = study.answer_questionnaires(df, model, 3)
    for name, ins in study.QUESTIONNAIRES.items():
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
    df = study.rescore(fake_study_table(n=12), model, seed=1)
    pc = study.power_curve(df, ns=[4, 30], n_rep=10, seed=0, model=model,
                           measures={"usability": "usability_ibm"})
    assert list(pc.n) == [4, 30]
    assert pc.usability.between(0, 1).all()
    assert pc.usability.iloc[1] >= pc.usability.iloc[0]


def test_fast_decision_matches_pingouin_pipeline():
    rng = np.random.default_rng(2)
    for _ in range(5):
        Y = rng.normal(size=(15, 1)) + rng.normal(size=(15, 4)) * rng.uniform(0.2, 3, 4) + rng.normal(0, 0.6, 4)
        t = pd.DataFrame([(i, f"C{j + 1}", Y[i, j]) for i in range(15) for j in range(4)],
                         columns=["participant", "condition", "y"])
        assert study.fast_decision(Y) == stats.rm_anova(t, "y")["significant"]
