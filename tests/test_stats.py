"""hrc.stats: RM-ANOVA by hand == numpy == pingouin == statsmodels; GG epsilon; Mauchly; the paper's notes."""
import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sps

from hrc import stats


def tidy(Y, dv="y"):
    Y = np.asarray(Y, float)
    return pd.DataFrame([(f"P{i:02d}", f"C{j + 1}", Y[i, j]) for i in range(Y.shape[0]) for j in range(Y.shape[1])],
                        columns=["participant", "condition", dv])


def random_Y(seed, n=15, k=4):
    rng = np.random.default_rng(seed)
    return (rng.normal(size=(n, 1)) * 2 + rng.normal(size=(n, k)) * rng.uniform(0.3, 3, size=k)
            + rng.normal(size=k))


def test_hand_worked_3x3():
    # rows sum to 12 -> SS_subject = 0; column means 2, 4, 6 around 4 -> SS_cond = 3 (4 + 0 + 4) = 24;
    # SS_total = 8 + 14 + 6 = 28 -> SS_error = 4; F = (24/2) / (4/4) = 12; eta2p = 24/28.
    Y = [[2, 4, 6], [1, 5, 6], [3, 3, 6]]
    r = stats.rm_anova_numpy(Y)
    assert r["SS_subject"] == pytest.approx(0, abs=1e-12)
    assert r["SS_condition"] == pytest.approx(24)
    assert r["SS_error"] == pytest.approx(4)
    assert r["F"] == pytest.approx(12)
    assert r["eta2p"] == pytest.approx(6 / 7)
    a = stats.rm_anova(tidy(Y), "y")
    assert a["F"] == pytest.approx(12, abs=1e-8)
    assert (a["df1"], a["df2"]) == (2, 4)
    assert a["p_unc"] == pytest.approx(sps.f.sf(12, 2, 4), abs=1e-12)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(5, 25))
def test_F_pingouin_numpy_statsmodels_agree(seed, n):
    Y = random_Y(seed, n)
    df = tidy(Y)
    pg_ = stats.rm_anova(df, "y")
    np_ = stats.rm_anova_numpy(Y)
    sm_ = stats.anova_rm_statsmodels(df, "y")
    assert pg_["F"] == pytest.approx(np_["F"], rel=1e-8, abs=1e-8)
    assert sm_["F"] == pytest.approx(np_["F"], rel=1e-8, abs=1e-8)
    assert pg_["eta2p"] == pytest.approx(np_["eta2p"], abs=1e-8)
    assert pg_["gg_epsilon"] == pytest.approx(stats.gg_epsilon_numpy(Y), abs=1e-8)
    assert (pg_["df1"], pg_["df2"]) == (3, 3 * (n - 1)) == (sm_["df1"], sm_["df2"])
    # partial eta squared from F and df, eq. used in the chapter
    assert stats.eta2p_from_F(pg_["F"], pg_["df1"], pg_["df2"]) == pytest.approx(pg_["eta2p"], abs=1e-10)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_implied_mean_correlation_equals_the_sample_correlation(seed):
    """Means, SEs and the pingouin F of a sample give back its mean covariance / mean variance (numpy)."""
    Y = random_Y(seed, n=20)
    n = Y.shape[0]
    F = stats.rm_anova(tidy(Y), "y")["F"]
    S = np.cov(Y, rowvar=False, ddof=1)
    off = S[~np.eye(4, dtype=bool)].mean()
    got = stats.implied_mean_correlation(Y.mean(0), Y.std(0, ddof=1) / math.sqrt(n), F, n)
    assert got == pytest.approx(off / np.diag(S).mean(), abs=1e-10)


def test_implied_mean_correlation_by_hand():
    # means 1, 2, 3 (MS_cond = 10 * 2 / 2 = 10), F = 5 -> MS_error = 2; SE 0.5 -> var 2.5; (2.5 - 2) / 2.5
    assert stats.implied_mean_correlation([1, 2, 3], [0.5] * 3, 5.0, 10) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="finite"):
        stats.implied_mean_correlation([1, np.nan, 3], [0.5] * 3, 5.0, 10)
    with pytest.raises(ValueError, match="F = "):
        stats.implied_mean_correlation([1, 2, 3], [0.5] * 3, 0.0, 10)


