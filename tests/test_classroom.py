"""hrc.classroom: the rows a play session writes, reading them back, a class's Williams orders, and
``hrc analyze`` on a class's table."""
import csv
import math

import numpy as np
import pytest

from hrc import classroom, study

RATINGS = {"effort": 3, "rushed": 5, "trust": 6, "ease": 4}


@pytest.fixture(scope="module")
def measures():
    """The measures of a real (short) trial: what a play session hands to make_row."""
    from hrc import human, trial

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
    """Raw TLX 0-100, Jian 1-7, CSUQ 1-7 (as hrc.study.QUESTIONNAIRES scores them)."""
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
    ({"condition": "C5"}, "condition = 'C5'"),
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


def test_read_rows_refuses_what_is_not_rows(tmp_path, measures):
    with pytest.raises(ValueError, match="no such file or folder"):
        classroom.read_rows([tmp_path / "missing"])
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="holds no .csv rows"):
        classroom.read_rows(tmp_path / "empty")
    study.load_default_study().head(2).to_csv(tmp_path / "study.csv", index=False)
    with pytest.raises(ValueError, match="missing column.*rating_effort"):
        classroom.read_rows(tmp_path / "study.csv")
    with pytest.raises(ValueError, match="must be a dict from hrc.classroom.make_row"):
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
