"""Synthetic workers of the hybrid cell (Sections IV-A, IV-B, V-C, V-D and VI-C of the paper).

A :class:`Participant` is a frozen bundle of traits drawn from the population of
``params.human``; :class:`Human` turns one participant into a hand that does the task of
Section V-D at 100 Hz (fetch the face plate, wait for the robot's ``r`` parts, assemble,
``N_p`` times), reaches now and then toward the robot, and pulls back when the robot looks
worried (C4). :class:`Mocap` is the PhaseSpace stand-in (noise, occlusion bursts) and
:class:`SpeedWheel` the wrist wheel of condition C1. All randomness comes from a
``numpy.random.Generator`` passed in.

Frame: Baxter's ``base`` (x ahead, y left, z up), metres, seconds.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from . import _checks
from .params import DEFAULT, HumanParams, MocapParams, Params

WHEEL_STYLES = ("competitive", "distracted", "careful")
PHASES = ("reach_out", "grasp", "reach_back", "place", "wait", "assemble", "intrude", "withdraw", "done")


# --------------------------------------------------------------------------- participants
@dataclass(frozen=True)
class Participant:
    """Traits of one synthetic worker (all SI units; ``a, b, c`` are the true eq. (20) coefficients)."""

    index: int
    peak_speed: float      # m/s, peak hand speed of a reach (minimum-jerk peak)
    speed_cv: float        # reach-to-reach coefficient of variation of the peak speed
    assembly_time: float   # s, screwing the two robot parts onto one face plate
    reach_dev: float       # m, std of the via point's sideways offset from the straight line
    attention: float       # (0, 1]: reaction speed to the robot's face, how often the screen is read
    intrusion_rate: float  # 1/s, reaches toward the robot's path while the hand is idle
    wheel_style: str       # "competitive" | "distracted" | "careful" (Section VI-C)
    wheel_start: float     # first wheel setting in C1, normalised v
    a: float               # true trust coefficients of eq. (20)
    b: float
    c: float
    trust_noise: float     # std of a trust report (per product, on [0, 1])
    learning_rate: float = 1.0  # Wright's progress ratio of task times: 1 = no practice effect

    def __post_init__(self) -> None:
        def bad(name, rule):
            raise ValueError(f"Participant.{name} = {getattr(self, name)!r} is invalid: {rule}")

        for name in ("peak_speed", "speed_cv", "assembly_time", "reach_dev", "attention",
                     "intrusion_rate", "wheel_start", "a", "b", "c", "trust_noise"):
            v = getattr(self, name)
            if _checks.real_or_none(v) is None or not math.isfinite(v):      # numpy scalars too; no bools, strings
                bad(name, "must be a finite number")
        if isinstance(self.index, bool) or not isinstance(self.index, (int, np.integer)):
            bad("index", "must be an integer")
        for name in ("peak_speed", "assembly_time"):
            if getattr(self, name) <= 0:
                bad(name, "must be > 0")
        for name in ("speed_cv", "reach_dev", "intrusion_rate", "trust_noise", "a", "b", "c"):
            if getattr(self, name) < 0:
                bad(name, "must be >= 0")
        if self.speed_cv >= 0.5:
            bad("speed_cv", "must be < 0.5")
        if not 0 < self.attention <= 1:
            bad("attention", "must lie in (0, 1]")
        if not 0 < self.wheel_start <= 1:
            bad("wheel_start", "must lie in (0, 1]")
        if self.a >= 1:
            bad("a", "must be < 1 (stable trust dynamics, eq. 20)")
        if self.a + self.b + self.c > 1 + 1e-9:
            raise ValueError(f"Participant.a + b + c = {self.a + self.b + self.c!r} is invalid: must be <= 1 so that "
                             "eq. (20) keeps trust in [0, 1]")
        if _checks.real_or_none(self.learning_rate) is None or not 0.5 <= self.learning_rate <= 1.0:
            bad("learning_rate", "must lie in [0.5, 1] (1 = no practice effect)")
        if self.wheel_style not in WHEEL_STYLES:
            bad("wheel_style", f"must be one of {WHEEL_STYLES}")


def _hp(params) -> HumanParams:
    if isinstance(params, Params):
        return params.human
    if isinstance(params, HumanParams):
        return params
    raise ValueError(f"params = {params!r} is invalid: must be a Params or HumanParams")


def _check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng = {rng!r} is invalid: must be a numpy.random.Generator")
    return rng


def _quantise(v: float, step: float) -> float:
    return round(round(v / step) * step, 10)


def sample_participant(rng: np.random.Generator, index: int, params: Params = DEFAULT) -> Participant:
    """Draw one worker's traits from the population of ``params.human`` (trust centred on ``params.trust``)."""
    _check_rng(rng)
    if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"index = {index!r} is invalid: must be an integer >= 0")
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r:.80} is invalid: must be an hrc.params.Params")
    hp, tp = params.human, params.trust
    peak = max(hp.peak_speed_min, rng.normal(hp.peak_speed_mean, hp.peak_speed_sd))
    cv = float(np.clip(rng.normal(hp.speed_cv_mean, hp.speed_cv_sd), 0.0, 0.3))
    t_asm = max(hp.assembly_time_min, rng.normal(hp.assembly_time_mean, hp.assembly_time_sd))
    dev = max(0.0, rng.normal(hp.reach_dev_mean, hp.reach_dev_sd))
    att = float(np.clip(rng.beta(hp.attention_alpha, hp.attention_beta), 0.05, 1.0))
    rate = max(0.0, rng.normal(hp.intrusion_rate_mean, hp.intrusion_rate_sd))
    u = rng.random()
    style = ("competitive" if u < hp.p_competitive
             else "distracted" if u < hp.p_competitive + hp.p_distracted else "careful")
    if style == "competitive":
        start = hp.wheel_high if rng.random() < 0.5 else 1.0
    else:
        start = float(np.clip(rng.normal(hp.wheel_start_mean, hp.wheel_start_sd), hp.wheel_v_min, 1.0))
    start = min(1.0, max(hp.wheel_step, _quantise(start, hp.wheel_step)))
    a = float(np.clip(rng.normal(tp.a, hp.trust_a_sd), 0.0, 0.98))
    b = max(0.0, rng.normal(tp.b, hp.trust_bc_sd))
    c = max(0.0, rng.normal(tp.c, hp.trust_bc_sd))
    if a + b + c > 1.0:  # eq. (20) with P <= 1 keeps T in [0, 1] only if a + b + c <= 1
        shrink = (1.0 - a) / (b + c)
        b, c = b * shrink, c * shrink
    noise = max(0.0, rng.normal(hp.trust_noise_mean, 0.3 * hp.trust_noise_mean))
    lr = float(np.clip(rng.normal(hp.learning_rate_mean, hp.learning_rate_sd), 0.7, 1.0))  # drawn last
    return Participant(int(index), float(peak), cv, float(t_asm), float(dev), att, float(rate), style,
                       float(start), a, float(b), float(c), float(noise), lr)