def test_mauchly_numpy_vs_pingouin():
    Y = random_Y(3, n=20)
    a = stats.rm_anova(tidy(Y), "y")
    m = stats.mauchly_numpy(Y)
    assert m["dof"] == a["mauchly_df"] == 5
    assert m["W"] == pytest.approx(a["mauchly_W"], rel=1e-8)
    assert m["chi2"] == pytest.approx(a["mauchly_chi2"], rel=1e-8)
    assert m["p_second_order"] == pytest.approx(a["mauchly_p"], rel=1e-8)
    assert m["p"] == pytest.approx(a["mauchly_p_first_order"], rel=1e-12)


def test_gg_epsilon_bounds_by_construction():
    rng = np.random.default_rng(0)
    n = 12
    # differences live in one direction only -> double-centred covariance of rank 1 -> eps = 1/(k-1)
    Y = rng.normal(size=(n, 1)) * np.array([1.0, 0, 0, 0]) + rng.normal(size=(n, 1))
    assert stats.gg_epsilon_numpy(Y) == pytest.approx(1 / 3, abs=1e-12)
    a = stats.rm_anova(tidy(Y), "y")
    assert a["gg_epsilon"] == pytest.approx(1 / 3, abs=1e-8)


def test_gg_applied_when_sphericity_violated_and_not_when_it_holds():
    rng = np.random.default_rng(5)
    n = 20
    # strongly heterogeneous: C1 has a large, independent spread
    Y = rng.normal(size=(n, 1)) + rng.normal(size=(n, 4)) * np.array([4.0, 0.3, 0.3, 0.3]) + [2, 0, 0, 0]
    a = stats.rm_anova(tidy(Y), "y")
    assert a["sphericity_violated"] and a["correction"] == "greenhouse-geisser"
    import pingouin as pg
    long = tidy(Y)
    gg = pg.rm_anova(data=long, dv="y", within="condition", subject="participant", correction=True)
    assert a["p"] == a["p_gg"] == pytest.approx(float(gg["p_GG_corr"].iloc[0]), rel=1e-9)
    # exactly spherical by construction: the within-participant contrasts (orthonormal Helmert rows)
    # are whitened, so their sample covariance is a multiple of I, Mauchly's W = 1 and p = 1
    C = np.array([[1, -1, 0, 0], [1, 1, -2, 0], [1, 1, 1, -3]], float)
    C /= np.linalg.norm(C, axis=1, keepdims=True)
    X = rng.normal(size=(n, 3))
    X -= X.mean(0)
    X = X @ np.linalg.inv(np.linalg.cholesky(np.cov(X, rowvar=False)).T)
    Y2 = rng.normal(size=(n, 1)) + X @ C + [0.5, 0.0, 0.0, -0.5]
    a2 = stats.rm_anova(tidy(Y2), "y")
    assert a2["mauchly_W"] == pytest.approx(1.0, abs=1e-9) and a2["gg_epsilon"] == pytest.approx(1.0, abs=1e-9)
    assert not a2["sphericity_violated"] and a2["correction"] == "none"
    assert a2["p"] == a2["p_unc"] == pytest.approx(sps.f.sf(a2["F"], 3, 3 * (n - 1)), rel=1e-9)


def test_untestable_sphericity_is_corrected():
    """With n = 3 <= k - 1 Mauchly's test is undefined: both pipelines apply the GG correction
    (epsilon from numpy), rather than treating sphericity as holding."""
    Y = random_Y(21, n=3)
    a = stats.rm_anova(tidy(Y), "y")
    eps = stats.gg_epsilon_numpy(Y)
    assert not a["sphericity_testable"] and not a["sphericity_violated"] and a["correction"] == "greenhouse-geisser"
    assert a["p"] == pytest.approx(sps.f.sf(a["F"], 3 * eps, 6 * eps), rel=1e-9) and a["p"] != a["p_unc"]
    assert stats.decisions_numpy(Y)["significant"] == a["significant"]
    assert stats.rm_anova(tidy(random_Y(21, n=4)), "y")["sphericity_testable"]


