"""The faults injected into a trial (reliability tests, ``hrc.trial.loop.run_trial(faults=...)``): all off
by default. A module of its own so that the blocks that read them (:class:`hrc.trial.tracking.HandTracker`:
motion-capture faults; the speed sources: forced MPC failures) need not import the loop.
"""
from __future__ import annotations

from dataclasses import dataclass

from .. import baxter

__all__ = ["Faults"]


@dataclass(frozen=True)
class Faults:
    """Faults injected into a trial (reliability tests). All off by default."""

    dropout: float = 0.0            # extra fraction of motion-capture frames lost
    blackout: tuple | None = None   # (t_start, duration) with no motion capture at all
    outlier_rate: float = 0.0       # fraction of frames displaced by ``outlier_size``
    outlier_size: float = 1.0       # m
    nan_rate: float = 0.0           # fraction of frames delivered as NaN
    T0: float | None = None         # start trust (e.g. below T_min: infeasible hard constraint)
    mpc_fail_rate: float = 0.0      # fraction of MPC solves forced to fail
    qdot_scale: float = 1.0         # scales the CLIK command (beyond the limits when large)

    def __post_init__(self) -> None:
        def number(name, val, ok, rule):
            return baxter.check_number(val, f"Faults.{name}", rule, ok)

        for name in ("dropout", "outlier_rate", "nan_rate", "mpc_fail_rate"):
            number(name, getattr(self, name), lambda x: 0.0 <= x <= 1.0, "must lie in [0, 1]")
        number("qdot_scale", self.qdot_scale, lambda x: x >= 0, "must be finite and >= 0")
        number("outlier_size", self.outlier_size, lambda x: x >= 0, "must be finite and >= 0 (m)")
        if self.T0 is not None:
            number("T0", self.T0, lambda x: 0.0 <= x <= 1.0, "must lie in [0, 1] (a trust value) or be None")
        if self.blackout is not None:
            b = self.blackout
            if isinstance(b, (str, bytes, dict)) or not (hasattr(b, "__len__") and len(b) == 2):
                raise ValueError(f"Faults.blackout = {b!r} is invalid: must be (t_start, duration >= 0)")
            b = (number("blackout", b[0], lambda x: x >= 0, "must be (t_start >= 0, duration >= 0)"),
                 number("blackout", b[1], lambda x: x >= 0, "must be (t_start >= 0, duration >= 0)"))
            if not isinstance(self.blackout, tuple):      # a list or array: kept as the tuple it means
                object.__setattr__(self, "blackout", b)