MAX_POPULATION = 1_000_000
"""The largest population :func:`population` builds (a list of that many participants is ~0.5 GB)."""


def _check_population(n, seed) -> tuple[int, int]:
    n = _checks.count(n, "n", 1, MAX_POPULATION, f"MAX_POPULATION = {MAX_POPULATION} participants")
    return n, _checks.seed(seed, "seed")


def population(n: int, seed: int, params: Params = DEFAULT) -> list[Participant]:
    """``n`` participants, each from its own stream ``SeedSequence(seed).spawn(n)[i]``."""
    n, seed = _check_population(n, seed)
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r:.80} is invalid: must be an hrc.params.Params")
    children = np.random.SeedSequence(seed).spawn(int(n))
    return [sample_participant(np.random.default_rng(ch), i, params) for i, ch in enumerate(children)]


def population_member(index: int, n: int, seed: int, params: Params = DEFAULT) -> Participant:
    """Participant ``index`` of ``population(n, seed, params)``, bit-identical, drawn alone: its
    stream is the ``index``-th child of ``SeedSequence(seed)``, ``SeedSequence(seed, spawn_key=(index,))``,
    so nothing else of the population is built (``n`` only bounds ``index``)."""
    n, seed = _check_population(n, seed)
    index = _checks.integer(index, "index", 0)
    if index >= n:
        raise ValueError(f"index = {index} is invalid: the population has n = {n} participants (0 .. {n - 1})")
    if not isinstance(params, Params):
        raise ValueError(f"params = {params!r:.80} is invalid: must be an hrc.params.Params")
    root = np.random.SeedSequence(seed)
    child = np.random.SeedSequence(root.entropy, spawn_key=(*root.spawn_key, index), pool_size=root.pool_size)
    return sample_participant(np.random.default_rng(child), index, params)


