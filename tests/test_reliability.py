"""Reliability at the whole boundary (issue 19): resources bounded, output paths checked before any
work, every public argument checked whole (domain, type, bools and numpy scalars)."""
from __future__ import annotations

import logging
import os

import numpy as np
import pytest
from test_bad_input import CLIFailed, run_cli, tidy

from hrc import __main__ as cli
from hrc import _checks, human, nmpc, paths, power, response, stats, study, trial, trust
from hrc.params import DEFAULT

POIS = [[0.6, 0.3, 0.0], [0.55, 0.5, 0.05], [0.45, 0.7, 0.0]]
PERSON = human.population(1, seed=0)[0]


class _Stop(Exception):
    pass


# ----------------------------------------------------------------------------- resources
def test_workers_capped_at_the_cores(caplog):
    cap = max(2, os.cpu_count() or 1)
    with caplog.at_level(logging.WARNING, logger="hrc"):
        assert _checks.workers(10 ** 6) == cap
    assert "clamped" in caplog.text
    assert _checks.workers(2) == 2 and _checks.workers(np.int64(1)) == 1
    for bad in (0, True, 2.0, "4"):
        with pytest.raises(ValueError, match="workers"):
            _checks.workers(bad)


def test_run_study_never_forks_more_than_the_cap(monkeypatch):
    seen = {}

    class Pool:
        def __init__(self, max_workers, **kw):
            seen["max_workers"] = max_workers
            raise _Stop

    monkeypatch.setattr(study.cf, "ProcessPoolExecutor", Pool)
    with pytest.raises(_Stop):
        study.run_study(2, 0, workers=10 ** 6, progress=False)
    assert seen["max_workers"] == max(2, os.cpu_count() or 1)


def test_population_member_is_bit_identical_and_population_bounded():
    pop = human.population(25, 11)
    for i in (0, 7, 24):
        assert human.population_member(i, 25, 11) == pop[i]
    assert human.population_member(3, 10 ** 6, 0) == human.population(4, 0)[3]   # spawn order, not n
    with pytest.raises(ValueError, match="MAX_POPULATION"):
        human.population(10 ** 12, 0)
    with pytest.raises(ValueError, match="index"):
        human.population_member(5, 5, 0)


def test_cli_trial_draws_only_its_participant(monkeypatch, tmp_path):
    got = {}

    def no_population(*a, **k):
        raise AssertionError("hrc trial built the whole population")

    def fake_trial(participant, *a, **k):
        got["p"] = participant
        raise _Stop

    monkeypatch.setattr(human, "population", no_population)
    monkeypatch.setattr(trial, "run_trial", fake_trial)
    with pytest.raises(_Stop):
        cli.main(["trial", "--participant", "3", "--population", "500000", "--condition", "C1",
                  "--out", str(tmp_path / "t")])
    monkeypatch.undo()
    assert got["p"] == human.population(4, 0)[3]


def test_cli_population_bounded(tmp_path):
    with pytest.raises(CLIFailed, match="--population"):
        run_cli(["trial", "--participant", "0", "--population", str(10 ** 12), "--condition", "C1",
                 "--out", str(tmp_path / "t")])


def test_tiny_knot_spacing_refused_quickly():
    with pytest.raises(ValueError, match="knot_spacing.*MAX_KNOTS"):
        paths.CubicPath(POIS, knot_spacing=1e-9)
    for bad in (True, "0.002", 0.0):
        with pytest.raises(ValueError, match="knot_spacing"):
            paths.CubicPath(POIS, knot_spacing=bad)
    assert paths.CubicPath(POIS).length == paths.CubicPath(POIS, knot_spacing=0.002).length


# ----------------------------------------------------------------------------- output paths
def test_cli_empty_out_refused(tmp_path):
    for cmd in (["trial", "--participant", "0", "--condition", "C1"], ["study"], ["figures"]):
        with pytest.raises(CLIFailed, match="--out"):
            run_cli([*cmd, "--out", ""])


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc")
def test_cli_unwritable_out_refused_before_any_work(monkeypatch):
    def no_trial(*a, **k):
        raise AssertionError("the trial ran before --out was checked")

    monkeypatch.setattr(trial, "run_trial", no_trial)
    with pytest.raises(CLIFailed, match=r"--out /proc/hrc-no/out is invalid: cannot write in /proc"):
        run_cli(["trial", "--participant", "0", "--condition", "C1", "--out", "/proc/hrc-no/out"])


# ----------------------------------------------------------------------------- arguments checked whole
def test_gain_vector_checks_pause_like_pause_left():
    with pytest.raises(ValueError, match="pause = -1"):
        nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=-1.0)
    with pytest.raises(ValueError, match="N ="):
        nmpc.gain_vector(0.8, 0.2, DEFAULT, N=True)
    with pytest.raises(ValueError, match="params"):
        nmpc.gain_vector(0.8, 0.2, {"mpc": {}})
    np.testing.assert_array_equal(nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=np.float64(1.0)),
                                  nmpc.gain_vector(0.8, 0.2, DEFAULT, pause=1.0))


@pytest.mark.parametrize("abc", [(-0.5, 0.1, 0.1), (1.0, 0.0, 0.0), (0.5, -0.1, 0.1), (0.5, 0.1, True),
                                 (0.5, "0.1", 0.1)])
def test_trust_step_refuses_what_trust_state_refuses(abc):
    with pytest.raises(ValueError):
        trust.TrustState(DEFAULT, *abc)
    with pytest.raises(ValueError):
        trust.trust_step(0.5, 0.5, 0.5, *abc)
    with pytest.raises(ValueError):
        trust.simulate_reports(abc, 5, np.random.default_rng(0))


