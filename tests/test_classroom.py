"""hrc.play.classroom: the rows a play session writes, reading them back, a class's Williams orders, and
``hrc analyze`` on a class's table."""
import csv
import math

import numpy as np
import pandas as pd
import pytest

from hrc.play import analysis as class_analysis
from hrc.play import classroom
from hrc.study import design as study

RATINGS = {"effort": 3, "rushed": 5, "trust": 6, "ease": 4}


@pytest.fixture(scope="module")
def measures():
    """The measures of a real (short) trial: what a play session hands to make_row."""
    from hrc import human
    from hrc.trial import loop as trial

    p = human.population(2, 0)[0]
    return trial.run_trial(p, "C2", seed=1, max_time=2.0).measures


def _row(measures, **kw):
    args = dict(player="ada", condition="C2", order=2, sequence="C1-C2-C4-C3", trial_seed=7, ratings=RATINGS,
                instruments=None)
    args.update(kw)
    return classroom.make_row(measures, **args)


# --------------------------------------------------------------------------- row API
def test_row_columns_are_the_study_tables_then_ratings_and_player():
    """The study columns are read here from the shipped CSV's header line (not from the module)."""
    with open(study.STUDY_PATH, newline="") as fh:
        header = next(csv.reader(fh))
    assert classroom.STUDY_COLUMNS == tuple(header)
    assert classroom.ROW_COLUMNS == tuple(header) + (
        "rating_effort", "rating_rushed", "rating_trust", "rating_ease", "player")


def test_instrument_ranges_are_the_synthetic_studys():
    """Raw TLX 0-100, Jian 1-7, CSUQ 1-7 (as hrc.study.questionnaires.QUESTIONNAIRES scores them)."""
    got = {c: (i.lo, i.hi) for c, i in classroom.INSTRUMENTS.items()}
    assert got == {"workload_tlx": (0.0, 100.0), "trust_jian": (1.0, 7.0), "usability_ibm": (1.0, 7.0)}
    for r in classroom.RATINGS.values():
        assert (r.lo, r.hi) == (1, 7) and r.question.endswith("?") and r.low and r.high


def test_make_row_fills_every_column(measures):
    row = _row(measures, instruments={"trust_jian": 5.25}, a_hat=0.8, b_hat=0.05, c_hat=0.1, T_min=0.4)
    assert tuple(row) == classroom.ROW_COLUMNS
    assert row["participant"] == row["player"] == "ada"
    assert (row["condition"], row["order"], row["sequence"], row["trial_seed"]) == ("C2", 2, "C1-C2-C4-C3", 7)
    assert (row["a_hat"], row["b_hat"], row["c_hat"], row["T_min"], row["wheel_style"]) == (0.8, 0.05, 0.1, 0.4, "")
    for k in classroom.MEASURE_COLUMNS:
        assert row[k] == measures[k]
    assert row["trust_jian"] == 5.25 and math.isnan(row["workload_tlx"]) and math.isnan(row["usability_ibm"])
    assert (row["rating_effort"], row["rating_rushed"], row["rating_trust"], row["rating_ease"]) == (3, 5, 6, 4)
    bare = _row(measures)
    assert all(math.isnan(bare[k]) for k in ("a_hat", "b_hat", "c_hat", "T_min", *classroom.INSTRUMENTS))


@pytest.mark.parametrize("kw, words", [
    ({"player": ""}, "player = ''"),
    ({"player": "../x"}, "player = '../x'"),
    ({"player": 3}, "player = 3"),
    ({"condition": "no-such-condition"}, "condition = 'no-such-condition'"),
    ({"order": 0}, "order = 0"),
    ({"order": 5}, "order = 5"),
    ({"order": 2.0}, "order = 2.0"),
    ({"order": 1}, "position 1 of sequence"),
    ({"sequence": "C1-C2-C2-C3"}, "sequence = 'C1-C2-C2-C3'"),
    ({"trial_seed": -1}, "trial_seed = -1"),
    ({"trial_seed": True}, "trial_seed = True"),
    ({"ratings": {"effort": 3}}, "missing rushed, trust, ease"),
    ({"ratings": {**RATINGS, "fun": 2}}, "unknown fun"),
    ({"ratings": {**RATINGS, "ease": 8}}, "ratings['ease'] = 8"),
    ({"ratings": {**RATINGS, "ease": 4.5}}, "ratings['ease'] = 4.5"),
    ({"instruments": {"workload_tlx": 120}}, "instruments['workload_tlx'] = 120"),
    ({"instruments": {"trust_jian": 0.5}}, "instruments['trust_jian'] = 0.5"),
    ({"instruments": {"tlx": 50}}, "instruments['tlx']"),
    ({"a_hat": "0.8"}, "a_hat = '0.8'"),
    ({"T_min": math.inf}, "T_min = inf"),
    ({"wheel_style": 3}, "wheel_style = 3"),
    ({"colour": "red"}, "colour"),
])
def test_make_row_refuses_bad_fields_naming_them(measures, kw, words):
    with pytest.raises(ValueError) as e:
        _row(measures, **kw)
    assert words in str(e.value)


