"""The 3D scene (Figs. 7, 9): the meshcat `CellScene` and a trial's replay (`cell_scene`), the
meshcat plumbing (`viewer`), COLLADA reading (`meshes`).

The package imports its submodules lazily (PEP 562): ``hrc.scene.NAME`` and ``from hrc.scene import NAME``
load the submodule that defines NAME on first use, so importing one submodule does not import the
others (and no submodule waits for this file).
Today's public names of the former flat ``hrc/scene.py`` (now ``scene/cell_scene.py``) stay importable
from the package.
"""
from .._lazy import attach

_SUBMODULES = ('cell_scene', 'meshes', 'viewer')
_EXPORTS = {
    "CellScene": "cell_scene", "DEFAULT": "cell_scene", "EXPRESSIONS": "cell_scene",
    "FACE_WIDTH": "cell_scene", "FLOOR_Z": "cell_scene", "HAND_RADIUS": "cell_scene",
    "LocalServer": "cell_scene", "MAX_FPS": "cell_scene", "OfflineWindow": "cell_scene",
    "PART_SIZE": "cell_scene", "PATH_COLORS": "cell_scene", "Params": "cell_scene", "Q_COLUMNS": "cell_scene",
    "check_log": "cell_scene", "decimate_log": "cell_scene", "export_trial_html": "cell_scene",
    "hex_color": "cell_scene", "mesh_parts": "cell_scene", "record_trial": "cell_scene",
    "start_server": "cell_scene", "synthetic_log": "cell_scene",
}
"""Public name -> the submodule that provides it."""
__all__ = sorted(_EXPORTS)

__getattr__, __dir__ = attach(__name__, _SUBMODULES, _EXPORTS)
