"""The conditions as data (``hrc.conditions``) and the trial loop built from them (``hrc.trial.loop``):
what C1..C4 mean is written once, the log's columns are declared once, the speed decision is one
object per kind of condition, and an MPC can be handed to a trial (``mpc_factory``)."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from hrc import __main__ as cli
from hrc import conditions, human, screen, stats
from hrc.book import bench
from hrc.params import DEFAULT
from hrc.study import design as study
from hrc.study import response
from hrc.trial import loop as trial

HRC = Path(__file__).resolve().parent.parent / "hrc"


def test_the_four_conditions_of_section_v_a():
    # Section V-A: C1 manual wheel; C2 pHRI MPC; C3 adds trust; C4 adds the robot's emotion (faces).
    got = {c.name: (c.speed, c.trust_paths, c.shows_trust, c.faces) for c in conditions.ALL}
    assert got == {"C1": ("wheel", False, False, False), "C2": ("phri_mpc", False, False, False),
                   "C3": ("trust_mpc", True, True, False), "C4": ("trust_mpc", True, True, True)}
    assert conditions.CONDITIONS == ("C1", "C2", "C3", "C4")
    assert [c.autonomous for c in conditions.ALL] == [False, True, True, True]
    assert conditions.get("C3").screen == ("v", "S_H", "S_R", "T", "P_R", "P_H")
    assert conditions.get("C2").screen == ("v", "S_H", "S_R")


def test_get_and_index():
    assert conditions.get("C4") is conditions.C4
    assert conditions.get(conditions.C2) is conditions.C2
    assert [conditions.index(c) for c in conditions.CONDITIONS] == [0, 1, 2, 3]
    assert conditions.where(lambda c: c.faces) == ("C4",)
    for bad in ("no-such-condition", "c1", "", None, 1, ("C1",)):
        with pytest.raises(ValueError, match=r"condition = .* is invalid: must be one of C1, C2, C3, C4"):
            conditions.get(bad)
    with pytest.raises(ValueError, match="speed"):
        conditions.Condition("C9", "x", "joystick", False, (), False)
    with pytest.raises(AttributeError):
        conditions.C1.faces = True          # frozen


def test_one_definition_of_the_names():
    for mod in (trial, stats, study, screen, cli):
        assert mod.CONDITIONS is conditions.CONDITIONS, mod.__name__


def test_what_other_modules_derive_from_the_conditions():
    assert response.FLAG_CONDITIONS == {"autonomy": ("C2", "C3", "C4"), "display": ("C3", "C4"), "faces": ("C4",)}
    assert [screen.shows_face(c) for c in conditions.CONDITIONS] == [False, False, False, True]
    assert [len(screen.quantities(c)) for c in conditions.CONDITIONS] == [3, 3, 6, 6]
    assert set(trial.SPEED_SOURCES) == set(conditions.SPEED_SOURCES)


_COMPARISON = re.compile(r"""(==|!=|\bin|\bnot in)\s*\(?\s*["']C[1-4]["']""")


def test_no_module_compares_condition_names_outside_conditions_py():
    """Meaning lives in hrc/conditions.py: elsewhere a condition name may be passed or printed,
    never compared ('== "C4"', 'in ("C3", "C4")')."""
    offenders = []
    for path in sorted(HRC.rglob("*.py")):
        if path.name == "conditions.py":
            continue
        for i, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            if _COMPARISON.search(code):
                offenders.append(f"{path.relative_to(HRC)}:{i}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def test_one_tuple_of_conditions_in_the_sources():
    hits = [str(p.relative_to(HRC)) for p in sorted(HRC.rglob("*.py")) if p.name != "conditions.py"
            and re.search(r"""\(\s*["']C1["'],\s*["']C2["'],\s*["']C3["'],\s*["']C4["']\s*\)""", p.read_text())]
    assert hits == [], hits


# --------------------------------------------------------------------------- the log, declared once
def test_log_columns_are_declared_with_units():
    names = trial.COLUMN_NAMES
    assert len(set(names)) == len(names) == len(trial.LOG_COLUMNS) == 41
    assert all(c.unit and c.description for c in trial.LOG_COLUMNS)
    units = {c.name: c.unit for c in trial.LOG_COLUMNS}
    assert units["t"] == "s" and units["ee_x"] == units["distance"] == units["I_S"] == "m"
    assert units["q_s0"] == "rad" and units["v"] == "1" and units["v_h"] == "m/s"


@pytest.fixture(scope="module")
def short_c3():
    calls: list = []
    res = trial.run_trial(human.population(2, 0)[1], "C3", 5, max_time=1.0,
                          mpc_factory=bench.recording_mpc_factory(calls))
    return res, calls


def test_the_log_has_the_declared_columns(short_c3):
    res, _ = short_c3
    assert tuple(res.log.columns) == trial.COLUMN_NAMES
    assert len(res.log) == 100                                  # 1 s of 10 ms ticks
    assert res.log["tracking"].dtype == bool and res.log["stop"].dtype == bool
    np.testing.assert_allclose(res.log["t"], np.arange(100) * DEFAULT.control.Ts_clik)
    # the columns computed from others, recomputed here
    ee, hand = res.log[["ee_x", "ee_y", "ee_z"]].to_numpy(), res.log[["hand_x", "hand_y", "hand_z"]].to_numpy()
    np.testing.assert_allclose(res.log["distance"], np.linalg.norm(ee - hand, axis=1), atol=1e-15)
    np.testing.assert_allclose(res.log["I_E"], res.log["S_R"] - res.log["S_H"], atol=1e-15)
    assert res.log["emotion"].eq("").all()                      # C3 shows no face


def test_mpc_factory_receives_every_solve(short_c3):
    res, calls = short_c3
    # one solve per MPC tick: ticks 0, 10, ..., 90 of the 100 ticks
    assert len(calls) == 10 and all(kind == "trust" for kind, _ in calls)
    assert res.measures["mpc_solve_ms_median"] > 0
    S_R0 = [c["S_R0"] for _, c in calls]
    np.testing.assert_allclose(S_R0, res.log["S_R"].to_numpy()[::10], atol=0)


def test_mpc_factory_builds_what_the_condition_says():
    assert type(trial.make_mpc(conditions.C2, DEFAULT)).__name__ == "PHRIMPC"
    assert type(trial.make_mpc("C4", DEFAULT)).__name__ == "TrustMPC"
    built = []

    def factory(cond, params):
        built.append(cond.name)
        return trial.make_mpc(cond, params)

    res = trial.run_trial(human.population(1, 0)[0], "C2", 0, max_time=0.3, mpc_factory=factory)
    assert built == ["C2"] and (res.log["mpc_status"] != "none").all()
    trial.run_trial(human.population(1, 0)[0], "C1", 0, max_time=0.1, mpc_factory=factory)
    assert built == ["C2"]                                      # the wheel needs no MPC


def test_human_model_must_be_a_hand_model():
    assert isinstance(human.Human(human.population(1, 0)[0], rng=np.random.default_rng(0)), human.WheelHand)
    with pytest.raises(ValueError, match=r"human_model = .*HandModel"):
        trial.run_trial(human.population(1, 0)[0], "C2", 0, max_time=0.1, human_model=object())


# --------------------------------------------------------------------------- runnable vs the study's
C5 = conditions.Condition("C5", "trust MPC, screen, no faces", "trust_mpc", True, conditions.SCREEN_TRUST, False)
"""Issue 32's new condition: C4's controller, its faces off, its screen on (one entry, in a test)."""


@pytest.fixture
def with_c5(monkeypatch):
    """C5 added to the one table of runnable conditions, and only there, for one test."""
    monkeypatch.setitem(conditions.RUNNABLE, "C5", C5)
    return C5


def test_the_study_and_the_runnable_conditions_are_apart(with_c5):
    assert conditions.runnable() == ("C1", "C2", "C3", "C4", "C5") and conditions.get("C5") is C5
    assert conditions.STUDY_CONDITIONS == conditions.CONDITIONS == ("C1", "C2", "C3", "C4")
    assert conditions.ALL == (conditions.C1, conditions.C2, conditions.C3, conditions.C4)
    # the study's design, flags and statistics are the four's still
    assert all(sorted(o) == ["C1", "C2", "C3", "C4"] for o in study.condition_orders(8))
    assert response.FLAG_CONDITIONS["faces"] == ("C4",) and conditions.where(lambda c: c.shows_trust) == ("C3", "C4")
    assert stats.CONDITIONS == ("C1", "C2", "C3", "C4")
    with pytest.raises(ValueError, match=r"'C5' is invalid here: not one of the study's conditions C1, C2, C3, C4"):
        conditions.index("C5")
    # what the screen and the faces of C5 are, read from its entry
    assert screen.quantities("C5") == conditions.SCREEN_TRUST and not screen.shows_face("C5")


def test_seed_keys_keep_the_study_and_give_a_new_condition_its_own(with_c5):
    import hashlib

    assert [conditions.seed_key(c) for c in ("C1", "C2", "C3", "C4")] == [0, 1, 2, 3]   # as conditions.index
    # 4 + the first 8 bytes of SHA-256("C5"), big-endian: worked out here from hashlib alone
    assert conditions.seed_key("C5") == 4 + int(hashlib.sha256(b"C5").hexdigest()[:16], 16)
    assert conditions.seed_key(C5) == conditions.seed_key("C5") > 3


def test_a_new_condition_runs_a_short_trial(with_c5, short_c3):
    calls: list = []
    res = trial.run_trial(human.population(2, 0)[1], "C5", 5, max_time=1.0,
                          mpc_factory=bench.recording_mpc_factory(calls))
    assert len(res.log) == 100 and len(calls) == 10 and all(kind == "trust" for kind, _ in calls)   # eq. (23)
    assert res.log["emotion"].eq("").all()                               # faces off
    # C3's entry says the same, but C5's streams are its own: another hand, another trial
    c3, _ = short_c3
    assert not np.array_equal(res.log[["hand_x", "hand_y"]].to_numpy(), c3.log[["hand_x", "hand_y"]].to_numpy())


def test_hrc_trial_runs_a_new_condition_after_the_study_four(with_c5, tmp_path, capsys):
    import json

    out = tmp_path / "c5"
    assert cli.main(["trial", "--participant", "0", "--population", "2", "--condition", "C5", "--max-time", "0.3",
                     "--out", str(out)]) == 0
    run = json.loads((out / "run.json").read_text())
    assert run["condition"] == "C5" and run["study_trial"]["position"] == 5       # after the participant's four
    assert run["study_trial"]["products_before"] == DEFAULT.task.n_training + 4 * DEFAULT.task.N_p
    _, study_seeds = study._participant_stream(0, 0)                               # the four study trials' seeds
    assert sorted(study_seeds) == ["C1", "C2", "C3", "C4"] and run["study_trial"]["trial_seed"] not in study_seeds.values()


def test_an_unknown_condition_is_refused_naming_the_runnable_ones(with_c5, capsys):
    with pytest.raises(ValueError, match=r"condition = 'no-such-condition' is invalid: must be one of C1, C2, C3, C4, C5"):
        trial.run_trial(human.population(1, 0)[0], "no-such-condition", 0, max_time=0.1)
    with pytest.raises(SystemExit):
        cli.main(["trial", "--participant", "0", "--condition", "no-such-condition", "--out", "o"])
    assert "invalid choice: 'no-such-condition'" in capsys.readouterr().err
    with pytest.raises(ValueError, match=r"condition 'C1' is already registered"):
        conditions.register(conditions.Condition("C1", "x", "trust_mpc", True, (), False))
    assert conditions.register(C5) is C5                                 # the same entry again is fine
