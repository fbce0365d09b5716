"""The structure of ``hrc`` measured (issue 32): rooms, arrows, floors, circles, private names.

    .venv/bin/python tests/structure_measure.py            # the measures of this checkout, as text
    .venv/bin/python tests/structure_measure.py --json     # the same as JSON
    .venv/bin/python tests/structure_measure.py --arrows   # also list the circles, back-up arrows, private imports
    .venv/bin/python tests/structure_measure.py --floors   # the rooms floor by floor (ARCHITECTURE.md's drawing)

Definitions (what the numbers count; read statically with ``ast``, nothing is imported):

- a **room** is what one sees browsing ``hrc/``: a flat module (``hrc/trust.py``) or a package
  (``hrc/trial/``, ``hrc/figures/``); ``hrc/__init__.py`` is the house, not a room.
- an **arrow** is "room A imports room B" (A != B), from any import statement anywhere in A's files
  (module level, inside a function or under ``TYPE_CHECKING``); counted once per pair of rooms.
- a **circle** is a strongly connected set of two or more rooms; the count is of such sets.
- **floors**: the arrows without the back-up ones form a DAG; a room's floor is the longest path from
  it down to a room that imports no other room (floor 0). The **back-up arrows** are the fewest this
  rule removes to break the circles: arrows backed by a module-level import are kept first, in
  sorted order, then the deferred ones (inside functions), each kept unless it closes a circle.
- a **private import across rooms**: ``from hrc.x import _name`` or ``x._name`` on an imported hrc
  module, where the name's room is not the importer's room (counted per importing file and name);
  ``across modules`` counts the same between files (rooms or not).
- **imports inside functions**: import statements (of anything) inside a ``def``.
- **modules over 450 lines**: files of ``hrc/`` with more than 450 newlines.

The same numbers on the module level (every file a node) are given as ``modules``, ``module_arrows``
and ``module_circles``.
"""
from __future__ import annotations

import ast
import json
import sys
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LONG = 450


def module_files(pkg: Path) -> dict[str, Path]:
    """Dotted module name -> file, for every ``.py`` under the package folder ``pkg`` (``hrc/``)."""
    out = {}
    for f in sorted(pkg.rglob("*.py")):
        if "__pycache__" in f.parts:
            continue
        parts = list(f.relative_to(pkg.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = f
    return out


def room_of(module: str) -> str | None:
    """``hrc.trial.loop`` -> ``hrc.trial``; ``hrc.trust`` -> ``hrc.trust``; ``hrc`` (the house) -> None."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) >= 2 else None


class _Imports(ast.NodeVisitor):
    """Every import of an hrc module in one file: (target module, names, deferred?) and private uses."""

    def __init__(self, me: str, is_package: bool, known: set[str]):
        self.me, self.known, self.depth = me, known, 0
        self.package = me if is_package else me.rsplit(".", 1)[0]
        self.found: list[tuple[str, bool]] = []          # (module imported, inside a function?)
        self.private: list[tuple[str, str]] = []          # (module the name comes from, name)
        self.aliases: dict[str, str] = {}                 # local name -> hrc module
        self.in_functions = 0

    def _resolve(self, name: str) -> str | None:
        """The longest known module that ``name`` (dotted) starts with."""
        parts = name.split(".")
        for n in range(len(parts), 0, -1):
            cand = ".".join(parts[:n])
            if cand in self.known:
                return cand
        return None

    def visit_FunctionDef(self, node):
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_Import(self, node):
        if self.depth:
            self.in_functions += 1
        for a in node.names:
            mod = self._resolve(a.name)
            if mod:
                self.found.append((mod, self.depth > 0))
                if a.asname:
                    self.aliases[a.asname] = mod

    def visit_ImportFrom(self, node):
        if self.depth:
            self.in_functions += 1
        if node.level:
            base = self.package.split(".")
            base = base[:len(base) - node.level + 1]
            src = ".".join(base + ([node.module] if node.module else []))
        else:
            src = node.module or ""
        if not (src == "hrc" or src.startswith("hrc.")):
            return
        for a in node.names:
            sub = self._resolve(f"{src}.{a.name}")
            if sub == f"{src}.{a.name}":                    # a module imported by name
                self.found.append((sub, self.depth > 0))
                self.aliases[a.asname or a.name] = sub
            else:
                mod = self._resolve(src)
                if mod:
                    self.found.append((mod, self.depth > 0))
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        self.private.append((mod, a.name))

    def visit_Attribute(self, node):
        if (isinstance(node.value, ast.Name) and node.value.id in self.aliases
                and node.attr.startswith("_") and not node.attr.startswith("__")):
            self.private.append((self.aliases[node.value.id], node.attr))
        self.generic_visit(node)


def _sccs(nodes, edges) -> list[set[str]]:
    """Tarjan's strongly connected components (iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    succ = defaultdict(list)
    for a, b in sorted(edges):
        succ[a].append(b)
    for root in sorted(nodes):
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(succ[w])))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    out.append(comp)
    return out


def _reaches(succ, a, b) -> bool:
    seen, todo = {a}, [a]
    while todo:
        v = todo.pop()
        if v == b:
            return True
        for w in succ[v]:
            if w not in seen:
                seen.add(w)
                todo.append(w)
    return False