def experts(params: Params = DEFAULT) -> tuple[Participant, Participant]:
    """The two expert workers whose runs define v_ref(S) (Section IV-C): fast, steady, attentive."""
    hp, tp = _checks.params(params).human, params.trust
    common = dict(speed_cv=0.03, attention=0.95, intrusion_rate=0.0, wheel_style="careful",
                  wheel_start=1.0, a=tp.a, b=tp.b, c=tp.c, trust_noise=0.02)
    e1 = Participant(index=-1, peak_speed=hp.peak_speed_mean + hp.peak_speed_sd,
                     assembly_time=hp.assembly_time_min + 2.0, reach_dev=0.5 * hp.reach_dev_mean, **common)
    e2 = Participant(index=-2, peak_speed=hp.peak_speed_mean + 0.5 * hp.peak_speed_sd,
                     assembly_time=hp.assembly_time_min + 3.0, reach_dev=0.5 * hp.reach_dev_mean, **common)
    return e1, e2


def mean_participant(params: Params = DEFAULT) -> Participant:
    """A worker with the population's mean traits (the pilot of :func:`pilot_hand_samples`)."""
    hp, tp = _checks.params(params).human, params.trust
    return Participant(index=0, peak_speed=hp.peak_speed_mean, speed_cv=hp.speed_cv_mean,
                       assembly_time=hp.assembly_time_mean, reach_dev=hp.reach_dev_mean,
                       attention=hp.attention_alpha / (hp.attention_alpha + hp.attention_beta),
                       intrusion_rate=hp.intrusion_rate_mean, wheel_style="careful",
                       wheel_start=_quantise(hp.wheel_start_mean, hp.wheel_step), a=tp.a, b=tp.b, c=tp.c,
                       trust_noise=hp.trust_noise_mean, learning_rate=hp.learning_rate_mean)


# --------------------------------------------------------------------------- hand motion
_FACES: tuple = ()


def _faces() -> tuple:
    """The faces a hand can see: ``hrc.emotion.EXPRESSIONS`` and "none" (no face shown)."""
    global _FACES
    if not _FACES:
        from .emotion import EXPRESSIONS

        _FACES = (*EXPRESSIONS, "none")
    return _FACES


def _moved(offset: np.ndarray) -> bool:
    """``offset.any()`` of a 3-vector (NaN counts as moved), without numpy's reduction machinery."""
    return any(offset.tolist())


@dataclass(frozen=True)
class HumanContext:
    """What the hand can see at one tick: time, parts the robot has placed so far, gripper, face
    (one of ``hrc.emotion.EXPRESSIONS``, or ``"none"`` in the conditions that show no face)."""

    t: float
    parts_delivered: int
    robot_ee: np.ndarray | None = None
    emotion: str = "happy"

    def __post_init__(self) -> None:
        _checks.number(self.t, "HumanContext.t", "must be a finite time (s)")
        _checks.integer(self.parts_delivered, "HumanContext.parts_delivered", 0)
        if self.robot_ee is not None:
            _checks.vector(self.robot_ee, 3, "HumanContext.robot_ee", "a 3-D point (m) or None")
        if self.emotion not in _FACES:                   # fast path: a face's name (the import is once)
            _checks.choice(self.emotion, "HumanContext.emotion", _faces())


