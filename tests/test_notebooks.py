"""Notebook hygiene: chapters are code, stored clean (nbmake runs them in `make test`).

Exercises follow sphinx-exercise's directives (``hrc.book.booktools`` describes the convention): every
exercise is an ``{exercise}`` with a label, every solution a collapsed ``{solution}`` or a gated
``{solution-start}`` ... ``{solution-end}`` block whose code is executed cells, and chapters 02-07,
10 and 12 have "write it yourself" exercises: a stub, a check call on it, and the reference solution
that passes the same check.
"""
import ast
import json
import re
from pathlib import Path

import nbformat
import pytest

from hrc.book import booktools, exercises

CHAPTERS = sorted((Path(__file__).resolve().parents[1] / "chapters").glob("*.ipynb"))
LEGACY: set[str] = set()
"""Chapters whose solutions are still ``:::{admonition} Solution`` dropdowns in markdown (being
rewritten; drop a chapter from here once its exercises use the directives)."""
CONVERTED = [p for p in CHAPTERS if p.name not in LEGACY]
WRITE_IT_YOURSELF = ("02", "03", "04", "05", "06", "07", "10", "12")


def test_there_are_chapters():
    assert CHAPTERS and CHAPTERS[0].name == "00_overview.ipynb"


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.name for p in CHAPTERS])
def test_notebook_is_clean(path):
    nb = nbformat.read(path, as_version=nbformat.NO_CONVERT)
    assert nb.nbformat == 4
    nbformat.validate(nb)
    assert nb.metadata["kernelspec"]["name"] == "python3"
    assert re.fullmatch(r"\d\d_[a-z0-9_]+\.ipynb", path.name)
    first = nb.cells[0]
    assert first.cell_type == "markdown" and first.source.lstrip().startswith("# ")
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert not cell.outputs, f"{path.name} has outputs"
            assert cell.execution_count is None, f"{path.name} has execution counts"
            assert not re.search(r"^\s*[!%]\s*pip\b", cell.source, re.M), f"{path.name} installs packages"


@pytest.mark.parametrize("path", CHAPTERS, ids=[p.name for p in CHAPTERS])
def test_notebook_ends_with_exercises_and_summary(path):
    text = "\n".join(c.source for c in nbformat.read(path, as_version=4).cells if c.cell_type == "markdown")
    if path.name.startswith("00_"):
        assert "Exercises" in text
    assert "## Summary" in text or "## In short" in text
    if path.name in LEGACY:
        assert ":class: dropdown" in text, "solutions go in collapsed dropdowns"
    else:                                   # the directives, checked in full by the next test
        assert re.search(r"\{exercise\}", text) and re.search(r"\{solution(-start)?\} ex-", text)


def _directives(nb):
    """(cell index, directive, argument, options) of every exercise/solution directive."""
    out = []
    for i, cell in enumerate(nb.cells):
        if cell.cell_type != "markdown":
            continue
        for m in re.finditer(r"^(?:```+|:::+)\{(exercise|solution|solution-start|solution-end)\}[ \t]*(.*)\n((?::[\w-]+:.*\n)*)",
                             cell.source + "\n", re.M):
            opts = dict(re.findall(r"^:([\w-]+):[ \t]*(.*)$", m.group(3), re.M))
            out.append((i, m.group(1), m.group(2).strip(), opts))
    return out


