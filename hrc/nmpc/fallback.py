"""What an MPC solve returns, and the safe fallback both controllers of :mod:`hrc.nmpc.problems` share.

A failed solve (an exception, NaN, or any status but optimal / optimal_inaccurate, the latter
being Clarabel's reduced-tolerance solution) never returns NaN: the controller falls back to its
previous plan shifted by one step (or to ``v = 0`` if there is none) and reports ``fallback=True``
with the solver's status.  ``fail_next`` forces one such failure (for tests of the loop).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

__all__ = ["MPCResult", "ForcedFailure"]


@dataclass(frozen=True)
class MPCResult:
    """One MPC solve: first input ``v``, all ``N`` inputs ``plan``, the solver ``status``,
    wall ``solve_time`` in seconds, whether the result is a ``fallback``, the trust ``slack``
    (0 for eq. (15)) and, for eq. (23), the ``predicted`` trajectories of the model."""

    v: float
    plan: np.ndarray
    status: str
    solve_time: float
    fallback: bool
    slack: float = 0.0
    predicted: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.status, str):
            raise ValueError(f"MPCResult: status = {self.status!r} is invalid: must be the solver's status, a str "
                             "(e.g. 'optimal')")
        if not isinstance(self.fallback, (bool, np.bool_)):
            raise ValueError(f"MPCResult: fallback = {self.fallback!r} is invalid: must be True or False")


# solver statuses accepted as a solution: Clarabel says "AlmostSolved" (cvxpy: optimal_inaccurate)
# when only its reduced tolerances (~5e-5) are met, still far inside what the loop needs
_OK = ("optimal", "optimal_inaccurate")


class ForcedFailure(RuntimeError):
    """Raised inside a solve when ``fail_next`` is set (a test hook)."""


class _Fallback:
    """Shared bookkeeping: previous plan, forced failures, fallback results."""

    def __init__(self, N: int, v_bar: float) -> None:
        self.N, self.v_bar = N, v_bar
        self.fail_next: bool | BaseException = False
        self._plan: np.ndarray | None = None
        self.n_fallbacks = 0

    def reset(self) -> None:
        """Forget the previous plan (start of a trial)."""
        self._plan = None

    def _check_forced(self) -> None:
        forced, self.fail_next = self.fail_next, False
        if isinstance(forced, BaseException):
            raise forced
        if forced:
            raise ForcedFailure("forced failure (fail_next)")

    def _accept(self, plan) -> np.ndarray | None:
        if plan is None:
            return None
        plan = np.asarray(plan, dtype=float).reshape(-1)
        if plan.shape != (self.N,) or not np.isfinite(plan).all():
            return None
        return np.clip(plan, 0.0, self.v_bar)

    def _fallback(self, status: str, t0: float) -> MPCResult:
        self.n_fallbacks += 1
        prev = self._accept(self._plan)
        if prev is None:
            plan = np.zeros(self.N)
        else:
            plan = np.concatenate([prev[1:], prev[-1:]])
        self._plan = plan
        return MPCResult(float(plan[0]), plan.copy(), status, time.perf_counter() - t0, True, 0.0)

    def finish(self, status: str, plan, t0: float) -> tuple[np.ndarray | None, MPCResult | None]:
        """After a solve that raised nothing: (the accepted plan, None), kept as the previous plan,
        or (None, the fallback result) when the status or the plan is not a solution."""
        plan = self._accept(plan)
        if status not in _OK or plan is None:
            return None, self._fallback(str(status) if plan is not None else f"{status} (no finite solution)", t0)
        self._plan = plan
        return plan, None


class _FallbackAPI:
    """The fallback hooks both MPCs share: ``fail_next`` (force a failure), ``n_fallbacks``, ``reset``."""

    @property
    def fail_next(self):
        return self._fb.fail_next

    @fail_next.setter
    def fail_next(self, value) -> None:
        self._fb.fail_next = value

    @property
    def n_fallbacks(self) -> int:
        return self._fb.n_fallbacks

    def reset(self) -> None:
        self._fb.reset()
