"""The conditions a trial can run, as data: the one place that says what C1..C4 (and any other) mean.

Two things kept apart: :data:`RUNNABLE`, the one table of every condition a trial can run (a new
condition is one entry there, runnable by ``hrc trial --condition NAME``), and
:data:`STUDY_CONDITIONS`, the four of Section V-A that the study, its seeds and its statistics run
over. Every other module asks a :class:`Condition` what to do instead of comparing condition names:

========  ===============  ==================  =======================  ======================
name      speed source     trust-based paths   information screen       faces (shown, reacted to)
========  ===============  ==================  =======================  ======================
``C1``    ``"wheel"``      no                  v, S_H, S_R              no
``C2``    ``"phri_mpc"``   no                  v, S_H, S_R              no
``C3``    ``"trust_mpc"``  yes                 v, S_H, S_R, T, P_R, P_H no
``C4``    ``"trust_mpc"``  yes                 v, S_H, S_R, T, P_R, P_H yes
========  ===============  ==================  =======================  ======================

* speed source: the participant's wrist wheel (C1, Section V-A), the pHRI MPC of eq. (15) (C2) or
  the trust-constrained MPC of eq. (23) (C3, C4);
* trust-based path selection: Algorithm 2's ``choose_path_fwd`` / ``choose_path_bwd`` on T_avg
  (C3, C4); otherwise the robot always takes the efficient paths;
* the screen (Section IV-F): the paper lists v, S_H, S_R for manual control; C2's screen is not
  given and we show the states its controller uses; C3 and C4 add T, P_R and P_H (Section VI-C);
* faces (Section IV-D): only C4 shows the robot's face, and only there does the worker react to it.

The safety stop is active in every condition (a protective stop is not a feature one switches
off); that is why it is no field here.
"""
from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass

SPEED_SOURCES = ("wheel", "phri_mpc", "trust_mpc")
"""Where v comes from: the speed wheel (C1), the MPC of eq. (15), the MPC of eq. (23)."""
SCREEN_PROGRESS = ("v", "S_H", "S_R")
"""What the screen shows without the trust display (C1, C2)."""
SCREEN_TRUST = ("v", "S_H", "S_R", "T", "P_R", "P_H")
"""What the screen shows in the integrated conditions (C3, C4)."""


@dataclass(frozen=True)
class Condition:
    """One experimental condition (Section V-A)."""

    name: str                   # "C1" .. "C4", or a new condition's
    label: str                  # a few words for tables and plots
    speed: str                  # one of SPEED_SOURCES
    trust_paths: bool           # trust-based path selection (Algorithm 2) on
    screen: tuple[str, ...]     # quantities the information screen shows, in order
    faces: bool                 # the robot's face is shown and the worker reacts to it

    def __post_init__(self) -> None:
        for field in ("name", "label"):
            v = getattr(self, field)
            if not (isinstance(v, str) and v.strip()):
                raise ValueError(f"Condition.{field} = {v!r} is invalid: must be a non-empty string")
        if self.speed not in SPEED_SOURCES:
            raise ValueError(f"Condition.speed = {self.speed!r} is invalid: must be one of {', '.join(SPEED_SOURCES)}")
        for field in ("trust_paths", "faces"):
            if not isinstance(getattr(self, field), bool):
                raise ValueError(f"Condition.{field} = {getattr(self, field)!r} is invalid: must be True or False")
        if not (isinstance(self.screen, tuple) and set(self.screen) <= set(SCREEN_TRUST)):
            raise ValueError(f"Condition.screen = {self.screen!r} is invalid: must be a tuple of quantities among "
                             f"{', '.join(SCREEN_TRUST)}")

    @property
    def autonomous(self) -> bool:
        """The robot sets its own speed (an MPC), rather than the worker through the wheel."""
        return self.speed != "wheel"

    @property
    def uses_trust(self) -> bool:
        """The speed source is the trust MPC of eq. (23) (it needs T, P_R, P_H and a, b, c)."""
        return self.speed == "trust_mpc"

    @property
    def shows_trust(self) -> bool:
        """The screen shows the computed trust and the performances behind it (T, P_R, P_H)."""
        return "T" in self.screen

    def __str__(self) -> str:
        return self.name


