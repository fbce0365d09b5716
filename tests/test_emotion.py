"""Emotion rules of Section IV-D on hand-picked cases (worked out from the paper's text)."""
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrc import emotion
from hrc.params import DEFAULT

L_S, L_E = 0.15, 0.5

# (I_S, I_E, expected): boundaries I_S = L_S (worried: the paper's rule is I_S <= L_S) and
# I_E = L_E (happy: bored needs I_E > L_E), lost tracking (None / NaN: worried, fail safe).
CASES = [
    (1.00, 0.00, "happy"),
    (0.16, 0.50, "happy"),      # I_E = L_E exactly: not bored
    (0.16, 0.5001, "bored"),
    (1.00, 0.90, "bored"),
    (0.15, 0.00, "worried"),    # I_S = L_S exactly: worried
    (0.15, 0.90, "worried"),    # unsafe beats bored
    (0.00, -0.3, "worried"),
    (0.1500001, 0.0, "happy"),
    (1.00, -0.80, "happy"),     # robot far behind the human: still happy (the paper has no face for it)
    (None, 0.0, "worried"),     # motion capture lost the hand
    (math.nan, 0.9, "worried"),
    (0.5, None, "happy"),       # progress unknown but safe: no evidence of lagging
]


@pytest.mark.parametrize("I_S, I_E, expected", CASES)
def test_expression_table(I_S, I_E, expected):
    assert emotion.expression(I_S, I_E, L_S, L_E) == expected


def test_default_L_E_is_the_papers():
    assert DEFAULT.emotion.L_E == 0.5
    assert emotion.expression(1.0, 0.55, L_S) == "bored"
    assert emotion.expression(1.0, 0.45, L_S) == "happy"


def test_safety_index_by_hand():
    # a 3-4-12 box: |(3, 4, 12)| = 13
    assert emotion.safety_index([0.0, 0.0, 0.0], [0.3, 0.4, 1.2]) == pytest.approx(1.3)
    assert emotion.safety_index([1, 2, 3], [1, 2, 3]) == 0.0
    assert math.isnan(emotion.safety_index([0, 0, 0], None))
    assert math.isnan(emotion.safety_index([0, 0, 0], [np.nan, 0, 0]))


def test_efficiency_index_by_hand():
    assert emotion.efficiency_index(0.75, 0.25) == pytest.approx(0.5)
    assert emotion.efficiency_index(0.1, 0.6) == pytest.approx(-0.5)


def test_lost_tracking_stops_robot():
    I_S = emotion.safety_index([0.5, 0.2, 0.0], None)
    assert emotion.robot_stops(I_S, L_S)
    assert emotion.expression(I_S, 0.0, L_S) == "worried"


def test_stop_rule_is_memoryless():
    st_ = emotion.EmotionState(L_S=L_S, L_E=L_E)
    x = np.zeros(3)
    seq = [[0.5, 0, 0], [0.1, 0, 0], [0.15, 0, 0], [0.16, 0, 0], None, [0.9, 0, 0]]
    stops = [st_.update(x, p, 0.3, 0.3)["stop"] for p in seq]
    assert stops == [False, True, True, False, True, False]
    assert st_.stops == 2


@pytest.mark.parametrize("bad", [dict(L_S=0.0), dict(L_S=-1.0), dict(L_S=math.nan), dict(L_E=math.inf)])
def test_bad_thresholds_raise(bad):
    kw = dict(L_S=L_S, L_E=L_E) | bad
    with pytest.raises(ValueError, match="L_"):
        emotion.expression(0.5, 0.0, **kw)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="I_S"):
        emotion.expression(-0.1, 0.0, L_S)
    with pytest.raises(ValueError, match="x"):
        emotion.safety_index([0, 0], [0, 0, 0])
    with pytest.raises(ValueError, match="S_R"):
        emotion.efficiency_index(math.nan, 0.0)


def test_expressions_vectorised_matches_table():
    I_S = [c[0] if c[0] is not None else math.nan for c in CASES]
    I_E = [c[1] if c[1] is not None else math.nan for c in CASES]
    assert list(emotion.expressions(I_S, I_E, L_S, L_E)) == [c[2] for c in CASES]


@given(st.floats(0, 3), st.floats(-1, 1))
def test_worried_iff_within_L_S(I_S, I_E):
    face = emotion.expression(I_S, I_E, L_S, L_E)
    assert (face == "worried") == (I_S <= L_S)
    if I_S > L_S:
        assert (face == "bored") == (I_E > L_E)
