"""hrc: a teaching and reproduction package for Sadrfaridpour & Wang (2018),
"Collaborative Assembly in Hybrid Manufacturing Cells: An Integrated Framework for
Human-Robot Interaction", IEEE T-ASE 15(3).

Modules are named after the paper's ideas; see DESIGN.md and the book's chapters.
"""
__version__ = "0.1.0"

import os as _os

# hrc draws with matplotlib and meshcat; dm-control's OpenGL renderer is off unless the user
# picks one (MUJOCO_GL=egl/osmesa/glfw), which also silences GLFW's "no DISPLAY" warning.
_os.environ.setdefault("MUJOCO_GL", "disable")