RUNNABLE: dict[str, Condition] = {c.name: c for c in (
    Condition("C1", "manual", "wheel", False, SCREEN_PROGRESS, False),
    Condition("C2", "pHRI", "phri_mpc", False, SCREEN_PROGRESS, False),
    Condition("C3", "pHRI + trust", "trust_mpc", True, SCREEN_TRUST, False),
    Condition("C4", "pHRI + trust + emotion", "trust_mpc", True, SCREEN_TRUST, True),
)}
"""Every condition a trial can run, by name: the one table of what a condition means (its speed
source, path rule, screen and faces). A new condition is one more entry here (or
:func:`register`), and ``hrc trial --condition NAME`` runs it; it joins the study only if it is
also named in :data:`STUDY_CONDITIONS`."""

STUDY_CONDITIONS: tuple[str, ...] = ("C1", "C2", "C3", "C4")
"""The study's conditions (Section V-A), in the paper's order: what the design (Williams orders,
seeds), the questionnaires and the statistics run over. Adding a runnable condition leaves it as it is."""
CONDITIONS: tuple[str, ...] = STUDY_CONDITIONS
"""The same tuple as :data:`STUDY_CONDITIONS` (the name every module of the study imports): the
study's four conditions, never "what can run" (that is :data:`RUNNABLE`)."""

C1, C2, C3, C4 = (RUNNABLE[name] for name in STUDY_CONDITIONS)
ALL: tuple[Condition, ...] = (C1, C2, C3, C4)
"""The study's conditions as :class:`Condition` objects, in the paper's order."""


def runnable() -> tuple[str, ...]:
    """The names of every runnable condition (:data:`RUNNABLE`), the study's first."""
    return tuple(RUNNABLE)


def register(condition: Condition) -> Condition:
    """Add ``condition`` to :data:`RUNNABLE` (a name already there is refused unless it is that very
    condition); returns it. The study's conditions stay :data:`STUDY_CONDITIONS`."""
    if not isinstance(condition, Condition):
        raise ValueError(f"condition = {condition!r:.80} is invalid: must be an hrc.conditions.Condition")
    known = RUNNABLE.get(condition.name)
    if known is not None and known != condition:
        raise ValueError(f"condition {condition.name!r} is already registered as {known!r}: choose another name")
    RUNNABLE[condition.name] = condition
    return condition


def get(condition) -> Condition:
    """The runnable :class:`Condition` called ``condition`` (a name of :data:`RUNNABLE`; a Condition
    is returned as is); ValueError naming the runnable names otherwise."""
    if isinstance(condition, Condition):
        return condition
    if isinstance(condition, str) and condition in RUNNABLE:
        return RUNNABLE[condition]
    raise ValueError(f"condition = {condition!r:.80} is invalid: must be one of {', '.join(RUNNABLE)}")


def index(condition) -> int:
    """Position of ``condition`` in :data:`STUDY_CONDITIONS` (0 for C1 ... 3 for C4); ValueError for a
    condition outside the study."""
    cond = get(condition)
    if cond.name not in STUDY_CONDITIONS:
        raise ValueError(f"condition = {cond.name!r} is invalid here: not one of the study's conditions "
                         f"{', '.join(STUDY_CONDITIONS)} (hrc.conditions.STUDY_CONDITIONS)")
    return STUDY_CONDITIONS.index(cond.name)


def seed_key(condition) -> int:
    """The integer that keys ``condition``'s random streams in a trial (``hrc.trial``): its
    :func:`index` for the study's conditions (0..3, so their trials are what they always were), and
    for any other the first 8 bytes of SHA-256 of its name, plus 4 (never one of the study's keys)."""
    cond = get(condition)
    if cond.name in STUDY_CONDITIONS:
        return STUDY_CONDITIONS.index(cond.name)
    return len(STUDY_CONDITIONS) + int.from_bytes(hashlib.sha256(cond.name.encode()).digest()[:8], "big")


def where(rule: Callable[[Condition], bool]) -> tuple[str, ...]:
    """Names of the study's conditions for which ``rule(condition)`` holds, in order, e.g.
    ``where(lambda c: c.faces) == ("C4",)``."""
    if not callable(rule):
        raise ValueError(f"rule = {rule!r} is invalid: must be a function of a Condition, e.g. lambda c: c.faces")
    return tuple(c.name for c in ALL if rule(c))
