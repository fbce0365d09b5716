"""The user study (§V-A/B, §VI): its design and run (`design`), the questionnaires and the response
model (`questionnaires`, `response`), its calibration (`calibration`), the power and the
scoreboard (`power`), kept trials (`resume`), reproducibility across machines
(`reproducibility`) and whether the trust constraint acts (`constraint_effect`).

The package imports its submodules lazily (PEP 562): ``hrc.study.NAME`` and ``from hrc.study import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/study.py`` (now ``study/design.py``) stay importable
from the package.
"""
from .._lazy import attach

_SUBMODULES = ('calibration', 'constraint_effect', 'design', 'power', 'questionnaires',
               'reproducibility', 'response', 'resume', 'sensitivity')
_EXPORTS = {
    "ASSETS": "design", "CONDITIONS": "design", "DEFAULT": "design", "FIXED_PATH": "design",
    "MIN_TRAINING_REPORTS": "design", "N_TRAINING": "design", "ORDERS": "design", "POLL_S": "design",
    "Params": "design", "REFIT_COMMAND": "design", "ResponseModel": "design", "STUDY_PATH": "design",
    "Stopped": "design", "TRAINING_BOUNDS": "design", "TRAINING_CONDITION": "design",
    "TRAINING_FAMILIAR": "design", "TrainingMPC": "design", "answer_questionnaires": "design",
    "condition_orders": "design", "expected_practice": "design", "load_default_study": "design",
    "load_fixed_order_study": "design", "load_model": "design", "order_bias": "design",
    "population_robustness": "design", "practice_by_block": "design", "practice_effect": "design",
    "run_study": "design", "synthetic_training": "design", "training": "design", "training_block": "design",
    "training_caps": "design", "training_record": "design", "trial_setup": "design",
    "williams_square": "design",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
