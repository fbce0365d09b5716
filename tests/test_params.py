"""Every validation rule of hrc.params refuses a bad value with a message naming field and rule."""
import dataclasses
import math

import pytest

from hrc import params as P

BAD = [
    (P.ControlParams, {"rho1": 0.7}, "rho1 + rho2"),
    (P.ControlParams, {"rho1": -0.5, "rho2": 1.5}, "rho1"),
    (P.ControlParams, {"K": 0.0}, "K"),
    (P.ControlParams, {"damping": -0.1}, "damping"),
    (P.ControlParams, {"Ts_clik": 0.003}, "Ts_clik"),
    (P.ControlParams, {"Ts_mpc": 0.015}, "Ts_mpc"),
    (P.ControlParams, {"v_phys": math.nan}, "v_phys"),
    (P.MPCParams, {"N": 0}, "N"),
    (P.MPCParams, {"N": 2.5}, "N"),
    (P.MPCParams, {"Q": -1.0}, "Q"),
    (P.MPCParams, {"Q": 0.0, "R": 0.0}, "Q + R"),
    (P.MPCParams, {"T_min": 1.0}, "T_min"),
    (P.MPCParams, {"T_min": 0.9, "T_bar": 0.8}, "T_min"),
    (P.MPCParams, {"solver": "GUROBI"}, "solver"),
    (P.MPCParams, {"scp_iters": 0}, "scp_iters"),
    (P.TrustParams, {"w1": 0.3}, "w1 + w2"),
    (P.TrustParams, {"w3": 0.9}, "w3 + w4"),
    (P.TrustParams, {"w1": -0.2, "w2": 1.2}, "w1"),
    (P.TrustParams, {"a": -0.1}, "a"),
    (P.TrustParams, {"a": 1.0}, "a"),
    (P.TrustParams, {"v_H_bar": 0.0}, "v_H_bar"),
    (P.TrustParams, {"T0": 1.5}, "T0"),
    (P.RLSParams, {"i": 0}, "i"),
    (P.RLSParams, {"j": 0}, "j"),
    (P.RLSParams, {"forgetting": 1.2}, "forgetting"),
    (P.EmotionParams, {"L_S": -0.1}, "L_S"),
    (P.EmotionParams, {"L_E": 0.0}, "L_E"),
    (P.MocapParams, {"dropout": 1.0}, "dropout"),
    (P.TaskParams, {"N_p": 0}, "N_p"),
    (P.TaskParams, {"r": 1.5}, "r"),
    (P.PathSelectionParams, {"T_safe": 1.2}, "T_safe"),
]


@pytest.mark.parametrize("kind, change, field", BAD, ids=[f"{k.__name__}-{f}" for k, _, f in BAD])
def test_bad_value_raises_naming_the_field(kind, change, field):
    with pytest.raises(ValueError) as err:
        kind(**change)
    msg = str(err.value)
    assert field in msg and "invalid" in msg


def test_defaults_follow_the_paper():
    d = P.DEFAULT
    # Values the paper states (Sections III-B, IV-A, IV-D, V-D).
    assert (d.control.rho1, d.control.rho2, d.control.K) == (0.5, 0.5, 0.01)
    assert d.mpc.Q == d.mpc.R and d.mpc.v_bar_R == 1.0
    assert d.emotion.L_E == 0.5
    assert (d.task.N_p, d.task.h, d.task.r) == (3, 1, 2)
    assert d.trust.P_H_bar == d.trust.P_R_bar == 1.0


def test_every_field_states_its_source():
    rows = list(P.DEFAULT.rows())
    assert len(rows) > 40
    for row in rows:
        assert row["source"].startswith(("paper", "chosen:")), row


def test_params_group_type_checked():
    with pytest.raises(ValueError, match="Params.mpc"):
        P.Params(mpc=P.TrustParams())


def test_by_symbol_uses_paper_symbols():
    d = P.DEFAULT.by_symbol()
    for key in ("Ts", "N", "Q", "R", "L_S", "L_E", "rho_1", "K", "T_min"):
        assert key in d
    assert d["Ts"] == P.DEFAULT.control.Ts_mpc


def test_replace_keeps_validation():
    with pytest.raises(ValueError, match="Ts_mpc"):
        dataclasses.replace(P.DEFAULT.control, Ts_mpc=0.0)