@pytest.mark.parametrize("change, words", [
    ({"v_avg": math.nan}, "measures['v_avg'] = nan"),
    ({"safety_stops": 1.5}, "measures['safety_stops'] = 1.5"),
    ({"finished": 1}, "measures['finished'] = 1"),
    ({"condition": "C3"}, "measures['condition'] = 'C3'"),
    ({"rms_sync": -1.0}, "measures['rms_sync'] = -1.0"),
])
def test_make_row_refuses_bad_measures(measures, change, words):
    with pytest.raises(ValueError, match=None) as e:
        _row({**measures, **change})
    assert words in str(e.value)
    m = dict(measures)
    del m["mean_trust"]
    with pytest.raises(ValueError, match="lacks mean_trust"):
        _row(m)


def test_write_and_read_rows_round_trip(measures, tmp_path):
    a = _row(measures, instruments={"workload_tlx": 35.0, "trust_jian": 4.75, "usability_ibm": 5.0})
    b = _row({**measures, "condition": "C1"}, player="007", condition="C1", order=1, trial_seed=3, T_min=0.42)
    pa, pb = classroom.write_row(tmp_path / "rows", a), classroom.write_row(tmp_path / "rows", b)
    assert (pa.name, pb.name) == ("ada_C2.csv", "007_C1.csv")
    assert sorted(p.name for p in (tmp_path / "rows").iterdir()) == ["007_C1.csv", "ada_C2.csv"]   # no temp left
    df = classroom.read_rows([tmp_path / "rows"])
    assert tuple(df.columns) == classroom.ROW_COLUMNS and len(df) == 2
    assert list(df["player"]) == ["007", "ada"]           # a digit-only name stays text, sorted as text
    got = df.iloc[1]
    for k, v in a.items():
        if isinstance(v, float) and math.isnan(v):
            assert math.isnan(got[k]), k
        else:
            assert got[k] == v, k                          # floats round-trip exactly through the CSV
    assert df.iloc[0]["T_min"] == 0.42 and df.iloc[0]["wheel_style"] == ""
    # a file and the folder name the same rows; a rewrite replaces the file
    assert len(classroom.read_rows([pa, pb])) == 2
    classroom.write_row(tmp_path / "rows", {**a, "rating_ease": 7})
    assert classroom.read_rows(tmp_path / "rows").set_index("player").loc["ada", "rating_ease"] == 7


