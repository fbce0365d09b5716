"""The checkers of the "write it yourself" exercises (``hrc.book.exercises``).

Each checker is fed (1) a correct answer written here independently of the library, which it must
accept; (2) a typical wrong answer (a flipped sign, a missing transpose, a wrong denominator, an
off-by-one, a forgotten case), which it must reject with a :class:`WrongAnswer` naming the case
that failed; (3) the unfilled stub, for which it prints "not done yet" and raises nothing. The
instructor notebooks run the same checkers on their reference solutions (nbmake).
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pinocchio as pin
import pytest
from scipy.interpolate import CubicSpline

from hrc import kinematics as kin
from hrc.book import exercises
from hrc.book.exercises import WrongAnswer
from hrc.trust import v_ref


# --------------------------------------------------------------------------- correct answers
def arc_ok(pois, s):
    pois = np.asarray(pois, float)
    u_poi = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pois, axis=0), axis=1))]
    spline = CubicSpline(u_poi, pois, bc_type="natural")
    u = np.linspace(0.0, u_poi[-1], 20001)
    speed = np.linalg.norm(spline(u, 1), axis=1)
    s_of_u = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))]
    return spline(np.interp(np.clip(s, 0.0, s_of_u[-1]), s_of_u, u))


def dls_ok(J, lam):                       # the (J^T J + lam^2 I)^-1 J^T form: equal, not the library's
    J = np.asarray(J, float)
    return np.linalg.solve(J.T @ J + lam ** 2 * np.eye(J.shape[1]), J.T)


def clik_ok(q, path, s, v, R_d, params, sign=1.0):
    c = params.control
    T = kin.fk(q)
    p_a, R_a = T[:3, 3], T[:3, :3]
    t = np.r_[path.tangent(s), 0, 0, 0]
    tau_p = path.position(min(s + v * c.v_phys * c.Ts_clik, path.length)) - p_a
    n = np.linalg.norm(tau_p)
    tau = np.r_[tau_p / n, 0, 0, 0] if n >= 1e-9 else t
    err = sign * np.r_[path.position(s) - p_a, pin.log3(R_d @ R_a.T)]
    return dls_ok(kin.jacobian(q), c.damping) @ (v * c.v_phys * (c.rho1 * t + c.rho2 * tau) + c.K * err)


def rollout_ok(S_R0, v, g):
    out, S = [], S_R0
    for gk, vk in zip(g, v):
        S = S + gk * vk
        out.append(S)
    return out                            # a list is fine


def qp_ok(S_R0, S_H, g, params, factor=2.0, transpose=False, scale=True):
    m = params.mpc
    N = len(g)
    M = np.tril(np.ones((N, N))) * np.asarray(g)[None, :]
    qS = m.Q / m.S_scale ** 2 if scale else m.Q
    MM = M @ M.T if transpose else M.T @ M
    return (factor * (qS * MM + m.R * np.eye(N)),
            factor * (qS * M.T @ (S_R0 - np.asarray(S_H)) - m.R * m.v_bar_R * np.ones(N)))


def rls_ok(theta, F, Phi, v_next, sign=1.0):
    K = F @ Phi @ np.linalg.inv(np.eye(3) + Phi.T @ F @ Phi)
    return {"theta": theta + sign * K @ (v_next - Phi.T @ theta), "F": (np.eye(len(theta)) - K @ Phi.T) @ F}


def tick_ok(T, P_R, P_H, S_R, S_H, v, vh, hold, a, b, c, params, heaviside=True):
    w = params.trust
    T_next = a * T + b * P_R + c * P_H
    if not hold:
        P_R = w.P_R_bar - w.w3 * abs(S_R - S_H) - w.w4 * abs(v / params.mpc.v_bar_R - v_ref(S_R))
    lag = max(S_R - S_H, 0.0) if heaviside else abs(S_R - S_H)
    P_H = w.P_H_bar - w.w1 * lag - w.w2 * abs(vh / w.v_H_bar - v_ref(S_H))
    return T_next, P_R, P_H


def roll23_ok(v, S_R0, S_H0, S_H, vh, T0, P_R0, P_H0, a, b, c, g, params, hold=True, lag_T=1):
    N = len(v)
    S_R = S_R0 + np.r_[0.0, np.cumsum(np.asarray(g) * v)]
    S_Hk = np.r_[S_H0, S_H]
    P_R, P_H, T = np.r_[P_R0, np.zeros(N)], np.r_[P_H0, np.zeros(N)], np.r_[T0, np.zeros(N)]
    for k in range(N):
        _, P_R[k + 1], P_H[k + 1] = tick_ok(0, P_R[k], P_H[k], S_R[k], S_Hk[k], v[k], vh[k],
                                            hold and g[k] == 0, 0, 0, 0, params)
        j = k + 1 - lag_T                  # lag_T = 0: the new performances, a typical off-by-one
        T[k + 1] = a * T[k] + b * P_R[j] + c * P_H[j]
    return S_R, P_R, P_H, T


def face_ok(I_S, I_E, L_S, L_E):
    if math.isnan(I_S) or I_S <= L_S:
        return "worried"
    return "bored" if I_E > L_E else "happy"


def anova_ok(Y, df2=None, centre=True):
    n, k = Y.shape
    g = Y.mean()
    ss_cond = n * ((Y.mean(0) - g) ** 2).sum()
    ss_subj = k * ((Y.mean(1) - g) ** 2).sum()
    ss_err = ((Y - g) ** 2).sum() - ss_cond - ss_subj
    F = (ss_cond / (k - 1)) / (ss_err / (df2(n, k) if df2 else (n - 1) * (k - 1)))
    S = np.cov(Y, rowvar=False)
    if centre:
        C = np.eye(k) - 1.0 / k
        S = C @ S @ C
    return F, float(np.trace(S) ** 2 / ((k - 1) * np.trace(S @ S)))


def counts_ok(orders, fill=True, transpose=False, reverse=False):
    conds = ("C1", "C2", "C3", "C4")
    a = np.zeros((4, 4)) if fill else np.full((4, 4), np.nan)
    for order in orders.values():
        for j, c in enumerate(order[::-1] if reverse else order):
            a[conds.index(c), j] = np.nan_to_num(a[conds.index(c), j]) + 1
    df = pd.DataFrame(a, index=list(conds), columns=[f"pos {j + 1}" for j in range(4)])
    return df.T if transpose else df


def roundtrip_ok(measures, folder, returns="table"):
    from hrc.play import classroom

    row = classroom.make_row(measures, player="ada", condition="C1", order=3, sequence="C2-C4-C1-C3", trial_seed=7,
                             ratings={"effort": 2, "rushed": 5, "trust": 6, "ease": 3})
    if returns == "dict":
        return row
    if returns == "unwritten":
        return pd.DataFrame([row])
    return classroom.read_rows(classroom.write_row(folder, row))


# --------------------------------------------------------------------------- wrong answers
def _one_trial():                          # the first case's measures, as if a notebook's `short.measures`
    from hrc.book.exercises import ch12

    return ch12._trial_measures()[0][1]


def _chord_as_s(pois, s):                 # the spline evaluated at u = s: no reparametrisation
    pois = np.asarray(pois, float)
    u = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pois, axis=0), axis=1))]
    return CubicSpline(u, pois, bc_type="natural")(np.clip(s, 0, u[-1]))


def _no_clamp(pois, s):                   # right inside [0, l], extrapolated outside
    pois = np.asarray(pois, float)
    u_poi = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(pois, axis=0), axis=1))]
    spline = CubicSpline(u_poi, pois, bc_type="natural")
    u = np.linspace(0.0, u_poi[-1], 20001)
    speed = np.linalg.norm(spline(u, 1), axis=1)
    s_of_u = np.r_[0.0, np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(u))]
    inside = spline(np.interp(s, s_of_u, u))
    return np.where(((s < 0) | (s > s_of_u[-1]))[:, None], spline(s), inside)


CASES = {
    # checker: (correct answer, [(wrong answer, case that must fail, a phrase of the diagnosis or hint)])
    "arc_length": (arc_ok, [(_chord_as_s, "the chapter's three POIs", "without the reparametrisation"),
                            (_no_clamp, "s outside [0, l] is clamped", "clamp s")]),
    "damped_pinv": (dls_ok, [
        (lambda J, lam: np.linalg.inv(J @ J.T + lam ** 2 * np.eye(len(J))) @ J,        # missing transpose
         "Baxter's J at the neutral pose, lambda = 0.05", "transpose"),
        (lambda J, lam: J.T @ np.linalg.inv(J @ J.T + lam * np.eye(len(J))),           # lambda, not lambda^2
         "Baxter's J at the neutral pose, lambda = 0.05", "lambda is not squared"),
        (lambda J, lam: np.linalg.pinv(J), "Baxter's J at the neutral pose, lambda = 0.05", "damping is left out")]),
    "clik_tick": (clik_ok, [
        (lambda *a: clik_ok(*a, sign=-1.0), "near the path, v = 0.8", "wrong sign")]),
    "rollout": (rollout_ok, [
        (lambda S0, v, g: S0 + np.asarray(g) * v, "constant gain, full speed", "accumulate"),          # no sum
        (lambda S0, v, g: np.r_[S0, S0 + np.cumsum(np.asarray(g) * v)], "constant gain, full speed",  # S_R(0..N)
         "leave out the starting value")]),
    "qp": (qp_ok, [
        (lambda *a: qp_ok(*a, factor=1.0), "the chapter's N = 3 case", "factor 2 missing"),
        (lambda *a: qp_ok(*a, transpose=True), "the chapter's N = 3 case", "M M^T in place of M^T M"),
        (lambda *a: qp_ok(*a, scale=False), "the chapter's N = 3 case", "not by Q / S_scale^2")]),
    "rls_update": (rls_ok, [
        (lambda *a: rls_ok(*a, sign=-1.0), "first update, F(0) = 1e3 I (the chapter's check)", "sign is flipped")]),
    "trust_tick": (tick_ok, [
        (lambda *a: tick_ok(*a, heaviside=False), "worker leads: no lag term for the human", "H(S_R - S_H)"),
        (lambda T, P_R, P_H, S_R, S_H, v, vh, hold, a, b, c, p: tick_ok(T, P_R, P_H, S_R, S_H, v, vh, False, a, b, c, p),
         "picking: P_R held", "hold_P_R")]),
    "trust_rollout": (roll23_ok, [
        (lambda *a: roll23_ok(*a, hold=False), "a pick in the horizon (g = 0: P_R held)", "P_R(k+1) = P_R(k)"),
        (lambda *a: roll23_ok(*a, lag_T=0), "the chapter's state, full speed", "T(k) = a T(k-1)")]),
    "face": (face_ok, [
        (lambda I_S, I_E, L_S, L_E: "worried" if I_S <= L_S else ("bored" if I_E > L_E else "happy"),
         "hand lost (I_S = NaN)", "NaN"),
        (lambda I_S, I_E, L_S, L_E: face_ok(I_S + 1e-12 if I_S == L_S else I_S, I_E, L_S, L_E),   # I_S < L_S
         "I_S = L_S exactly", "I_S <= L_S")]),
    "rm_anova": (anova_ok, [
        (lambda Y: anova_ok(Y, df2=lambda n, k: n * (k - 1)), "20 participants x 4 conditions",  # wrong denominator
         "(n - 1)(k - 1)"),
        (lambda Y: anova_ok(Y, centre=False), "20 participants x 4 conditions", "double-centred")]),
    "position_counts": (counts_ok, [
        (lambda o: counts_ok(o, fill=False), "a class of two (some conditions never in some positions)", "fillna(0)"),
        (lambda o: counts_ok(o, transpose=True), "a class of eight (the chapter's class: balanced)", "transpose"),
        (lambda o: counts_ok(o, reverse=True), "a class of six (rows 1 and 2 of the square twice, rows 3 and 4 once)",
         "C1 in position 1: expected 2, got 1")]),
    "row_roundtrip": (roundtrip_ok, [
        (lambda m, f: roundtrip_ok(m, f, returns="dict"),
         "participant 0's C1 trial of the synthetic study (finished)", "the row of make_row"),
        (lambda m, f: roundtrip_ok(m, f, returns="unwritten"),
         "participant 0's C1 trial of the synthetic study (finished)", "nothing was written"),
        (lambda m, f: roundtrip_ok(_one_trial(), f),          # a trial of the notebook, not the argument
         "participant 1's C1 trial of the synthetic study (finished)", "own `measures` argument")]),
}


def _checker(name):
    return getattr(exercises, f"check_{name}")


@pytest.mark.parametrize("name", CASES)
def test_a_correct_answer_passes(name, capsys):
    res = _checker(name)(CASES[name][0])
    assert res and res.status == "passed" and res.n_cases >= 5
    assert "Well done" in capsys.readouterr().out


@pytest.mark.parametrize("name,k", [(n, k) for n, (_, wrong) in CASES.items() for k in range(len(wrong))])
def test_a_typical_wrong_answer_is_rejected_naming_the_case(name, k):
    wrong, case, phrase = CASES[name][1][k]
    with pytest.raises(WrongAnswer) as info:
        _checker(name)(wrong)
    msg = str(info.value)
    assert info.value.case == case and f"case: {case}" in msg
    assert phrase in msg, msg
    assert "does not agree with" in msg.splitlines()[0]
    assert info.value._render_traceback_() == msg.splitlines()     # IPython shows the message alone
    assert "Traceback" not in msg


@pytest.mark.parametrize("name", CASES)
def test_an_unfilled_stub_reports_not_done_and_does_not_raise(name, capsys):
    def stub(*args):
        raise NotImplementedError("your code here")

    def empty(*args):
        pass

    for fn in (stub, empty, None):
        res = _checker(name)(fn)
        assert not res and res.status == "not done"
        assert "not done yet" in capsys.readouterr().out


def test_an_error_in_the_students_code_names_it_without_paths():
    def broken(S_R0, v, g):
        x = np.zeros(2)
        return x[5]

    with pytest.raises(WrongAnswer, match=r"raised IndexError") as info:
        exercises.check_rollout(broken)
    msg = str(info.value)
    assert "in `broken`, line" in msg and "return x[5]" in msg
    assert not any(p in msg for p in ("/tmp/", "/work/", "/root/", "site-packages"))


def test_a_half_done_function_fails_on_the_case_it_skips():
    def half(S_R0, v, g):
        if len(v) < 5:
            raise NotImplementedError
        return rollout_ok(S_R0, v, g)

    with pytest.raises(WrongAnswer) as info:
        exercises.check_rollout(half)
    assert info.value.case == "one step, N = 1" and "NotImplementedError" in str(info.value)


def test_wrong_shapes_and_types_are_explained():
    with pytest.raises(WrongAnswer, match=r"expected 2 results \(P, q\)"):
        exercises.check_qp(lambda *a: qp_ok(*a)[0])
    with pytest.raises(WrongAnswer, match=r"expected 'happy', got 'calm'"):
        exercises.check_face(lambda *a: "calm")
    with pytest.raises(WrongAnswer, match=r"contains nan"):
        exercises.check_rollout(lambda S0, v, g: np.full(len(v), np.nan))


def test_the_check_must_be_given_a_function():
    with pytest.raises(TypeError, match="pass the function itself"):
        exercises.check_face("worried")


def test_checks_are_deterministic(capsys):
    """The cases are seeded: the same wrong answer fails the same way every time."""
    msgs = []
    for _ in range(2):
        with pytest.raises(WrongAnswer) as info:
            exercises.check_trust_tick(lambda *a: tick_ok(*a[:-1], a[-1], heaviside=False))
        msgs.append(str(info.value))
    assert msgs[0] == msgs[1]


def test_every_checker_is_tested_here():
    names = {n[len("check_"):] for n in exercises.__all__ if n.startswith("check_")}
    assert names == set(CASES)


def test_a_done_function_calling_an_unfinished_stub_names_the_stub(capsys):
    """clik_tick written right on top of a damped_pinv still a stub: the check says that damped_pinv
    is the one to finish (the read of 2026-12-22 found it blaming clik_tick)."""
    from hrc import kinematics as kin

    def damped_pinv(J, lam):
        raise NotImplementedError("your code here")

    def clik_tick(q, path, s, v, R_d, params):
        J = kin.jacobian(q)
        return damped_pinv(J, params.control.damping) @ np.zeros(6)

    res = exercises.check_clik_tick(clik_tick)
    out = capsys.readouterr().out
    assert res.status == "not done"
    assert "`clik_tick` calls `damped_pinv`, which still raises NotImplementedError" in out
    assert "Finish `damped_pinv` first" in out and "Fill in `clik_tick`" not in out


def test_each_chapter_module_holds_the_checkers_its_chapter_calls():
    """The checker modules follow the chapters: the ``exercises.check_x(...)`` calls in the code
    cells of chapters/NN_*.ipynb (read off the notebooks) are exactly the checkers defined in
    ``hrc.book.exercises.chNN``, and the package's ``check_x`` is that function."""
    calls = {}
    for path in sorted((Path(__file__).resolve().parents[1] / "chapters").glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        found = {m for c in nb.cells if c.cell_type == "code"
                 for m in re.findall(r"\bexercises\.(?:ch\d\d\.)?(check_\w+)\(", c.source)}
        if found:
            calls[path.name[:2]] = found
    assert calls and set(calls) == set(exercises.CHAPTERS)
    for nn, mod in exercises.CHAPTERS.items():
        assert mod.__name__ == f"hrc.book.exercises.ch{nn}"
        defined = {n for n, f in vars(mod).items() if n.startswith("check_") and getattr(f, "__module__", None) == mod.__name__}
        assert defined == set(mod.__all__) == calls[nn], nn
        assert all(getattr(exercises, n) is getattr(mod, n) for n in defined)
    shared = {n for mod in exercises.CHAPTERS.values() for n in vars(mod) if n.startswith("check_")}
    assert shared == {n for n in exercises.__all__ if n.startswith("check_")}


def test_an_error_raised_inside_the_library_points_at_the_students_line():
    """The student's function passes a bad argument to the library, which raises: the message names
    the student's line (the call), not the library's (hrc/kinematics.py is the package's, wherever
    the checkers live)."""
    def calls_the_library(J, lam):
        return kin.damped_pinv(J, -lam)

    with pytest.raises(WrongAnswer, match="raised ValueError") as info:
        exercises.check_damped_pinv(calls_the_library)
    msg = str(info.value)
    assert "in `calls_the_library`, line" in msg and "kin.damped_pinv(J, -lam)" in msg, msg
    assert "in `damped_pinv`" not in msg


def test_a_difference_below_the_printed_precision_is_given_its_size():
    """Two arrays that print alike (a 1e-9 slip at 6 digits) do not leave the student comparing
    identical-looking numbers: the message says by how much they differ and what the tolerance is."""
    with pytest.raises(WrongAnswer) as info:
        exercises.check_rollout(lambda S0, v, g: np.asarray(rollout_ok(S0, v, g)) * (1 + 1e-9))
    msg = str(info.value)
    lines = [ln.split(":", 1)[1].strip() for ln in msg.splitlines() if ln.strip().startswith(("expected", "got"))]
    assert len(lines) == 2 and lines[0] == lines[1], msg           # they do print alike
    assert "below the printed precision" in msg and re.search(r"differ by up to [1-9]\.?\d*e-10", msg), msg   # ~ 0.4 x 1e-9


def test_the_position_counts_accept_an_unbalanced_class_and_show_the_table(capsys):
    """Exercise 12.1: a class of six is unbalanced, and right counts of it pass; a wrong count names
    the condition and the position and prints both tables."""
    from hrc.book.exercises import ch12

    res = exercises.check_position_counts(counts_ok)
    assert res and "5 cases" in capsys.readouterr().out
    with pytest.raises(WrongAnswer) as info:
        exercises.check_position_counts(lambda o: counts_ok(o) + 1)
    msg = str(info.value)
    assert "C1 in position 1: expected 2, got 3" in msg and "add up to the 8 students" in msg
    assert msg.count("pos 1 pos 2 pos 3 pos 4") == 2
    assert ch12._counts({"a": ("C2", "C1", "C4", "C3")})[1, 0] == 1     # C2 first: row C2, position 1


def test_the_row_roundtrip_names_the_first_measure_that_differs():
    """Exercise 12.4: a row whose measure differs from the trial's (here the assembly time, rounded)
    is named by its column; an order off its sequence is the library's refusal, quoted."""
    from hrc.play import classroom

    def rounded(measures, folder):
        return roundtrip_ok({**measures, "assembly_time_s": round(measures["assembly_time_s"])}, folder)

    with pytest.raises(WrongAnswer) as info:
        exercises.check_row_roundtrip(rounded)
    assert "column assembly_time_s: the trial's measures say" in str(info.value)

    def wrong_order(measures, folder):
        return classroom.read_rows(classroom.write_row(folder, classroom.make_row(
            measures, player="ada", condition="C1", order=1, sequence="C2-C4-C1-C3", trial_seed=7,
            ratings={"effort": 2, "rushed": 5, "trust": 6, "ease": 3})))

    with pytest.raises(WrongAnswer, match=r"raised ValueError: order = 1 is invalid: position 1 of sequence"):
        exercises.check_row_roundtrip(wrong_order)
