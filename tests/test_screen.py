"""Information screen of Fig. 9b: what it shows per condition (Section IV-F)."""
import matplotlib

matplotlib.use("Agg")
import numpy as np
import pandas as pd
import pytest

from hrc import screen


@pytest.fixture
def log():
    return pd.DataFrame({"t": [0.0, 0.1, 0.2], "v": [0.2, 0.5, 0.0], "S_H": [0.1, 0.2, 0.3],
                         "S_R": [0.1, 0.3, 0.9], "T": [0.8, 0.7, 0.6], "P_R": [0.9, 0.85, 0.4],
                         "P_H": [0.95, 0.65, 0.3], "emotion": ["happy", "happy", "bored"],
                         "hand_x": [1.0, 1.0, np.nan], "hand_y": [0.2, 0.2, 0.2], "hand_z": [0.0, 0.0, 0.0],
                         "part_current": ["I-drive"] * 3, "part_next": ["switch row"] * 3})


def _texts(fig):
    out = []
    for ax in fig.axes:
        out += [t.get_text() for t in [*ax.texts, *ax.get_yticklabels()]]
        out += [ax.get_title(loc=loc) for loc in ("left", "center", "right")]
    return " ".join(out)


def test_c4_shows_everything(log):
    fig = screen.info_screen(log, k=1, condition="C4")
    txt = _texts(fig)
    for word in ("velocity", "S_H", "S_R", "trust", "robot performance P_R", "human performance P_H",
                 "I-drive", "switch row", "happy"):
        assert word in txt
    assert len(fig.axes) == 2 and fig.axes[1].images  # the face
    assert "0.50" in txt and "0.70" in txt  # v and T of tick 1
    assert "0.85" in txt and "0.65" in txt  # P_R and P_H of tick 1


@pytest.mark.parametrize("condition", ["C1", "C2"])
def test_c1_c2_show_only_v_SH_SR(log, condition):
    """Section IV-F: manual control shows v, S_H, S_R only; C2's screen is not given by the paper,
    and we show the states its controller uses (no trust: the trust simulator serves C3 and C4, IV-E)."""
    fig = screen.info_screen(log.drop(columns=["T", "P_R", "P_H", "emotion"]), k=0, condition=condition)
    txt = _texts(fig)
    assert "trust" not in txt and "performance" not in txt and len(fig.axes) == 1
    assert [t.get_text() for t in fig.axes[0].get_yticklabels()] == [screen.LABELS[n] for n in ("v", "S_H", "S_R")]


def test_c3_shows_trust_and_performances_but_no_face(log):
    """Section VI-C: the human and robot performances are shown in C3 and C4."""
    fig = screen.info_screen(log, k=1, condition="C3")
    txt = _texts(fig)
    assert "trust" in txt and "0.70" in txt and len(fig.axes) == 1
    assert "performance P_R" in txt and "performance P_H" in txt
    assert screen.quantities("C3") == screen.quantities("C4") == ("v", "S_H", "S_R", "T", "P_R", "P_H")


def test_lookup_by_time_and_lost_hand(log):
    fig = screen.info_screen(log, t=0.19)  # nearest tick is the last: bored, hand lost
    assert "bored" in _texts(fig)


def test_static_under_test(log, monkeypatch):
    monkeypatch.setenv("HRC_STATIC", "1")
    assert not screen.running_as_notebook()
    out = screen.live_screen(log, condition="C4")
    assert hasattr(out, "savefig")
    assert _texts(out) == _texts(screen.info_screen(log, k=len(log) - 1, condition="C4"))   # the last tick
    assert "bored" in _texts(out)


def test_live_widget_updates(log):
    scr = screen.LiveScreen("C4")
    scr.update(log.iloc[1])
    assert scr.bars["v"].value == pytest.approx(0.5)
    assert scr.face.value[:4] == b"\x89PNG"


def test_bad_inputs(log):
    with pytest.raises(ValueError, match="condition"):
        screen.info_screen(log, condition="no-such-condition")
    with pytest.raises(ValueError, match="'T'"):
        screen.info_screen(log.drop(columns=["T"]), condition="C3")
    with pytest.raises(ValueError, match="'P_H'"):
        screen.info_screen(log.drop(columns=["P_H"]), condition="C4")
    with pytest.raises(ValueError, match="parts_delivered"):
        screen.robot_parts(-1)
    with pytest.raises(ValueError, match="out of range"):
        screen.info_screen(log, k=10)


def test_robot_parts_by_hand():
    """N_p = 3 consoles, r = 2 robot parts each, I-drive first (the order hrc.trial.loop fetches them)."""
    assert screen.robot_parts(0) == ("I-drive, console 1", "switch row, console 1")
    assert screen.robot_parts(1) == ("switch row, console 1", "I-drive, console 2")
    assert screen.robot_parts(5) == ("switch row, console 3", "-")
    assert screen.robot_parts(6) == ("-", "-")
    assert screen.robot_parts(2, "done") == ("-", "-")


def test_robot_parts_follow_the_cell():
    from hrc.cell.sim import PARTS

    assert screen.ROBOT_PARTS == tuple(p for p in PARTS if p != "face_plate")


def test_parts_from_a_trial_log_match_its_pick_events():
    """The screen derives the parts of a run_trial log (no part columns) from parts_delivered; at
    every pick event the part it names as current is the one the robot picks."""
    from hrc import human
    from hrc.trial import loop as trial

    res = trial.run_trial(human.population(3, 0)[0], "C2", seed=0, max_time=25.0)
    log, ev = res.log, res.events
    assert "part_current" not in log.columns
    picks = ev[ev["kind"] == "pick"] if "kind" in ev.columns else None
    assert picks is not None and len(picks) >= 2
    for _, e in picks.iterrows():
        row = log.iloc[int(np.argmin(np.abs(log["t"].to_numpy() - e["t"])))]
        kind, i = e["detail"].rsplit("_", 1)
        cur, _ = screen._parts(row)
        assert cur == f"{screen.PART_NAMES[kind]}, console {int(i) + 1}"
    fig = screen.info_screen(log, k=len(log) // 3, condition="C2")
    assert "console" in _texts(fig)


def test_a_safety_stop_shows_zero_speed(log):
    """During a stop the robot stands still: the screen shows v = 0, not the MPC's last command."""
    stopped = log.assign(stop=[False, True, False])
    txt = _texts(screen.info_screen(stopped, k=1, condition="C3"))
    assert "(stopped)" in txt and "0.00" in txt and "0.50" not in txt
    scr = screen.LiveScreen("C4")
    scr.update(stopped.iloc[1])
    assert scr.bars["v"].value == 0.0 and "stopped" in scr.labels["v"].value
    assert "(stopped)" not in _texts(screen.info_screen(stopped, k=0, condition="C3"))


def test_progress_bars_are_drawn_against_the_whole_task():
    """S_H and S_R count products (0 to N_p = 3): a bar is full only at the end of the task, and the
    label says "of 3"; v and the trust quantities are drawn against 1."""
    from hrc.params import DEFAULT

    assert screen._bar("S_H", 1.0, DEFAULT) == (pytest.approx(1 / 3), "1.00 of 3")
    assert screen._bar("S_R", 3.0, DEFAULT) == (1.0, "3.00 of 3")
    assert screen._bar("v", 0.5, DEFAULT) == (0.5, "0.50")
    assert screen._bar("T", 1.2, DEFAULT)[0] == 1.0