def test_write_row_is_atomic(measures, tmp_path, monkeypatch):
    """A write that fails half-way leaves the earlier file as it was and no temporary file behind."""
    old = _row(measures)
    path = classroom.write_row(tmp_path, old)
    before = path.read_bytes()

    def half_then_fail(self, fh, **kw):
        fh.write("participant,cond")
        raise OSError("disk full")

    monkeypatch.setattr(pd.DataFrame, "to_csv", half_then_fail)
    with pytest.raises(OSError, match="disk full"):
        classroom.write_row(tmp_path, {**old, "rating_ease": 1})
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_read_rows_refuses_what_is_not_rows(tmp_path, measures):
    with pytest.raises(ValueError, match="no such file or folder"):
        classroom.read_rows([tmp_path / "missing"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no .csv rows"):
        classroom.read_rows(tmp_path / "empty")
    study.load_default_study().head(2).to_csv(tmp_path / "study.csv", index=False)
    with pytest.raises(ValueError, match="missing column.*rating_effort"):
        classroom.read_rows(tmp_path / "study.csv")
    with pytest.raises(ValueError, match="must be a dict from hrc.play.classroom.make_row"):
        classroom.write_row(tmp_path, {"player": "x"})
    with pytest.raises(ValueError, match="not a folder"):
        classroom.write_row(tmp_path / "study.csv", _row(measures))


def test_class_orders_follow_the_williams_square():
    """Eight students: rows 0..3 of the 4x4 Williams square twice, worked out by hand from its rule
    (row 0 = 0, 1, 3, 2; row i adds i mod 4)."""
    names = [f"s{i}" for i in range(8)]
    orders = classroom.class_orders(names)
    assert list(orders) == names
    by_hand = [("C1", "C2", "C4", "C3"), ("C2", "C3", "C1", "C4"), ("C3", "C4", "C2", "C1"), ("C4", "C1", "C3", "C2")]
    assert [orders[n] for n in names] == by_hand * 2
    # balanced: each condition twice in each position, each ordered neighbour pair twice
    for pos in range(4):
        assert sorted(o[pos] for o in orders.values()) == sorted(["C1", "C2", "C3", "C4"] * 2)
    pairs = [(o[j], o[j + 1]) for o in orders.values() for j in range(3)]
    assert all(pairs.count(p) == 2 for p in set(pairs)) and len(set(pairs)) == 12
    with pytest.raises(ValueError, match="s1 given more than once"):
        classroom.class_orders(["s1", "s2", "s1"])
    with pytest.raises(ValueError, match="at least 2 players"):
        classroom.class_orders(["s1"])
    with pytest.raises(ValueError, match="names\\[\\] = 'a b'"):
        classroom.class_orders(["a b", "c"])
    assert np.all([len(set(o)) == 4 for o in orders.values()])


# --------------------------------------------------------------------------- a class's table and hrc analyze
def _class_rows(n_players=6, instruments=True):
    """A synthetic class: the first n participants of the shipped synthetic study turned into rows
    through make_row (their measures, orders, seeds and identification), ratings drawn from a seeded
    generator so that they vary by condition and player."""
    df = study.load_default_study()
    rng = np.random.default_rng(12)
    rows = []
    for i in range(n_players):
        for r in df[df["participant"] == i].to_dict("records"):
            bump = {"C1": 1, "C2": 0, "C3": -1, "C4": -2}[r["condition"]]
            ratings = {k: int(np.clip(rng.integers(2, 6) + (bump if k == "effort" else 0), 1, 7)) for k in classroom.RATINGS}
            rows.append(classroom.make_row(
                {k: r[k] for k in classroom.MEASURE_COLUMNS}, player=f"p{i}", condition=r["condition"], order=r["order"],
                sequence=r["sequence"], trial_seed=r["trial_seed"], ratings=ratings,
                instruments={c: r[c] for c in classroom.INSTRUMENTS} if instruments else None,
                a_hat=r["a_hat"], b_hat=r["b_hat"], c_hat=r["c_hat"], T_min=r["T_min"]))
    return rows


@pytest.fixture(scope="module")
def class_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("class")
    for row in _class_rows():
        classroom.write_row(d, row)
    return d


def test_analyze_equals_pingouin_and_statsmodels_directly(class_dir, tmp_path):
    """F, p (uncorrected and GG), eta2p and Mauchly of every measure equal pingouin.rm_anova on the raw
    long table, F equals statsmodels AnovaRM, and each Bonferroni p equals scipy's paired t-test x 6."""
    import pingouin as pg
    from scipy import stats as sps
    from statsmodels.stats.anova import AnovaRM

    table = classroom.read_rows(class_dir)
    assert len(table) == 24 and table["player"].nunique() == 6
    res = class_analysis.analyze(table, tmp_path / "a")
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == ["anova.csv", "fig12.png", "posthoc.csv",
                                                                  "ratings.png", "report.md"]
    anova = res["anova"].set_index("name")
    cols = {"velocity": "v_avg", "assembly_time": "assembly_time_s", "workload": "workload_tlx", "trust": "trust_jian",
            "usability": "usability_ibm", "rating_effort": "rating_effort", "rating_rushed": "rating_rushed",
            "rating_trust": "rating_trust", "rating_ease": "rating_ease"}
    assert list(anova.index) == list(cols)
    raw = pd.DataFrame(_class_rows())
    for name, col in cols.items():
        long = raw[["player", "condition", col]].astype({col: float})
        ref = pg.rm_anova(data=long, dv=col, within="condition", subject="player", correction=True).iloc[0]
        sm = AnovaRM(long, depvar=col, subject="player", within=["condition"]).fit().anova_table.iloc[0]
        a = anova.loc[name]
        assert a["F"] == pytest.approx(ref["F"], rel=1e-9) == pytest.approx(sm["F Value"], rel=1e-9)
        assert a["p_unc"] == pytest.approx(ref["p_unc"], rel=1e-9) == pytest.approx(sm["Pr > F"], rel=1e-9)
        assert a["p_gg"] == pytest.approx(ref["p_GG_corr"], rel=1e-9)
        assert a["gg_epsilon"] == pytest.approx(ref["eps"], rel=1e-9)
        assert a["mauchly_p"] == pytest.approx(ref["p_spher"], rel=1e-9)
        ss_eff = a["F"] * 3 / (a["F"] * 3 + 15)                   # eta2p = F df1 / (F df1 + df2), df = 3, 15
        assert a["eta2p"] == pytest.approx(ss_eff, rel=1e-9)
        assert a["p"] == (a["p_gg"] if a["sphericity_violated"] else a["p_unc"])
        w = long.pivot(index="player", columns="condition", values=col)
        ph = res["posthoc"][res["posthoc"]["name"] == name]
        for r in ph.itertuples():
            p = sps.ttest_rel(w[r.A], w[r.B]).pvalue
            assert r.p_bonf == pytest.approx(min(1.0, 6 * p), rel=1e-9)
    # the effort rating was built to fall from C1 to C4: the one rating whose F stands out
    assert anova.loc["rating_effort", "F"] > max(anova.loc[["rating_rushed", "rating_trust", "rating_ease"], "F"])
    # beside the synthetic study: its F is the shipped study's own (20 participants)
    from hrc import stats

    syn = res["synthetic"].set_index(["measure", "quantity"])
    full = study.load_default_study()
    assert syn.loc[("velocity", "F"), "synthetic"] == pytest.approx(stats.rm_anova(full, "v_avg")["F"], rel=1e-12)
    assert syn.loc[("velocity", "F"), "class"] == pytest.approx(anova.loc["velocity", "F"], rel=1e-12)
    assert syn.loc[("velocity", "mean C1"), "paper"] == stats.load_paper()["measures"]["velocity"]["mean"]["C1"]
    assert syn.loc[("velocity", "mean C1"), "class"] == pytest.approx(w_mean(raw, "v_avg", "C1"))
    assert set(res["paper"]["measure"]) == {"workload", "trust", "usability", "velocity", "assembly_time"}
    report = (tmp_path / "a" / "report.md").read_text()
    assert "6 players x 4 conditions" in report and "rating_effort" in report and "Beside the paper" in report
    assert pd.read_csv(tmp_path / "a" / "anova.csv")["F"].tolist() == pytest.approx(anova["F"].tolist(), rel=1e-12)


def w_mean(raw, col, cond):
    return float(raw.loc[raw["condition"] == cond, col].astype(float).mean())


def test_analyze_without_the_paper_questionnaires(tmp_path):
    """Nobody filled the paper forms: the objective measures and the ratings are analysed, the
    instruments left out (and said so), Fig. 12 has the two objective panels."""
    rows = _class_rows(n_players=3, instruments=False)
    res = class_analysis.analyze(pd.DataFrame(rows), tmp_path / "b")
    assert list(res["anova"]["name"]) == ["velocity", "assembly_time", "rating_effort", "rating_rushed",
                                          "rating_trust", "rating_ease"]
    assert set(res["synthetic"]["measure"]) == {"velocity", "assembly_time"}
    assert "Not analysed, nobody filled them" in res["report"]
    assert (tmp_path / "b" / "fig12.png").stat().st_size > 10_000
    assert "A '-' p: the two conditions differ by the same amount for every player" in res["report"]
    # n = 3 <= k - 1: Mauchly untestable, the GG p applies
    a = res["anova"].iloc[0]
    assert a["n"] == 3 and a["correction"] == "greenhouse-geisser" and a["p"] == a["p_gg"]


def test_a_rating_without_variance_is_left_out_and_said(tmp_path):
    """Everybody gave every condition the same ease: its F is 0/0, so it is skipped with the reason."""
    rows = [{**r, "rating_ease": 4} for r in _class_rows(n_players=4)]
    res = class_analysis.analyze(pd.DataFrame(rows), tmp_path / "e")
    assert "rating_ease" not in set(res["anova"]["name"]) and "rating_effort" in set(res["anova"]["name"])
    assert "Not analysed: rating_ease (measure 'rating_ease' has no error variance" in res["report"]


def _table():
    return pd.DataFrame(_class_rows(n_players=3))


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.drop(columns="rating_ease"), "missing column(s) rating_ease"),
    (lambda t: t[~((t.player == "p1") & (t.condition == "C3"))], "p1 lacks C3"),
    (lambda t: pd.concat([t, t.iloc[[0]]]), "player/condition given more than once: p0/C1"),
    (lambda t: t[t.player == "p0"], "needs at least 2 players"),
    (lambda t: t.assign(v_avg=t.v_avg.where(t.index != 5, np.nan)), "measure v_avg must be a finite number"),
    (lambda t: t.assign(rating_trust=t.rating_trust.where(t.index != 2, 9)), "rating rating_trust must be an integer 1..7"),
    (lambda t: t.assign(workload_tlx=t.workload_tlx.where(t.index != 2, 101.0)), "instrument workload_tlx must lie in [0, 100]"),
    (lambda t: t.assign(order=t.order.where(t.index != 0, 4)), "player p0, condition C1: order = 4 is invalid"),
    (lambda t: t.assign(sequence=t.sequence.where(t.index != 0, "C4-C3-C2-C1")), "player p0's rows disagree on the sequence"),
    (lambda t: t.assign(condition=t.condition.where(t.index != 0, "C9")), "unknown value(s) ['C9']"),
    (lambda t: t.iloc[0:0], "the class table is empty"),
])
def test_check_class_table_names_the_problem(edit, words):
    with pytest.raises(ValueError) as e:
        classroom.check_class_table(edit(_table()))
    assert words in str(e.value)