def test_trust_step_accepts_numpy_scalars():
    assert trust.trust_step(0.8, 0.5, 1.0, np.float32(0.5), np.float64(0.1), np.int64(0)) == pytest.approx(0.45)


def test_nan_T0_refused():
    with pytest.raises(ValueError, match="T0"):
        trust.TrustState(DEFAULT, T0=float("nan"))
    with pytest.raises(ValueError, match="T0"):
        trust.simulate_reports((0.7, 0.2, 0.1), 5, np.random.default_rng(0), T0=float("nan"))


def test_identify_refuses_reports_on_a_0_100_slider():
    d = trust.simulate_reports((0.7, 0.2, 0.1), 20, np.random.default_rng(1))
    with pytest.raises(ValueError, match="report_to_unit"):
        trust.identify(d.report, d.P_R, d.P_H)
    trust.identify(d.T_report, d.P_R, d.P_H)          # the same reports mapped: fine


@pytest.mark.parametrize("alpha", [2, 0, 1, -0.1, True, "0.05", float("nan")])
def test_alpha_checked_everywhere(alpha):
    df = tidy(4)
    Y = df.pivot(index="participant", columns="condition", values="v_avg").to_numpy()
    for call in (lambda: stats.rm_anova(df, "v_avg", alpha=alpha), lambda: stats.posthoc(df, "v_avg", alpha=alpha),
                 lambda: stats.decisions_numpy(Y, alpha), lambda: power.fast_decision(Y, alpha),
                 lambda: stats.anova_table(df, {"v": "v_avg"}, alpha=alpha)):
        with pytest.raises(ValueError, match="alpha"):
            call()


def test_numpy_float_alpha_accepted():
    df = tidy(4)
    a = stats.rm_anova(df, "v_avg", alpha=np.float32(0.05))
    assert a["significant"] == stats.rm_anova(df, "v_avg", alpha=0.05)["significant"]


# ----------------------------------------------------------------------------- types
def test_params_as_dict():
    with pytest.raises(ValueError, match="params"):
        trial.run_trial(PERSON, "C1", 0, params={"mpc": {}})
    with pytest.raises(ValueError, match="params"):
        human.population(2, 0, params={})
    with pytest.raises(ValueError, match="params"):
        trust.TrustState({})
    with pytest.raises(ValueError, match="params = .*Params.from_dict"):
        study.run_study(2, 0, params={}, progress=False)
    with pytest.raises(ValueError, match="params"):
        study.run_study(2, 0, params=[1], progress=False)


def test_incomplete_model_refused():
    model = response.load_model()
    broken = {**model, "instruments": {k: {"gamma": 1.0} for k in model["instruments"]}}
    with pytest.raises(ValueError, match="model is invalid.*lacks"):
        study.run_study(2, 0, model=broken, progress=False)
    df = study.load_default_study()
    with pytest.raises(ValueError, match="model is invalid"):
        response.rescore(df, broken)
    with pytest.raises(ValueError, match="model is invalid"):
        power.agreement_rates(df, broken, n_draws=1)


@pytest.mark.parametrize("coeffs", [(0.8, 0.1), (0.8, 0.1, 0.1, 0.0), "abc", (-0.5, 0.1, 0.1)])
def test_trust_coeffs_must_be_three_in_the_domain(coeffs):
    with pytest.raises(ValueError, match="trust_coeffs|a ="):
        trial.run_trial(PERSON, "C1", 0, trust_coeffs=coeffs)


@pytest.mark.parametrize("call", [
    lambda: trial.run_trial(PERSON, "C1", True),
    lambda: study.run_study(2, True, progress=False),
    lambda: human.population(2, True),
    lambda: human.population_member(0, 2, True),
    lambda: response.rescore(None, response.load_model(), seed=True),
])
def test_bool_seed_refused(call):
    with pytest.raises(ValueError, match="seed"):
        call()


def test_faults_take_numpy_scalars_and_sequences():
    f = trial.Faults(dropout=np.float32(0.1), T0=np.float64(0.4), qdot_scale=np.int64(1),
                     blackout=np.array([1.0, 2.0]))
    assert f.blackout == (1.0, 2.0)
    assert trial.Faults(blackout=[np.float64(1.0), 2]).blackout == (1.0, 2.0)
    for bad in ({"dropout": True}, {"dropout": "0.1"}, {"blackout": "ab"}, {"blackout": (1.0, True)}):
        with pytest.raises(ValueError, match="Faults"):
            trial.Faults(**bad)


def test_participant_takes_numpy_scalars_and_refuses_bools():
    import dataclasses as dc

    p = dc.replace(PERSON, peak_speed=np.float32(PERSON.peak_speed), learning_rate=np.float32(0.9),
                   a=np.float32(0.5))
    assert p.learning_rate == np.float32(0.9)
    for bad in ({"peak_speed": True}, {"learning_rate": True}, {"a": "0.5"}, {"learning_rate": "0.9"}):
        with pytest.raises(ValueError, match="Participant"):
            dc.replace(PERSON, **bad)


def test_population_recovery_refuses_bool_seed():
    with pytest.raises(ValueError, match="seed"):
        trust.population_recovery([PERSON], [5], seed=True)


@pytest.mark.parametrize("n_draws", [10 ** 9, True, 2.0])
def test_agreement_rates_draws_bounded(n_draws):
    with pytest.raises(ValueError, match="n_draws"):
        power.agreement_rates(study.load_default_study(), response.load_model(), n_draws=n_draws)