@runtime_checkable
class HandModel(Protocol):
    """What the trial loop needs of a hand (``human_model`` of :func:`hrc.trial.loop.run_trial`):
    :class:`Human` is one, a scripted trajectory in a test is another.

    ``step(dt, ctx)`` advances the hand by ``dt`` s and returns its true position (m, base frame);
    ``line`` is (p_0, p_f) of the current reference line of eq. (14) and ``c_h`` the lines travelled;
    ``phase`` is logged; ``done`` and ``products_done`` end the trial and report it."""

    @property
    def line(self) -> tuple[np.ndarray, np.ndarray]: ...

    @property
    def c_h(self) -> int: ...

    @property
    def phase(self) -> str: ...

    @property
    def done(self) -> bool: ...

    @property
    def products_done(self) -> int: ...

    def step(self, dt: float, ctx: HumanContext) -> np.ndarray: ...


@runtime_checkable
class WheelHand(HandModel, Protocol):
    """A hand that loses task time when its worker turns the speed wheel (C1): :meth:`Human.use_wheel`.
    A :class:`HandModel` without ``use_wheel`` simply does not pay that time."""

    def use_wheel(self) -> None: ...


def min_jerk(tau):
    """Minimum-jerk time profile m(τ) = 10τ³ − 15τ⁴ + 6τ⁵ on τ ∈ [0, 1] (Flash & Hogan 1985);
    ``tau`` outside [0, 1] is clamped, NaN, inf, bools and strings are refused."""
    if type(tau) is not float or tau != tau or tau in (math.inf, -math.inf):
        tau = _checks.number(tau, "tau", "must be a finite number (clamped to [0, 1])")
    tau = min(max(tau, 0.0), 1.0)
    return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))


def _bump(tau):
    """Out-and-back profile 64 τ³(1 − τ)³: 0 → 1 at τ = ½ → 0, zero velocity and acceleration at the ends."""
    tau = min(max(tau, 0.0), 1.0)
    return 64.0 * (tau * (1.0 - tau)) ** 3


