"""hrc: a teaching and reproduction package for Sadrfaridpour & Wang (2018),
"Collaborative Assembly in Hybrid Manufacturing Cells: An Integrated Framework for
Human-Robot Interaction", IEEE T-ASE 15(3).

Modules are named after the paper's ideas; see DESIGN.md and the book's chapters.
"""
__version__ = "0.1.0"
