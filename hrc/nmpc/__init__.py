"""The two MPCs, eqs. (15) and (23): the cvxpy problems and backend choice (`problems`), the model of
the future (`model`), the shared fallback (`fallback`), the direct backends (`direct`), the
nonlinear reference solves (`reference`) and the do-mpc peers (`peers`).

The package imports its submodules lazily (PEP 562): ``hrc.nmpc.NAME`` and ``from hrc.nmpc import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/nmpc.py`` (now ``nmpc/problems.py``) stay importable
from the package.
"""
from .._lazy import attach

_SUBMODULES = ('direct', 'fallback', 'model', 'peers', 'problems', 'reference')
_EXPORTS = {
    "DEFAULT": "problems", "ForcedFailure": "problems", "MAX_TOY_STEPS": "problems", "MPCResult": "problems",
    "PHRIMPC": "problems", "Params": "problems", "SOLVERS": "problems", "TrustMPC": "problems",
    "closed_loop_toy": "problems", "compare_with_nonlinear": "problems", "gain_vector": "problems",
    "held_P_R": "problems", "human_progress_toy": "problems", "nonlinear_trust_solve": "problems",
    "progress_gain": "problems", "sample_trust_states": "problems", "trust_cost": "problems",
    "trust_rollout": "problems",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