class Human:
    """Reactive hand model of one participant, ticked at 100 Hz by the trial loop.

    Per product: ``reach_out`` (shared workspace → human bin, minimum jerk through a deviated via
    point), ``grasp``, ``reach_back``, ``place``, then for each of the r robot parts: ``wait`` until
    that part is in, ``assemble`` it (a 1/r share of the assembly time: the I-drive can be screwed
    on before the switch row arrives); ``done`` after ``N_p`` products. While idle (place / wait / assemble) the
    hand sometimes ``intrude``s toward the gripper; when the face is ``"worried"`` it ``withdraw``s
    (after a reaction time) until it is ``withdraw_dist`` from the gripper, holds, and comes back;
    a reach goes on, offset, while the hand is pulled back (only the assembly pauses), so a worker
    and a waiting robot can never block each other. ``c_h`` (eq. (14)) counts
    arrivals at the bin and back at the workspace; ``line`` is (p_0, p_f) of the current reference line.
    The worker practises: every task time is scaled by :attr:`practice`, Wright's learning curve over
    all products assembled so far (``products_before`` of them before this trial; default: the
    training block only).
    """

    def __init__(self, participant: Participant, params: Params = DEFAULT, rng: np.random.Generator | None = None,
                 products_before: int | None = None):
        if not isinstance(participant, Participant):
            raise ValueError(f"participant = {participant!r} is invalid: must be a Participant")
        if not isinstance(params, Params):
            raise ValueError(f"params = {params!r} is invalid: must be a Params")
        n0 = params.task.n_training if products_before is None else products_before
        if isinstance(n0, bool) or not isinstance(n0, (int, np.integer)) or n0 < 0:
            raise ValueError(f"products_before = {products_before!r} is invalid: must be an integer >= 0")
        self.products_before = int(n0)
        self.participant = participant
        self.params = params
        self.rng = _check_rng(rng)
        self.hp = params.human
        self.ws = np.array(params.cell.human_ws, dtype=float)
        self.bin = np.array(params.cell.human_bin, dtype=float)
        self._place_target = np.array(params.cell.shared_ws, dtype=float)
        self.N_p, self.r = params.task.N_p, params.task.r
        self.t = 0.0
        self.c_h = 0
        self.products_done = 0
        self.stage = 0         # robot parts already screwed onto the current face plate
        self._busy = 0.0       # task time still owed to the speed wheel (C1)
        self.pace = float(np.exp(self.hp.pace_cv * self.rng.standard_normal()))  # this trial's pace (x durations)
        self.n_intrusions = 0
        self.n_withdrawals = 0
        self._nominal = self.ws.copy()
        self._offset = np.zeros(3)
        self._wobble = rng.uniform(0.0, 2 * math.pi, 3)
        self._clock = 0.0      # task clock: stops while the hand intrudes or is withdrawn
        self._amp = 0.0        # amplitude of the idle / screwing motion, eased in and out
        self._worried_since = None
        self._last_worried = -math.inf
        self._intrusion = None
        self._start_phase("reach_out")

    # -- bookkeeping ---------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self._phase == "done"

    @property
    def parts_needed(self) -> int:
        """Robot parts that must be in the shared workspace before the next assembly stage."""
        return self.r * self.products_done + self.stage + 1

    @property
    def phase(self) -> str:
        if _moved(self._offset):
            return "withdraw"
        if self._intrusion is not None:
            return "intrude"
        return self._phase

    @property
    def line(self) -> tuple[np.ndarray, np.ndarray]:
        """(p_0, p_f) of eq. (14): workspace → bin after an even number of arrivals, bin → workspace after odd."""
        return (self.ws, self.bin) if self.c_h % 2 == 0 else (self.bin, self.ws)

    @property
    def position(self) -> np.ndarray:
        return self._nominal + self._offset

    @property
    def practice(self) -> float:
        """Wright's learning curve: task times of the product under way relative to the worker's
        traits, (n / n_ref)^log2(learning rate), n counting every product assembled so far (training
        included) and n_ref = ``params.task.n_training + 1``, the first product after the training
        block: the traits describe the worker as they leave it."""
        n = self.products_before + self.products_done + 1
        return (n / (self.params.task.n_training + 1)) ** math.log2(self.participant.learning_rate)

    def _reach_duration(self, dist: float) -> float:
        p = self.participant
        speed = p.peak_speed * (1.0 + p.speed_cv * self.rng.standard_normal())
        speed = max(speed, 0.5 * self.hp.peak_speed_min)
        return max(1.875 * dist / speed, 0.1) * self.pace * self.practice   # minimum jerk peaks at 1.875 · distance / duration

    def _start_phase(self, phase: str) -> None:
        self._phase, self._tau = phase, 0.0
        hp = self.hp
        if phase in ("reach_out", "reach_back"):
            a = self._nominal.copy()       # start where the hand is (continuous position)
            b = self.bin if phase == "reach_out" else self.ws
            d = b - a
            n1 = np.cross(d, [0.0, 0.0, 1.0])
            n1 /= np.linalg.norm(n1)
            via = n1 * self.participant.reach_dev * self.rng.standard_normal()
            via[2] += max(0.0, hp.reach_lift * (1.0 + 0.3 * self.rng.standard_normal()))
            self._seg = (a, d, via)
            self._T = self._reach_duration(float(np.linalg.norm(d)))
        elif phase == "grasp":
            self._T = hp.grasp_time * self.practice * max(0.3, 1.0 + 0.2 * self.rng.standard_normal())
        elif phase == "place":
            self._T = hp.place_time * self.practice * max(0.3, 1.0 + 0.2 * self.rng.standard_normal())
        elif phase == "assemble":  # one stage per robot part: the I-drive, then the switch row
            self._T = (self.participant.assembly_time / self.r * self.pace * self.practice
                       * max(0.3, 1.0 + hp.assembly_cv * self.rng.standard_normal()))
        else:  # wait, done: open-ended
            self._T = math.inf

    def _finish_phase(self, ctx) -> None:
        ph = self._phase
        if ph == "reach_out":
            self.c_h += 1
            self._start_phase("grasp")
        elif ph == "grasp":
            self._start_phase("reach_back")
        elif ph == "reach_back":
            self.c_h += 1
            self._amp = 0.0
            self._start_phase("place")
        elif ph == "place":
            self._start_phase("wait")
        elif ph == "wait":
            self._start_phase("assemble")
        elif ph == "assemble":
            self.stage += 1
            if self.stage < self.r:
                self._start_phase("wait")
            else:
                self.products_done, self.stage = self.products_done + 1, 0
                self._start_phase("done" if self.products_done >= self.N_p else "reach_out")

    def _nominal_at(self, elapsed: float) -> np.ndarray:
        ph = self._phase
        if ph in ("reach_out", "reach_back"):
            a, d, via = self._seg
            m = min_jerk(elapsed / self._T)
            b = 4.0 * m * (1.0 - m)                   # a + d m + via b, per coordinate as numpy would
            return np.array([x + y * m + z * b for x, y, z in zip(a.tolist(), d.tolist(), via.tolist())])
        if ph == "grasp":
            return self.bin
        w, t, amp = self._wobble, self._clock, self._amp
        return self.ws + amp * np.array([math.sin(2.1 * t + w[0]), math.sin(3.3 * t + w[1]),
                                         0.5 * math.sin(1.7 * t + w[2])])

    def use_wheel(self) -> None:
        """The worker turned the speed wheel (C1): ``wheel_time`` seconds of task time are lost."""
        self._busy += self.hp.wheel_time

    # -- one tick ------------------------------------------------------------------------
    def step(self, dt: float, ctx: HumanContext) -> np.ndarray:
        """Advance the hand by ``dt`` seconds given ``ctx``; returns p_h (3,) in the base frame."""
        dt = _checks.positive(dt, "dt", "s")
        if not isinstance(ctx, HumanContext):
            raise ValueError(f"ctx = {ctx!r:.80} is invalid: must be an hrc.human.HumanContext")
        self.t += dt
        if self._busy > 0.0 and self._intrusion is None and not _moved(self._offset):
            self._busy = max(0.0, self._busy - dt)   # attention on the wheel: the hand holds still
            return self.position.copy()
        ee = ctx.robot_ee
        ee = self._place_target if ee is None else np.asarray(ee, dtype=float)
        if self._react(dt, ctx, ee):                 # pulled back from the gripper (C4): no screwing
            return self.position.copy()
        if self._intrusion_goes_on(dt) or self._intrusion_starts(dt, ee):
            return self.position.copy()
        self._advance_task(dt, ctx)
        return self.position.copy()

    def _react(self, dt: float, ctx: HumanContext, ee: np.ndarray) -> bool:
        """The C4 reaction: withdraw from the gripper after a reaction time, hold, then come back.
        True when the hand must hold still this tick (assembling while pulled back)."""
        hp = self.hp
        worried = ctx.emotion == "worried"
        delay = hp.reaction_time / self.participant.attention
        if worried:
            if self._worried_since is None:
                self._worried_since = self.t
            if self.t - self._worried_since >= delay:  # a face shown shorter than the reaction time
                self._last_worried = self.t           # is not perceived (flicker at the threshold)
        else:
            self._worried_since = None
        perceived = worried and self.t - self._worried_since >= delay
        if perceived:
            self._withdraw(dt, ee)
        elif _moved(self._offset) and self.t - self._last_worried >= hp.withdraw_hold:
            norm = float(np.linalg.norm(self._offset))
            shrink = 0.5 * hp.withdraw_speed * dt
            self._offset = np.zeros(3) if norm <= shrink else self._offset * (1.0 - shrink / norm)
        # no screwing while the hand is pulled back; reaches go on, offset
        return self._phase == "assemble" and (_moved(self._offset) or perceived)

    def _withdraw(self, dt: float, ee: np.ndarray) -> None:
        """One tick of pulling back from the gripper at ``ee`` (to ``withdraw_dist``)."""
        hp = self.hp
        away = self.position - ee
        away[2] = 0.0
        n = float(np.linalg.norm(away))
        away = away / n if n > 1e-6 else np.array([1.0, 0.0, 0.0])   # toward the worker's side
        if not self._offset.any():
            self.n_withdrawals += 1
        if self._intrusion is not None:  # abandon the intrusion: withdraw from where the hand is,
            base = self._intrusion[0]     # and come back to the work spot, not to the gripper
            self._offset = self._offset + (self._nominal - base)
            self._nominal, self._intrusion = base.copy(), None
        if float(np.linalg.norm(self.position - ee)) < hp.withdraw_dist:  # pull back to withdraw_dist
            self._offset = self._offset + away * (hp.withdraw_speed * dt)

    def _intrusion_goes_on(self, dt: float) -> bool:
        """An intrusion in progress: out toward the gripper and back, the task clock paused."""
        if self._intrusion is None:
            return False
        base, D, T, el = self._intrusion
        el += dt
        if el >= T:
            self._intrusion = None
            return False
        self._intrusion = (base, D, T, el)
        self._nominal = base + D * _bump(el / T)
        return True

    def _intrusion_starts(self, dt: float, ee: np.ndarray) -> bool:
        """Start an intrusion toward the gripper at the participant's rate (while placing, waiting
        or assembling); True when one started this tick."""
        hp = self.hp
        if self._phase not in ("place", "wait", "assemble") or not self.participant.intrusion_rate > 0:
            return False
        if not self.rng.random() < self.participant.intrusion_rate * dt:
            return False
        D = ee - self._nominal
        D *= hp.intrusion_reach
        n = float(np.linalg.norm(D))
        if n > hp.intrusion_max:
            D *= hp.intrusion_max / n
        if n > 1e-6:
            T = 2.0 * self._reach_duration(min(n, hp.intrusion_max))
            self._intrusion = (self._nominal.copy(), D, T, 0.0)
            self.n_intrusions += 1
            return True
        return False

    def _advance_task(self, dt: float, ctx: HumanContext) -> None:
        """The task clock: the assembly motion's amplitude, the current phase's progress and the
        move to the next phase."""
        ph = self._phase
        self._clock += dt
        target = (self.hp.assembly_motion if ph == "assemble"
                  else 0.3 * self.hp.assembly_motion if ph in ("place", "wait", "done") else 0.0)
        self._amp += (target - self._amp) * min(1.0, dt / 0.3)
        if ph == "wait" and ctx.parts_delivered >= self.parts_needed:
            self._finish_phase(ctx)
        elif ph != "done":
            self._tau += dt
            if self._tau >= self._T:
                self._nominal = self._nominal_at(self._T)
                self._finish_phase(ctx)
                return
        self._nominal = self._nominal_at(self._tau)

