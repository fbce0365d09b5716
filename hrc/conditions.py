"""The four experimental conditions of Section V-A, as data: the one place that says what C1..C4 mean.

Every other module asks a :class:`Condition` what to do instead of comparing condition names:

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

    name: str                   # "C1" .. "C4"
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


C1 = Condition("C1", "manual", "wheel", False, SCREEN_PROGRESS, False)
C2 = Condition("C2", "pHRI", "phri_mpc", False, SCREEN_PROGRESS, False)
C3 = Condition("C3", "pHRI + trust", "trust_mpc", True, SCREEN_TRUST, False)
C4 = Condition("C4", "pHRI + trust + emotion", "trust_mpc", True, SCREEN_TRUST, True)

ALL: tuple[Condition, ...] = (C1, C2, C3, C4)
"""The conditions in the paper's order."""
CONDITIONS: tuple[str, ...] = tuple(c.name for c in ALL)
"""Their names, ("C1", "C2", "C3", "C4"): the one definition every module imports."""
_BY_NAME = {c.name: c for c in ALL}


def get(condition) -> Condition:
    """The :class:`Condition` called ``condition`` ("C1".."C4"; a Condition is returned as is);
    ValueError naming the valid names otherwise."""
    if isinstance(condition, Condition):
        return condition
    if isinstance(condition, str) and condition in _BY_NAME:
        return _BY_NAME[condition]
    raise ValueError(f"condition = {condition!r} is invalid: must be one of {', '.join(CONDITIONS)}")


def index(condition) -> int:
    """Position of ``condition`` in :data:`CONDITIONS` (0 for C1 ... 3 for C4)."""
    return CONDITIONS.index(get(condition).name)


def where(rule: Callable[[Condition], bool]) -> tuple[str, ...]:
    """Names of the conditions for which ``rule(condition)`` holds, in order, e.g.
    ``where(lambda c: c.faces) == ("C4",)``."""
    if not callable(rule):
        raise ValueError(f"rule = {rule!r} is invalid: must be a function of a Condition, e.g. lambda c: c.faces")
    return tuple(c.name for c in ALL if rule(c))