def test_posthoc_bonferroni_is_k_times_paired_t():
    Y = random_Y(11, n=18)
    ph = stats.posthoc(tidy(Y), "y")
    assert len(ph) == 6
    for _, r in ph.iterrows():
        i, j = int(r["A"][1]) - 1, int(r["B"][1]) - 1
        t, p = sps.ttest_rel(Y[:, i], Y[:, j])
        assert r["T"] == pytest.approx(t, rel=1e-10)
        assert r["p_bonf"] == pytest.approx(min(1.0, 6 * p), rel=1e-10)
        assert r["significant"] == (min(1.0, 6 * p) < 0.05)


def test_posthoc_pair_with_zero_variance_differences_is_undefined():
    # C2 = C1 + 1 for every participant: the differences have no spread, so the pair has no test
    # (T and p NaN, not significant), not T = -inf, p = 0. The other pairs are tested as usual:
    # C1 - C3 = (0, -1, 1, -2): mean -0.5, sd sqrt(5/3), T = -0.5 / (sd / 2) = -sqrt(0.6);
    # with 3 dof the t CDF is 1/2 + (u / (1 + u^2) + atan(u)) / pi, u = t / sqrt(3) = sqrt(0.2),
    # so p = 1 - 2 (u / 1.2 + atan(u)) / pi = 0.49502.
    Y = np.array([[1, 2, 1, 5], [2, 3, 3, 1], [3, 4, 2, 2], [4, 5, 6, 2]], float)
    ph = stats.posthoc(tidy(Y), "y").set_index(["A", "B"])
    flat = ph.loc[("C1", "C2")]
    assert math.isnan(flat["T"]) and math.isnan(flat["p_unc"]) and math.isnan(flat["p_bonf"])
    assert not flat["significant"] and flat["dof"] == 3
    u = math.sqrt(0.2)
    p = 1 - 2 * (u / 1.2 + math.atan(u)) / math.pi
    assert ph.loc[("C1", "C3"), "T"] == pytest.approx(-math.sqrt(0.6), rel=1e-12)
    assert ph.loc[("C1", "C3"), "p_unc"] == pytest.approx(p, rel=1e-10)
    assert ph.loc[("C1", "C3"), "p_bonf"] == pytest.approx(min(1.0, 6 * p), rel=1e-10)
    assert not ph["significant"].any()


def test_condition_summary_by_hand():
    Y = [[1, 2], [3, 6], [5, 10]]          # C1: mean 3, sd 2; C2: mean 6, sd 4
    s = stats.condition_summary(tidy(Y), "y")
    assert s.loc["C1", "mean"] == 3 and s.loc["C1", "sd"] == pytest.approx(2)
    assert s.loc["C2", "se"] == pytest.approx(4 / math.sqrt(3))
    t = sps.t.ppf(0.975, 2)
    assert s.loc["C2", "ci95_high"] == pytest.approx(6 + t * 4 / math.sqrt(3))


# ------------------------------------------------------------------ bad input
def test_bad_inputs_are_clear_value_errors():
    Y = random_Y(1, n=6)
    df = tidy(Y)
    with pytest.raises(ValueError, match="at least 2 participants"):
        stats.rm_anova(df[df.participant == "P00"], "y")
    bad = df.copy()
    bad.loc[0, "condition"] = "C9"
    with pytest.raises(ValueError, match="unknown value"):
        stats.rm_anova(bad, "y")
    bad = df.copy()
    bad.loc[3, "y"] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        stats.posthoc(bad, "y")
    with pytest.raises(ValueError, match="unbalanced"):
        stats.rm_anova(df.drop(index=5), "y")
    with pytest.raises(ValueError, match="unbalanced"):
        stats.condition_summary(pd.concat([df, df.iloc[[0]]]), "y")
    with pytest.raises(ValueError, match="missing column"):
        stats.rm_anova(df, "nope")
    with pytest.raises(ValueError, match="numeric"):
        stats.rm_anova(df.assign(y="x"), "y")