def pilot_hand_samples(rng: np.random.Generator, n: int, params: Params = DEFAULT) -> np.ndarray:
    """(n, 3) hand positions of a pilot worker (population-mean traits) doing the task (Fig. 4).

    The pilot is simulated at the mocap rate with the robot's parts always on time and the gripper
    at the shared workspace (so intrusions point there); ``n`` ticks are drawn uniformly from whole
    runs of ``N_p`` products, repeated until there are enough ticks.
    """
    from .params import MAX_PILOT

    _check_rng(rng)
    _checks.count(n, "n", 1, MAX_PILOT, f"MAX_PILOT = {MAX_PILOT} samples (hrc.params)")
    pilot = mean_participant(params)
    dt = 1.0 / params.mocap.rate
    ctx = HumanContext(0.0, 10 ** 9, np.array(params.cell.shared_ws, dtype=float), "happy")
    chunks, total = [], 0
    while total < n:
        hand = Human(pilot, params, rng)
        run = []
        while not hand.done:
            run.append(hand.step(dt, ctx))
        chunks.append(np.array(run))
        total += len(run)
    allp = np.concatenate(chunks)
    return allp[np.sort(rng.choice(len(allp), size=int(n), replace=False))]


def reach_accel_peak(params: Params = DEFAULT, z: float = 2.0) -> float:
    """Peak hand acceleration (m/s^2) of a fast reach between workspace and bin.

    A minimum-jerk reach over distance d in time T accelerates at most (10/√3) d/T^2; with
    T = 1.875 d / v_peak (the relation :class:`Human` uses) that is (10/√3) v_peak^2 / (1.875^2 d).
    ``v_peak`` is the population's fast end, mean + ``z`` sd of the peak speed. It sets the
    process noise of the hand-velocity Kalman filter (``hrc.rls.HandVelocityKF``): the textbook
    choice for a white-noise-acceleration model is σ_a of the order of the largest acceleration
    the target makes (Bar-Shalom, Li and Kirubarajan 2001, sec. 6.3.2), and a filter set for the
    average hand lags the fast ones.
    """
    hp = _hp(params)
    z = _checks.number(z, "z", "must be a finite number of standard deviations")
    cell = params.cell if isinstance(params, Params) else DEFAULT.cell
    d = float(np.linalg.norm(np.subtract(cell.human_bin, cell.human_ws)))
    v = hp.peak_speed_mean + z * hp.peak_speed_sd
    return (10.0 / math.sqrt(3.0)) * v ** 2 / (1.875 ** 2 * d)


