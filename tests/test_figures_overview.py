"""Fig. 8 of the overview (hrc.figures.overview): the MPC gets what eqs. (15) and (23) need, and the
drawing is legible: no arrow runs through a block it does not connect or through a label."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pytest
from matplotlib.transforms import Bbox

from hrc.figures import overview


@pytest.fixture(scope="module")
def fig8():
    ax = overview.control_framework()
    ax.figure.canvas.draw()
    yield ax
    plt.close(ax.figure)


def _into(name):
    return {(s, lab) for s, d, lab, *_ in overview.EDGES if d == name}


def test_mpc_receives_what_eqs_15_and_23_need():
    inputs = {s for s, _ in _into("mpc")}
    labels = " ".join(lab for _, lab in _into("mpc"))
    assert {"rp", "hp", "trust", "clik"} <= inputs          # S_R, S_H forecast, T/P_R/P_H, gains g
    for sym in ("S_R", "hat S_H", "T", "P_R", "P_H", "g"):
        assert sym in labels


def test_trust_gets_what_eqs_20_to_22_need():
    """S_R, S_H, the robot's v and the hand's velocity along the line v_h (eq. (21); trial.py passes it)."""
    labels = " ".join(lab for _, lab in _into("trust"))
    for sym in ("S_R", "S_H", "$v$", "v_h"):
        assert sym in labels, sym


def test_emotion_gets_both_sides_and_stops_the_controller():
    labels = " ".join(lab for _, lab in _into("face"))
    assert "hat p_h" in labels and "S_H" in labels and "x" in labels and "S_R" in labels
    assert any(s == "face" and d == "clik" for s, d, *_ in overview.EDGES)


def _shrunk(bb, px=1.0):
    return Bbox.from_extents(bb.x0 + px, bb.y0 + px, bb.x1 - px, bb.y1 - px)


def test_no_arrow_crosses_a_label_or_a_foreign_block(fig8):
    ax = fig8
    r = ax.figure.canvas.get_renderer()
    to_px = ax.transData
    labels = [(s, d, _shrunk(t.get_window_extent(r))) for s, d, _, t in ax.hrc_edges]
    boxes = {n: Bbox.from_extents(*to_px.transform([(x0, y0), (x1, y1)]).ravel())
             for n, (x0, y0, x1, y1) in ax.hrc_blocks.items()}
    for s, d, path, _ in ax.hrc_edges:
        px = path.transformed(to_px)
        for s2, d2, bb in labels:
            assert not px.intersects_bbox(bb, filled=False), f"arrow {s}->{d} crosses the label of {s2}->{d2}"
        for name, bb in boxes.items():
            if name not in (s, d):
                assert not px.intersects_bbox(_shrunk(bb, -2), filled=False), f"arrow {s}->{d} runs through {name}"
    for i, (s, d, bb) in enumerate(labels):
        for name, box in boxes.items():
            assert not bb.overlaps(box), f"label of {s}->{d} overlaps block {name}"
        for s2, d2, bb2 in labels[i + 1:]:
            assert not bb.overlaps(bb2), f"labels of {s}->{d} and {s2}->{d2} overlap"