# ------------------------------------------------------------------ the paper's numbers and notes
def test_paper_json_notes_hold():
    paper = stats.load_paper()
    for name, m in paper["measures"].items():
        # eta2p printed == F df1 / (F df1 + df2) to the printed 3 decimals
        assert stats.eta2p_from_F(m["F"], m["df1"], m["df2"]) == pytest.approx(m["eta2p"], abs=6e-4), name
        if m["gg_epsilon"] is not None:
            assert m["df1"] == pytest.approx(3 * m["gg_epsilon"], abs=2e-3)
            assert m["df2"] == pytest.approx(57 * m["gg_epsilon"], abs=0.1)
    # Mauchly p-values fit 5 df, not the printed 2 (with the second-order term of R's mauchly.test, n = 20)
    n, k, d = 20, 4, 3
    f = 1 - (2 * d * d + d + 2) / (6 * d * (n - 1))
    w2 = (d + 2) * (d - 1) * (d - 2) * (2 * d**3 + 6 * d**2 + 3 * k + 2) / (288 * ((n - 1) * d * f) ** 2)
    for name, m in paper["measures"].items():
        x = m["mauchly_chi2"]
        p5 = sps.chi2.sf(x, 5) + w2 * (sps.chi2.sf(x, 9) - sps.chi2.sf(x, 5))
        p2 = sps.chi2.sf(x, 2)
        printed = m["mauchly_p"]
        if printed.startswith("<"):
            assert p5 < float(printed[1:])
        else:
            assert p5 == pytest.approx(float(printed), abs=5e-4), name
            assert p2 != pytest.approx(float(printed), rel=0.3)     # 2 df does not fit
        assert (p5 < 0.05) == m["sphericity_violated"], name
    # 'SD' must be an SE: F >= MS_cond (k-1) / sum s_j^2 would be violated by the printed F
    n, k = 20, 4
    for name in ("workload", "trust", "usability"):
        m = paper["measures"][name]
        mu = np.array([m["mean"][c] for c in stats.CONDITIONS])
        s = np.array([m["spread_printed_as_SD"][c] for c in stats.CONDITIONS])
        ms_cond = n * ((mu - mu.mean()) ** 2).sum() / (k - 1)
        assert ms_cond * (k - 1) / (s ** 2).sum() > 4 * m["F"]          # impossible as SDs
        assert ms_cond * (k - 1) / (n * s ** 2).sum() < m["F"]          # consistent as SEs


def fake_study(seed=0, n=20):
    """A synthetic table shaped like the paper (for testing the table machinery only)."""
    rng = np.random.default_rng(seed)
    paper = stats.load_paper()
    rows = []
    for i in range(n):
        u = rng.normal()
        for j, c in enumerate(stats.CONDITIONS):
            r = {"participant": f"P{i:02d}", "condition": c}
            for name, col in stats.MEASURES.items():
                mu = paper["measures"][name]["mean"][c]
                mu = {"velocity": [0.73, 0.5, 0.55, 0.52][j], "assembly_time": 100.0}.get(name, mu)
                r[col] = mu + 0.1 * abs(mu) * (u + rng.normal())
            rows.append(r)
    return pd.DataFrame(rows)


def test_reproduction_table_verdicts_consistent():
    df = fake_study()
    paper = stats.load_paper()
    t = stats.reproduction_table(df, paper)
    assert {"measure", "quantity", "paper", "package", "test", "agree"} <= set(t.columns)
    tests = t[t.test]
    # 5 measures x (omnibus + sphericity + 6 pairs) + 3 velocity mean checks
    assert len(tests) == 5 * 8 + 3
    for name, col in stats.MEASURES.items():
        a = stats.rm_anova(df, col)
        row = t[(t.measure == name) & (t.quantity == "omnibus significant")].iloc[0]
        assert row["agree"] == (a["significant"] == paper["measures"][name]["significant"])
        assert row["package"] == a["significant"]
        ph = stats.posthoc(df, col).set_index(["A", "B"])
        r12 = t[(t.measure == name) & (t.quantity == "Bonferroni C1-C2 significant")].iloc[0]
        assert r12["package"] == bool(ph.loc[("C1", "C2"), "significant"])
        assert r12["paper"] == (["C1", "C2"] in paper["measures"][name]["bonferroni_pairs"])
    md = stats.to_markdown(t)
    assert md.count("\n") == len(t) + 2 and ("same" in md)
    v = stats.verdicts(t)
    assert v["tests"].sum() == len(tests)