# --------------------------------------------------------------------------- motion capture
class Mocap:
    """PhaseSpace stand-in (Section V-C): Gaussian jitter and occlusion bursts that drop frames.

    Dropped frames follow a two-state Markov chain whose stationary fraction is
    ``params.dropout`` and whose mean burst length is ``params.dropout_burst`` frames.
    """

    def __init__(self, params: MocapParams = DEFAULT.mocap, rng: np.random.Generator | None = None):
        if isinstance(params, Params):
            params = params.mocap
        if not isinstance(params, MocapParams):
            raise ValueError(f"params = {params!r} is invalid: must be a MocapParams")
        self.params = params
        self.rng = _check_rng(rng)
        self.dt = 1.0 / params.rate
        self._p_exit = 1.0 / params.dropout_burst
        self._p_enter = params.dropout * self._p_exit / (1.0 - params.dropout)
        self._dropping = False
        self.n_frames = 0
        self.n_dropped = 0

    def measure(self, p) -> np.ndarray | None:
        """One frame: ``p`` plus noise, or ``None`` when the marker is occluded."""
        p = _checks.vector(p, 3, "p", "a finite 3-vector")
        self.n_frames += 1
        u = self.rng.random()
        if self._dropping:
            self._dropping = u >= self._p_exit
        else:
            self._dropping = u < self._p_enter
        if self._dropping:
            self.n_dropped += 1
            return None
        return p + self.params.noise * self.rng.standard_normal(3)