@pytest.mark.parametrize("path", CONVERTED, ids=[p.name for p in CONVERTED])
def test_exercises_use_the_directives(path):
    """Three to six labelled exercises, each followed by exactly one collapsed solution of its own
    before the next exercise; no solution left as an admonition or as code in markdown."""
    nb = nbformat.read(path, as_version=4)
    sol_cells = set(booktools.solution_cells(nb, path.name))          # raises on a malformed block
    found = _directives(nb)
    exercises_ = [(i, o.get("label")) for i, kind, _, o in found if kind == "exercise"]
    assert 3 <= len(exercises_) <= 6, f"{len(exercises_)} exercises"
    labels = [lab for _, lab in exercises_]
    assert all(labels) and len(set(labels)) == len(labels), f"labels missing or repeated: {labels}"
    assert all(lab.startswith(f"ex-{path.name[:2]}-") for lab in labels)
    sols = [(i, arg, o) for i, kind, arg, o in found if kind in ("solution", "solution-start")]
    assert [arg for _, arg, _ in sols] == labels, "one solution per exercise, in the order of the exercises"
    for (i_ex, _), (i_sol, _, opts) in zip(exercises_, sols):
        assert i_sol > i_ex and opts.get("class") == "dropdown", f"cell {i_sol}: solution not collapsed or before its exercise"
    for k, (i_sol, _, _) in enumerate(sols[:-1]):
        assert i_sol < exercises_[k + 1][0], "a solution comes after the next exercise"
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            assert not booktools.LEGACY_SOLUTION.search(cell.source), f"cell {i}: solution as an admonition"
            if i in sol_cells:
                assert not re.search(r"^\s*(```+|~~~+)\s*(python|ipython|py)\b", cell.source, re.M), \
                    f"cell {i}: solution code in markdown; make it a code cell inside the block"
        else:
            tags = set(cell.metadata.get("tags", []))
            assert not tags & {"hide-cell", "remove-cell", "hide-input"} or i not in sol_cells, \
                f"cell {i}: solution cells are collapsed by their block, not by tags"
    assert nb.cells[-1].cell_type == "markdown" and "## Summary" in nb.cells[-1].source


def _defined(src: str) -> set[str]:
    tree = ast.parse(src)
    return {n.name for n in ast.walk(tree) if isinstance(n, ast.FunctionDef)}


def _checks(src: str) -> set[tuple[str, str]]:
    """(checker, function) of every ``exercises.check_x(fn)`` call in a cell."""
    return set(re.findall(r"\bexercises\.(check_\w+)\((\w+)\)", src))


@pytest.mark.parametrize("prefix", WRITE_IT_YOURSELF)
def test_write_it_yourself_exercises(prefix):
    """A stub (``raise NotImplementedError``) outside the solutions, a check call on it in the next
    code cell, and in the solution block a function of the same name and the same check call."""
    path = next(p for p in CHAPTERS if p.name.startswith(prefix))
    nb = nbformat.read(path, as_version=4)
    sol = set(booktools.solution_cells(nb, path.name))
    code = [(i, c.source) for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    stubs = [(i, src) for i, src in code if i not in sol and "raise NotImplementedError" in src]
    assert stubs, "no write-it-yourself exercise"
    for i, src in stubs:
        (name,) = _defined(src)
        after = [s for j, s in code if j > i and j not in sol]
        assert after and any(fn == name for _, fn in _checks(after[0])), f"cell {i}: no check call on `{name}` after the stub"
        (check,) = {c for c, fn in _checks(after[0]) if fn == name}
        assert check in exercises.__all__
        in_solution = [s for j, s in code if j > i and j in sol and name in _defined(s)]
        assert in_solution and (check, name) in _checks(in_solution[0]), f"`{name}`: no reference solution that passes {check}"


def _labels():
    found = {}
    for path in CHAPTERS:
        for cell in json.loads(path.read_text())["cells"]:
            for n in re.findall(r"\(eq-(\d+)\)", "".join(cell["source"])):
                found.setdefault(int(n), []).append(path.name)
    return found


def test_equation_labels_are_unique():
    dup = {n: where for n, where in _labels().items() if len(where) > 1}
    assert not dup, f"equations labelled twice: {dup}"


def test_every_paper_equation_is_rebuilt_and_labelled():
    # The paper numbers 23 equations; each is rebuilt in the chapter that owns it.
    assert sorted(_labels()) == list(range(1, 24))