def layering(nodes, arrows: dict[tuple[str, str], bool]) -> tuple[dict[str, int], list[tuple[str, str]]]:
    """Floors and back-up arrows. ``arrows`` maps (a, b) to True when a module-level import backs it."""
    succ = defaultdict(set)
    back = []
    order = sorted(arrows, key=lambda e: (not arrows[e], e))   # module-level first, then deferred
    for a, b in order:
        if _reaches(succ, b, a):
            back.append((a, b))
        else:
            succ[a].add(b)
    floor: dict[str, int] = {}

    def depth(v, trail=()):
        if v not in floor:
            floor[v] = 1 + max((depth(w) for w in succ[v]), default=-1)
        return floor[v]

    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))
    for v in sorted(nodes):
        depth(v)
    return floor, sorted(back)


def graph_measures(nodes: set[str], arrows: dict[tuple[str, str], bool]) -> dict:
    circles = [sorted(c) for c in _sccs(nodes, arrows) if len(c) > 1]
    floor, back = layering(nodes, arrows)
    return {"nodes": len(nodes), "arrows": len(arrows), "floors": 1 + max(floor.values(), default=-1),
            "circles": sorted(circles), "back_up": back}


def measure(pkg: Path | None = None, files: dict[str, str] | None = None) -> dict:
    """Every measure of the package folder ``pkg`` (default: this checkout's ``hrc/``), or of ``files``
    (dotted module name -> source text; ``hrc.a.__init__`` style names are not used: a package is
    given under its own name with ``is_package`` implied by having submodules)."""
    if files is None:
        pkg = pkg or ROOT / "hrc"
        paths = module_files(pkg)
        files = {m: p.read_text(encoding="utf-8") for m, p in paths.items()}
        packages = {m for m, p in paths.items() if p.name == "__init__.py"}
    else:
        packages = {m for m in files if any(o.startswith(m + ".") for o in files)}
    known = set(files)
    mod_arrows: dict[tuple[str, str], bool] = {}
    room_arrows: dict[tuple[str, str], bool] = {}
    private_modules, private_rooms = [], []
    in_functions, long_modules = 0, []
    for me, text in sorted(files.items()):
        v = _Imports(me, me in packages, known)
        v.visit(ast.parse(text))
        in_functions += v.in_functions
        if text.count("\n") > LONG:
            long_modules.append((me, text.count("\n")))
        for target, deferred in v.found:
            if target == me:
                continue
            key = (me, target)
            mod_arrows[key] = mod_arrows.get(key, False) or not deferred
            ra, rb = room_of(me), room_of(target)
            if ra and rb and ra != rb:
                room_arrows[(ra, rb)] = room_arrows.get((ra, rb), False) or not deferred
        for src, name in sorted(set(v.private)):
            if src != me:
                private_modules.append((me, src, name))
                if room_of(src) != room_of(me):
                    private_rooms.append((me, src, name))
    rooms = {room_of(m) for m in files if room_of(m)}
    mods = {m for m in files if m != "hrc"}
    mod_arrows = {k: v for k, v in mod_arrows.items() if "hrc" not in k}
    r = graph_measures(rooms, room_arrows)
    room_floor, _ = layering(rooms, room_arrows)
    m = graph_measures(mods, mod_arrows)
    return {"rooms": r["nodes"], "arrows": r["arrows"], "floors": r["floors"],
            "circles": r["circles"], "back_up_arrows": r["back_up"],
            "private_across_rooms": private_rooms, "private_across_modules": private_modules,
            "imports_in_functions": in_functions, "modules_over_450_lines": long_modules,
            "modules": m["nodes"], "module_arrows": m["arrows"], "module_circles": m["circles"],
            "module_back_up_arrows": m["back_up"],
            "module_arrow_list": sorted([a, b, level] for (a, b), level in mod_arrows.items()),
            "room_floors": dict(sorted(room_floor.items()))}


def summary(res: dict) -> str:
    return "\n".join([
        f"rooms {res['rooms']} on {res['floors']} floors, {res['arrows']} arrows, "
        f"{len(res['back_up_arrows'])} running back up, {len(res['circles'])} circles",
        f"modules {res['modules']}, {res['module_arrows']} arrows between them, "
        f"{len(res['module_back_up_arrows'])} back up, {len(res['module_circles'])} circles",
        f"private names imported across modules {len(res['private_across_modules'])}, "
        f"across rooms {len(res['private_across_rooms'])}",
        f"imports inside functions {res['imports_in_functions']}",
        f"modules over {LONG} lines {len(res['modules_over_450_lines'])}",
    ])


def main(argv: list[str]) -> int:
    res = measure()
    if "--json" in argv:
        print(json.dumps(res, indent=1))
        return 0
    print(summary(res))
    if "--floors" in argv:
        by: dict[int, list[str]] = defaultdict(list)
        for room, f in res["room_floors"].items():
            by[f].append(room.removeprefix("hrc."))
        for f in sorted(by, reverse=True):
            print(f"  floor {f:2d}: {'  '.join(sorted(by[f]))}")
    if "--arrows" in argv:
        for key in ("circles", "back_up_arrows", "module_circles", "module_back_up_arrows",
                    "private_across_rooms", "private_across_modules", "modules_over_450_lines"):
            print(f"\n{key}:")
            for item in res[key]:
                print("  ", item)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
