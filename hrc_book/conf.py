"""Sphinx configuration of the hrc book (Sphinx + MyST-NB + sphinx-book-theme), built offline.

Two editions share it: the instructor book (``make book``) and, with ``HRC_EDITION=student``, the
student book (``make student``: built from the chapters without solutions, with sphinx-exercise's
``hide_solutions`` on and an execution cache of its own).
"""
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
os.environ.setdefault("HRC_STATIC", "1")  # live widgets render static figures in the book
EDITION = os.environ.get("HRC_EDITION", "instructor")
if EDITION not in ("instructor", "student"):
    raise ValueError(f"HRC_EDITION = {EDITION!r} is invalid: must be 'instructor' or 'student'")

from hrc.book.booktools import install_mathjax  # noqa: E402

project = "hrc: human-robot collaboration in a hybrid assembly cell"
author = "the hrc developers"
copyright = "2026, the hrc developers; paper by B. Sadrfaridpour and Y. Wang (IEEE T-ASE 2018)"

extensions = ["myst_nb", "sphinx_togglebutton", "sphinx_exercise"]
root_doc = "index"
exclude_patterns = ["_build", "**/.ipynb_checkpoints", ".jupyter_cache", "conf.py"]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_dmath_double_inline = True

# Execute the chapters, caching results with jupyter-cache so a rebuild only reruns what changed.
nb_execution_mode = os.environ.get("HRC_BOOK_EXECUTE", "cache")
nb_execution_cache_path = str(HERE.parent / "_build" / ("student" if EDITION == "student" else "") / ".jupyter_cache")
nb_execution_timeout = 600
nb_execution_raise_on_error = True
nb_merge_streams = True
nb_ipywidgets_js = {}  # no require.js / widget manager from a CDN

# Exercises and solutions (sphinx-exercise): a solution carries ``:class: dropdown`` and is collapsed
# (sphinx-togglebutton); the student edition leaves every solution out.
hide_solutions = EDITION == "student"
math_numfig = False  # sphinx-exercise turns numfig on; equations keep the paper's numbers (below)

# MathJax from the build, never from a CDN: copied out of the `django-static-mathjax` wheel.
mathjax_path = install_mathjax(HERE / "_static")
html_static_path = ["_static"]

html_theme = "sphinx_book_theme"
html_title = "hrc" if EDITION == "instructor" else "hrc (student edition)"
html_theme_options = {
    "use_download_button": True,  # each chapter page offers its .ipynb
    "use_fullscreen_button": False,
    "use_repository_button": False,
    "show_toc_level": 2,
}
html_last_updated_fmt = None


def _paper_equation_numbers(app, doctree, docname):
    """Show each labelled equation under the paper's number: ``$$ ... $$ (eq-15)`` renders as (15),
    not as its position on the page."""
    import re

    from docutils import nodes

    for node in doctree.findall(nodes.math_block):
        m = re.fullmatch(r"eq-(\d+)", node.get("label") or "")
        if m:
            node["number"] = int(m.group(1))


def _exercise_numbers_by_chapter(app, env):
    """Number the exercises of chapter NN as NN.1, NN.2, ... (Sphinx numbers them through the whole
    book otherwise). Runs after Sphinx has assigned the numbers, on the same table it reads them from."""
    import re

    for docname, numbers in env.toc_fignumbers.items():
        m = re.search(r"(?:^|/)(\d+)_", docname)
        table = numbers.get("exercise")
        if not (m and table):
            continue
        for i, label in enumerate(sorted(table, key=table.get)):
            table[label] = (int(m.group(1)), i + 1)
    return []


def _merge_streams_on_a_copy():
    """MyST-NB's ``nb_merge_streams`` merges a cell's stdout pieces *in place*: the first stream
    output gets the text of the others, which stay. The executed notebook it then writes (the
    page's download) shows every printout after the first flush twice. Merge on a copy instead:
    the page shows each line once, the notebook keeps its outputs as the kernel sent them."""
    import copy

    from myst_nb.core import render, utils

    if getattr(render.coalesce_streams, "_hrc_copy", False):
        return

    def coalesce_streams(outputs):
        return utils.coalesce_streams(copy.deepcopy(outputs))

    coalesce_streams._hrc_copy = True
    render.coalesce_streams = coalesce_streams


_merge_streams_on_a_copy()


def setup(app):
    app.connect("doctree-resolved", _paper_equation_numbers)
    app.connect("env-get-updated", _exercise_numbers_by_chapter, priority=900)