def test_check_class_table_passes_a_good_table_and_refuses_a_non_table():
    t = _table()
    out = classroom.check_class_table(t.sample(frac=1.0, random_state=0))
    assert list(out["player"]) == sorted(t["player"]) and list(out["condition"][:4]) == ["C1", "C2", "C3", "C4"]
    with pytest.raises(ValueError, match="must be a pandas DataFrame"):
        classroom.check_class_table([1, 2])


def _cli(argv):
    import argparse

    p = argparse.ArgumentParser(prog="hrc")
    class_analysis.add_parser(p.add_subparsers(dest="command", required=True))
    args = p.parse_args(argv)
    return args.func(args)


def test_cli_analyze(class_dir, tmp_path, capsys):
    assert _cli(["analyze", str(class_dir), "--out", str(tmp_path / "c")]) == 0
    printed = capsys.readouterr().out
    assert "| velocity | 6 |" in printed and "written to" in printed
    assert (tmp_path / "c" / "fig12.png").is_file()
    # one player only: exit 2, one line naming the rule, nothing written
    one = tmp_path / "one"
    for row in _class_rows(n_players=1):
        classroom.write_row(one, row)
    assert _cli(["analyze", str(one), "--out", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "at least 2 players" in err and not (tmp_path / "d").exists()
    assert _cli(["analyze", str(tmp_path / "nope"), "--out", str(tmp_path / "d")]) == 2
    assert "no such file or folder" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        _cli(["analyze", "--help"])
    helptext = capsys.readouterr().out
    assert "Example:" in helptext and "python -m hrc analyze" in helptext and "(default: out/analyze)" in helptext


def test_condition_panels_draw_the_condition_means_of_any_columns():
    """The one drawing of Fig. 12's panels (``fig12`` and the class figures use it): each bar is the
    condition mean worked out here with pandas, one panel per item, titles and the bar label kept."""
    import matplotlib

    matplotlib.use("Agg")
    from hrc.figures import study as fstudy

    df = pd.DataFrame(_class_rows(6))
    items = [("v_avg", "velocity", "velocity"), ("rating_effort", "effort", None)]
    fig = fstudy.condition_panels(df, items, paper=None, label="class")
    assert [ax.get_title() for ax in fig.axes] == ["velocity", "effort"]
    for ax, (col, _, _) in zip(fig.axes, items):
        want = df.groupby("condition")[col].mean().reindex(["C1", "C2", "C3", "C4"]).to_numpy()
        got = [p.get_height() for p in ax.patches[:4]]
        np.testing.assert_allclose(got, want, rtol=1e-12)
    assert fig.axes[0].get_legend_handles_labels()[1] == ["class"]
