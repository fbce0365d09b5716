"""One set of input checks (``hrc._checks``): numbers are real numbers, never bools or strings,
wherever the library takes one (``nmpc``, ``progress``, ``kinematics``, ``baxter``)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hrc import _checks, baxter, kinematics, paths, progress
from hrc.nmpc import problems as nmpc
from hrc.params import DEFAULT


@pytest.mark.parametrize("bad", ["0.8", True, False, np.bool_(True), None, [0.8], "nan"])
def test_progress_gain_refuses_what_is_not_a_number(bad):
    with pytest.raises(ValueError, match=r"length = .* is invalid: must be a real number"):
        nmpc.progress_gain(bad)


@pytest.mark.parametrize("arg, bad", [("s", "0.4"), ("s", True), ("length", "1.0"), ("length", True),
                                      ("s", None), ("length", np.bool_(False))])
def test_robot_progress_refuses_strings_and_bools(arg, bad):
    kw = dict(s=0.4, length=1.0, c_r=0, r=2)
    kw[arg] = bad
    with pytest.raises(ValueError, match=rf"{arg} = .* is invalid: must be a real number, not"):
        progress.robot_progress(**kw)


@pytest.mark.parametrize("arg, bad", [("c_r", True), ("c_r", "1"), ("c_r", 1.0), ("r", False), ("r", "2")])
def test_robot_progress_counts_are_integers(arg, bad):
    kw = dict(s=0.4, length=1.0, c_r=0, r=2)
    kw[arg] = bad
    with pytest.raises(ValueError, match=rf"{arg} = .* is invalid: must be an integer"):
        progress.robot_progress(**kw)


def test_good_numbers_still_pass_and_give_the_same_value():
    # eq. (12) by hand: s / (2 r l) + c_r / (2 r) = 0.4 / 4 + 1 / 4
    for s in (0.4, np.float64(0.4), np.array(0.4)):
        assert progress.robot_progress(s, 1.0, 1, 2) == pytest.approx(0.35, abs=1e-15)
    assert progress.robot_progress(0, 1, np.int64(1), np.int32(2)) == 0.25
    # eq. (13) gain: Ts v_phys / (2 r l)
    c = DEFAULT.control
    assert nmpc.progress_gain(np.float64(0.8)) == c.Ts_mpc * c.v_phys / (2 * DEFAULT.task.r * 0.8)
    assert nmpc.progress_gain(1) == c.Ts_mpc * c.v_phys / (2 * DEFAULT.task.r)


def test_messages_name_the_argument_and_the_rule():
    with pytest.raises(ValueError, match=r"^length = 0\.0 is invalid: must be a finite number > 0 \(m\)$"):
        nmpc.progress_gain(0.0)
    with pytest.raises(ValueError, match=r"^x = '3' is invalid: must be a real number, not a str; must be >= 1$"):
        _checks.number("3", "x", "must be >= 1", lambda v: v >= 1)
    with pytest.raises(ValueError, match=r"^x = True is invalid: must be a real number, not a bool$"):
        _checks.number(True, "x")
    with pytest.raises(ValueError, match=r"^x = nan is invalid: must be finite$"):
        _checks.number(math.nan, "x")
    with pytest.raises(ValueError, match=r"remaining = -0\.1 is invalid: must be a finite number >= 0"):
        nmpc.gain_vector(0.8, -0.1)


def test_baxter_checks_are_the_shared_ones():
    with pytest.raises(ValueError, match=r"max_time = '3' is invalid: must be a real number, not a str; must be > 0"):
        baxter.check_number("3", "max_time", "must be > 0", lambda x: x > 0)
    assert baxter.check_number(np.float64(2.5), "x") == 2.5
    with pytest.raises(ValueError, match=r"p = .* is invalid: must be a 3-D point, not text"):
        baxter.check_vector(["1", "2", "3"], 3, "p", "a 3-D point")
    with pytest.raises(ValueError, match=r"p = .* is invalid: must be a 3-D point, not bools"):
        baxter.check_vector([True, False, True], 3, "p", "a 3-D point")
    with pytest.raises(ValueError, match=r"p has shape \(2,\): expected a 3-D point"):
        baxter.check_vector([1.0, 2.0], 3, "p", "a 3-D point")
    v = np.array([1.0, 2.0, 3.0])
    assert baxter.check_vector(v, 3, "p", "a 3-D point") is v          # no copy of a good float vector
    np.testing.assert_array_equal(baxter.check_vector([1, 2, 3], 3, "p", "a 3-D point"), v)


def test_vector_options():
    np.testing.assert_array_equal(_checks.vector(0.5, 4, "g", broadcast=True), np.full(4, 0.5))
    with pytest.raises(ValueError, match=r"g = .* must be >= 0 in every entry"):
        _checks.vector([0.1, -0.1], 2, "g", nonneg=True)
    with pytest.raises(ValueError, match="must be finite"):
        _checks.vector([0.1, math.inf], 2, "g")
    with pytest.raises(ValueError, match=r"g = .* is invalid"):
        _checks.vector([0.1, None], 2, "g")


def test_integer_and_choice():
    assert _checks.integer(np.int64(3), "n", 1) == 3
    for bad in (True, 2.0, "2", 0):
        with pytest.raises(ValueError, match=r"n = .* is invalid: must be an integer >= 1"):
            _checks.integer(bad, "n", 1)
    assert _checks.choice("numpy", "backend", ("numpy", "placo")) == "numpy"
    with pytest.raises(ValueError, match=r"backend = 'gpu' is invalid: must be one of numpy, placo"):
        _checks.choice("gpu", "backend", ("numpy", "placo"))


def test_kinematics_and_mpc_inputs_refuse_bools():
    path = paths.library(DEFAULT)["fwd_efficient"]
    with pytest.raises(ValueError, match=r"v = True is invalid"):
        kinematics.lookahead_s(path, 0.0, True, 0.3, 0.01)
    with pytest.raises(ValueError, match=r"Ts = '0.01' is invalid"):
        kinematics.lookahead_s(path, 0.0, 0.5, 0.3, "0.01")
    N = DEFAULT.mpc.N
    with pytest.raises(ValueError, match=r"S_R0 = '0.1' is invalid"):
        nmpc.PHRIMPC(DEFAULT).solve("0.1", np.zeros(N), np.zeros(N))
    with pytest.raises(ValueError, match=r"g has shape \(3,\): expected N = 15 values"):
        nmpc.PHRIMPC(DEFAULT).solve(0.1, np.zeros(N), np.zeros(3))


def test_fast_paths_give_what_the_full_checks_give():
    """The hot-path shortcuts (a finite float / int / float64 vector that passes) return exactly what
    the full checks return, and every value they must refuse still goes to the full check."""
    v = np.array([0.1, -2.0, 3.5])
    assert _checks.vector(v, 3, "v") is v                              # np.asarray(v, float) is v too
    big = np.array([1e308, 1e308])                                     # finite, but their sum overflows
    assert _checks.vector(big, 2, "big") is big
    for bad in (np.array([0.0, np.nan, 1.0]), np.array([np.inf, -np.inf, 0.0])):
        with pytest.raises(ValueError, match="finite"):
            _checks.vector(bad, 3, "bad")
    with pytest.raises(ValueError, match="shape"):
        _checks.vector(v, 2, "v")
    with pytest.raises(ValueError, match=">= 0"):
        _checks.vector(v, 3, "v", nonneg=True)
    assert _checks.number(0.25, "x") == 0.25 and _checks.integer(3, "n", minimum=1) == 3
    with pytest.raises(ValueError, match="x = nan"):
        _checks.number(float("nan"), "x")
    with pytest.raises(ValueError, match="n = 0"):
        _checks.integer(0, "n", minimum=1)
    with pytest.raises(ValueError, match="x = 2.0"):
        _checks.number(2.0, "x", "must be < 1", lambda y: y < 1)            # a float that fails its rule