# --------------------------------------------------------------------------- speed wheel (C1)
class SpeedWheel:
    """Baxter's wrist wheel in condition C1: the participant sets v in clicks of ``wheel_step``.

    ``competitive``: dials v high at the start and leaves it. ``distracted``: sets it once and
    only rarely looks again. ``careful``: glances at the screen every few seconds (more often when
    attentive) and clicks toward S_R ≈ S_H. Every real change is logged in ``changes`` as (t, v):
    the initial setting (the first touch, before the trial starts) is not a change, so a worker
    who dials v once and leaves it logs none (issue 28: the count is a feature of the trial, not
    an indicator of C1).
    """

    def __init__(self, participant: Participant, rng: np.random.Generator, params: Params = DEFAULT):
        if not isinstance(participant, Participant):
            raise ValueError(f"participant = {participant!r} is invalid: must be a Participant")
        self.participant = participant
        self.rng = _check_rng(rng)
        self.hp = _hp(params)
        self.changes: list[tuple[float, float]] = []
        self._next_check = None

    def _interval(self) -> float:
        p, hp = self.participant, self.hp
        mean = (hp.wheel_check_period if p.wheel_style == "careful" else hp.distracted_check_period)
        return float(self.rng.exponential(mean / p.attention))

    def update(self, t: float, S_R: float, S_H: float, v: float) -> float:
        """The wheel setting after time ``t`` given the screen's S_R, S_H and the current ``v``."""
        for name, val in (("t", t), ("S_R", S_R), ("S_H", S_H), ("v", v)):
            _checks.number(val, name)
        hp, style = self.hp, self.participant.wheel_style
        new = v
        if self._next_check is None:          # first touch: the initial setting, not a change
            self._next_check = math.inf if style == "competitive" else t + self._interval()
            return float(self.participant.wheel_start)
        if t >= self._next_check:
            gap = S_R - S_H
            if gap > hp.wheel_tol:
                new = v - hp.wheel_step
            elif gap < -hp.wheel_tol:
                new = v + hp.wheel_step
            new = min(1.0, max(hp.wheel_v_min, _quantise(new, hp.wheel_step)))
            self._next_check = t + self._interval()
        if abs(new - v) > 1e-12:
            self.changes.append((float(t), float(new)))
        return float(new)