def test_constant_table_refused_despite_round_off():
    # an all-constant table: the residuals are round-off (~1e-32), not error variance
    with pytest.raises(ValueError, match="no error variance"):
        stats.check_Y(np.full((3, 4), 0.37))


@pytest.mark.parametrize("n, k", [(20, 4), (6, 4), (3, 4), (2, 4), (5, 2), (4, 3)])
def test_decisions_batch_equals_decisions_numpy_one_table_at_a_time(n, k):
    """The vectorised decisions (the scoreboard's hundreds of draws) are decisions_numpy's, table by
    table: omnibus (GG when violated or untestable), Mauchly and every Bonferroni pair; F, eta2p,
    MS_error and epsilon equal the sums-of-squares formulas of rm_anova_numpy / gg_epsilon_numpy."""
    rng = np.random.default_rng(100 * n + k)
    Ys = (rng.normal(size=(60, n, k)) * rng.uniform(0.3, 3, size=k) + rng.normal(size=(60, n, 1))
          + 0.6 * np.arange(k))
    conds = [f"C{j + 1}" for j in range(k)]
    b = stats.decisions_batch(Ys)
    for d in range(len(Ys)):
        one = stats.decisions_numpy(Ys[d], conditions=conds)
        assert b["significant"][d] == one["significant"] and b["sphericity_violated"][d] == one["sphericity_violated"]
        assert list(b["pairs"][d]) == list(one["pairs"].values())
        r = stats.rm_anova_numpy(Ys[d])
        assert b["F"][d] == pytest.approx(r["F"], rel=1e-10) and b["eta2p"][d] == pytest.approx(r["eta2p"], rel=1e-10)
        assert b["ms_error"][d] == pytest.approx(r["SS_error"] / r["df2"], rel=1e-10)
        assert b["epsilon"][d] == pytest.approx(stats.gg_epsilon_numpy(Ys[d]), rel=1e-10)
    with pytest.raises(ValueError, match="Ys is invalid"):
        stats.decisions_batch(Ys[:, :1])
    with pytest.raises(ValueError, match="Ys is invalid"):
        stats.decisions_batch(Ys[0])


def test_decision_groups():
    """Targets of the fit are 'calibrated'; a questionnaire's pairs wait for the null model; the
    objective measures' decisions are 'physics', counted apart."""
    assert stats.decision_group("workload", "sphericity violated") == "calibrated"
    assert stats.decision_group("usability", "Bonferroni C3-C4 significant") == "questionnaire pair"
    assert stats.decision_group("assembly_time", "sphericity violated") == "physics"
    board = stats.scoreboard(stats.reproduction_table(fake_study()))
    assert list(board.index) == [*stats.DECISION_GROUPS, "all"]
    # 3 x (omnibus + sphericity), 3 x 6 pairs, velocity 8 + 3 mean checks and assembly time 8
    assert list(board["decisions"]) == [6, 18, 19, 43]


def test_a_zero_variance_pair_is_not_significant_in_every_decider():
    """decisions_numpy, decisions_batch and posthoc agree on a pair whose differences are identical
    (C2 = C1 + 1 for everybody): undefined, so not significant; the C1-C3 pair is an ordinary one."""
    rng = np.random.default_rng(3)
    Y = rng.normal(size=(6, 3))
    Y[:, 1] = Y[:, 0] + 1.0
    names = ("C1", "C2", "C3")
    one = stats.decisions_numpy(Y, conditions=names)["pairs"]
    batch = stats.decisions_batch(Y[None])["pairs"][0]
    assert one[("C1", "C2")] is False and not batch[0]
    assert [one[p] for p in stats.all_pairs(names)] == list(batch)
