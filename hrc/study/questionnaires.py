"""The three questionnaires of Section V-B as data: NASA-TLX (raw), the trust scale of Jian et al.
and IBM's CSUQ satisfaction items, each with its items, scale, reversed items and scoring.

What answers them is the response model (``hrc.study.response``); this module only says what an
instrument is and how its answers are scored.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Instrument:
    """A questionnaire: ``n_items`` answers on ``lo..hi`` in steps of ``step``; ``reverse`` lists
    the 1-based items scored reversed (lo + hi - x); the score is the mean of the scored items."""

    name: str
    column: str
    n_items: int
    lo: float
    hi: float
    step: float
    reverse: tuple = ()
    items: tuple = ()
    note: str = ""

    def __post_init__(self):
        from .. import _checks

        _checks.integer(self.n_items, f"Instrument {self.name!r}: n_items", 1)
        lo, hi = _checks.number(self.lo, f"Instrument {self.name!r}: lo"), _checks.number(self.hi, f"Instrument {self.name!r}: hi")
        if not hi > lo:
            raise ValueError(f"Instrument {self.name!r}: hi = {self.hi!r} is invalid: must be > lo = {self.lo!r}")
        _checks.in_range(self.step, f"Instrument {self.name!r}: step", 1e-12, hi - lo)
        if any(isinstance(r, bool) or not isinstance(r, int) or not 1 <= r <= self.n_items for r in self.reverse):
            raise ValueError(f"Instrument {self.name!r}: reverse = {self.reverse!r} is invalid: must list items "
                             f"1 .. {self.n_items}")

    def score(self, answers) -> np.ndarray:
        """Score answers of shape (..., n_items); checks range and grid."""
        a = np.asarray(answers, float)
        if a.ndim == 0 or a.shape[-1] != self.n_items:
            raise ValueError(f"answers for {self.name} must have {self.n_items} items in the last axis, got {a.shape}")
        if not np.isfinite(a).all() or a.min() < self.lo or a.max() > self.hi:
            raise ValueError(f"answers for {self.name} must be finite and lie in [{self.lo}, {self.hi}]")
        if not np.allclose((a - self.lo) / self.step, np.rint((a - self.lo) / self.step)):
            raise ValueError(f"answers for {self.name} must lie on the grid {self.lo}, {self.lo + self.step}, ...")
        a = a.copy()
        if self.reverse:
            idx = np.array(self.reverse) - 1
            a[..., idx] = self.lo + self.hi - a[..., idx]
        return a.mean(axis=-1)


QUESTIONNAIRES = {
    "workload": Instrument(
        "NASA-TLX (raw)", "workload_tlx", 6, 0, 100, 5, (),
        ("mental demand", "physical demand", "temporal demand", "performance", "effort", "frustration"),
        "Hart & Staveland (1988). Six subscales on 21 marks, 0-100 in steps of 5; 'performance' is anchored "
        "good (0) to poor (100), so no item is reversed. Raw TLX = unweighted mean of the six (the weighted "
        "TLX multiplies each by its tally in 15 pairwise comparisons; the paper does not say which it used). "
        "The paper's '5-100' is the same scale with its lowest mark counted as 5."),
    "trust": Instrument(
        "Trust in automation (Jian et al. 2000)", "trust_jian", 12, 1, 7, 1, (1, 2, 3, 4, 5),
        ("deceptive", "underhanded", "suspicious of intent", "wary", "harmful outcome", "confident",
         "provides security", "has integrity", "dependable", "reliable", "can trust", "familiar"),
        "12 items on 1-7; items 1-5 are distrust items and are reverse-scored (8 - x); score = mean of 12."),
    "usability": Instrument(
        "IBM CSUQ satisfaction (Lewis 1995)", "usability_ibm", 19, 1, 7, 1, (),
        tuple(f"item {i}" for i in range(1, 20)),
        "19 items on 1-7, anchored here 1 = strongly disagree ... 7 = strongly agree (Lewis' original runs "
        "the other way; the paper's means rise with usability); score = mean of 19."),
}
