"""The package structure of issue 32, measured by tests/structure_measure.py: no import circle between
hrc's rooms (flat modules and packages), no private name imported from another room, and the measure
itself checked on tiny synthetic packages whose answers are known by hand."""
import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("structure_measure", Path(__file__).with_name("structure_measure.py"))
SM = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(SM)

PRIVATE_ALLOWED = {
    # (importing module, module the name comes from, name): why it stays
    ("hrc.book.bench_direct", "hrc.nmpc.direct", "_partial"):
        "the benchmark times the direct backend's partial data update, an internal on purpose",
    ("hrc.book.bench_tick", "hrc.nmpc.direct", "_TrustConic"):
        "bench_tick switches the tick's speed levers back one by one: it reaches the internals it measures",
    ("hrc.book.bench_tick", "hrc.trial.loop", "_GETTERS"):
        "bench_tick replays the log columns' getters against the loop's one-function log row",
    ("hrc.book.bench_tick", "hrc.kinematics", "_pin"):
        "bench_tick switches the tick's speed levers back one by one: it reaches the internals it measures",
    ("hrc.book.bench_tick", "hrc.emotion", "_point"):
        "bench_tick switches the tick's speed levers back one by one: it reaches the internals it measures",
    ("hrc.book.bench_tick", "hrc.emotion", "_is_unknown"):
        "bench_tick switches the tick's speed levers back one by one: it reaches the internals it measures",
    ("hrc.book.bench_tick", "hrc.emotion", "_checks"):
        "bench_tick's face lever patches the checks emotion.expression runs (the module emotion imports)",
    ("hrc.book.bench_tick", "hrc.trust", "_arr"):
        "bench_tick switches the tick's speed levers back one by one: it reaches the internals it measures",
    ("hrc.book.bench_tick", "hrc.trust", "_out"):
        "bench_tick switches the tick's speed levers back one by one: it reaches the internals it measures",
}
"""Private names the benchmarks read across rooms, each with its reason (keep this short: nothing
outside hrc/book/bench*.py belongs here)."""


@pytest.fixture(scope="module")
def measured():
    return SM.measure()


def test_no_import_circle_between_rooms(measured):
    assert measured["circles"] == [], f"import circles between hrc's rooms: {measured['circles']}"
    assert measured["back_up_arrows"] == []


def test_no_private_name_imported_from_another_room(measured):
    found = {tuple(t) for t in measured["private_across_rooms"]}
    assert not found - set(PRIVATE_ALLOWED), sorted(found - set(PRIVATE_ALLOWED))
    assert all(imp.startswith("hrc.book.bench") for imp, _, _ in PRIVATE_ALLOWED)


def test_the_allowances_are_still_needed(measured):
    """An allowance whose import has gone is removed from the list (it must not outlive its reason)."""
    found = {tuple(t) for t in measured["private_across_rooms"]}
    assert set(PRIVATE_ALLOWED) <= found, sorted(set(PRIVATE_ALLOWED) - found)


def test_the_rooms_are_the_layout():
    """What the measure calls rooms is what one sees in hrc/: the packages and the flat modules."""
    root = SM.ROOT / "hrc"
    seen = {f"hrc.{p.stem}" for p in root.glob("*.py") if p.name != "__init__.py"}
    seen |= {f"hrc.{p.name}" for p in root.iterdir() if (p / "__init__.py").is_file()}
    assert SM.measure()["rooms"] == len(seen)


# --------------------------------------------------------------------------- the measure, by hand
def _pkg(files):
    return SM.measure(files={name: text for name, text in files.items()})


def test_a_synthetic_circle_is_found():
    """a -> b (module level) and b -> a (inside a function): one circle, the deferred arrow runs back up."""
    got = _pkg({"hrc": "", "hrc.a": "from hrc import b\n", "hrc.b": "def f():\n    from hrc import a\n",
                "hrc.c": "import hrc.a\n"})
    assert got["rooms"] == 3 and got["arrows"] == 3
    assert got["circles"] == [["hrc.a", "hrc.b"]]
    assert got["back_up_arrows"] == [("hrc.b", "hrc.a")]
    assert got["floors"] == 3                         # c on a on b
    assert got["imports_in_functions"] == 1


def test_a_circle_inside_a_package_is_no_circle_between_rooms():
    got = _pkg({"hrc": "", "hrc.p": "", "hrc.p.x": "from . import y\n", "hrc.p.y": "from .x import Z\n",
                "hrc.q": "from hrc.p.x import W\n"})
    assert got["rooms"] == 2 and got["arrows"] == 1 and got["circles"] == []
    assert got["module_circles"] == [["hrc.p.x", "hrc.p.y"]]


def test_a_synthetic_private_import_is_found():
    """``from hrc.p.x import _secret`` from another room counts; ``x._other`` on an imported module too;
    the same inside the package counts across modules only."""
    got = _pkg({"hrc": "", "hrc.p": "", "hrc.p.x": "_secret = 1\n_other = 2\n",
                "hrc.p.y": "from .x import _secret\n",
                "hrc.q": "from hrc.p.x import _secret\nfrom hrc.p import x\nprint(x._other, x.__name__)\n"})
    assert sorted(got["private_across_rooms"]) == [("hrc.q", "hrc.p.x", "_other"), ("hrc.q", "hrc.p.x", "_secret")]
    assert len(got["private_across_modules"]) == 3


def test_relative_imports_resolve_like_python():
    got = _pkg({"hrc": "", "hrc.p": "", "hrc.p.x": "from .. import q\nfrom ..q import f\n", "hrc.q": "def f(): pass\n"})
    assert got["module_arrow_list"] == [["hrc.p.x", "hrc.q", True]]
    assert got["arrows"] == 1
