"""Notebook hygiene: chapters are code, stored clean (nbmake runs them in `make test`)."""
import json
import re
from pathlib import Path

import nbformat
import pytest

CHAPTERS = sorted((Path(__file__).resolve().parents[1] / "chapters").glob("*.ipynb"))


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
    assert ":class: dropdown" in text, "solutions go in collapsed dropdowns"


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
