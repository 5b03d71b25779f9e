"""The packages' dependencies run one way, read from the import statements themselves (ast).

- simlink uses only mission's ``core``, ``mavlink``, ``scenario`` and ``timing``, and
  ``plots.states`` (the states figure both draw);
- mission uses simlink only from ``mission.fly.session`` (the in-process simulator of ``fly()``
  and ``mission fly --sim``), and the known exceptions below (none left), which may only shrink;
- no two modules import each other, directly or round a longer loop (every import counts:
  module level, inside functions and under ``TYPE_CHECKING``);
- the folders form no loop either: mission's ``core`` <- ``scenario`` <- ... <- ``cli``,
  simlink's ``airframe`` <- ``control`` <- ``vehicle`` <- ``autopilot`` <- ``mavlink`` <-
  ``harness`` <- ``cli``.

A failure names the importing module, the module it imports and the line.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("mission", "simlink")

SIMLINK_MAY_USE = ("mission.core", "mission.mavlink", "mission.scenario", "mission.timing",
                   "mission.plots.states")
MISSION_SIM_PATH = ("mission.fly.session",)
#: mission -> simlink imports outside the --sim path still to remove (the flight report's states
#: figure was simlink's until it moved to mission.plots.states: none left).
KNOWN_EXCEPTIONS: frozenset[tuple[str, str]] = frozenset()


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    imported: str  # dotted name of the module (or package) imported
    where: str  # path:line

    def __str__(self) -> str:
        return f"{self.where}: {self.importer} imports {self.imported}"


def module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(root: Path, packages: tuple[str, ...] = PACKAGES) -> list[Import]:
    """Every absolute import of one of ``packages`` in the modules of ``packages`` under
    ``root``; ``from pkg import name`` counts as importing ``pkg.name`` when that is a module."""
    files = sorted(p for pkg in packages for p in (root / pkg).rglob("*.py"))
    names = {module_name(root, p) for p in files}
    out: list[Import] = []
    for path in files:
        me = module_name(root, path)
        rel = path.relative_to(root).as_posix()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=rel)):
            found: list[str] = []
            if isinstance(node, ast.Import):
                found = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                found = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in names
                         else node.module for a in node.names]
            for name in found:
                if name.split(".")[0] in packages and name != me:
                    out.append(Import(me, name, f"{rel}:{node.lineno}"))
    return out


def _within(name: str, prefixes: tuple[str, ...]) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def wrong_way(found: list[Import]) -> list[Import]:
    """The imports that break the package rules (known exceptions excepted)."""
    bad = []
    for imp in found:
        src, dst = imp.importer.split(".")[0], imp.imported.split(".")[0]
        simlink_to_mission = (src == "simlink" and dst == "mission"
                              and not _within(imp.imported, SIMLINK_MAY_USE))
        mission_to_simlink = (src == "mission" and dst == "simlink"
                              and not _within(imp.importer, MISSION_SIM_PATH)
                              and (imp.importer, imp.imported) not in KNOWN_EXCEPTIONS)
        if simlink_to_mission or mission_to_simlink:
            bad.append(imp)
    return bad


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def _graph(found: list[Import], key=lambda m: m) -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {}
    for imp in found:
        a, b = key(imp.importer), key(imp.imported)
        if a != b:
            edges.setdefault(a, set()).add(b)
    return edges


def _folder(name: str) -> str:
    return ".".join(name.split(".")[:2])


def _explain(comp: list[str], found: list[Import], key=lambda m: m) -> str:
    members = set(comp)
    lines = [str(i) for i in found
             if key(i.importer) in members and key(i.imported) in members
             and key(i.importer) != key(i.imported)]
    return " <-> ".join(comp) + ":\n  " + "\n  ".join(lines)


FOUND = imports(ROOT)


def test_the_scan_sees_both_packages_and_their_cross_imports():
    importers = {i.importer.split(".")[0] for i in FOUND}
    assert importers == {"mission", "simlink"}
    assert any(i.importer.startswith("simlink") and i.imported.startswith("mission.core")
               for i in FOUND)
    assert any(_within(i.importer, MISSION_SIM_PATH) and i.imported.startswith("simlink")
               for i in FOUND), "the --sim path no longer imports simlink: update this test"


def test_dependencies_run_one_way():
    bad = wrong_way(FOUND)
    assert not bad, ("imports in the wrong direction (simlink may use mission's "
                     f"{', '.join(SIMLINK_MAY_USE)}; mission uses simlink only from "
                     f"{', '.join(MISSION_SIM_PATH)}):\n" + "\n".join(map(str, bad)))


def test_known_exceptions_are_still_needed():
    pairs = {(i.importer, i.imported) for i in FOUND}
    stale = sorted(KNOWN_EXCEPTIONS - pairs)
    assert not stale, f"no longer imported: remove from KNOWN_EXCEPTIONS: {stale}"


def test_no_module_imports_itself_round_a_loop():
    loops = cycles(_graph(FOUND))
    assert not loops, "import cycles:\n" + "\n".join(_explain(c, FOUND) for c in loops)


@pytest.mark.parametrize("package", PACKAGES)
def test_folders_depend_one_way(package):
    inside = [i for i in FOUND if i.importer.startswith(package + ".")
              and i.imported.startswith(package + ".")]
    loops = cycles(_graph(inside, _folder))
    assert not loops, "folder cycles:\n" + "\n".join(_explain(c, inside, _folder)
                                                     for c in loops)


@pytest.mark.parametrize(("module", "line", "offender"), [
    ("simlink/vehicle/bad.py", "from mission.fly.vehicle import VehicleLink",
     "mission.fly.vehicle"),
    ("mission/fly/bad.py", "import simlink.harness.serve", "simlink.harness.serve"),
    ("mission/fly/bad.py", "def f():\n    from simlink.vehicle import sim", "simlink.vehicle.sim"),
])
def test_a_wrong_way_import_is_caught_and_named(tmp_path, module, line, offender):
    for pkg in ("mission/fly", "mission/cli", "simlink/vehicle", "simlink/harness"):
        (tmp_path / pkg).mkdir(parents=True, exist_ok=True)
        (tmp_path / pkg / "__init__.py").write_text("")
    for mod in ("mission/fly/vehicle.py", "simlink/harness/serve.py", "simlink/vehicle/sim.py"):
        (tmp_path / mod).write_text("")
    (tmp_path / "mission/fly/session.py").write_text("import simlink.harness.serve\n")
    (tmp_path / module).write_text(line + "\n")
    bad = wrong_way(imports(tmp_path))
    assert [(b.importer, b.imported) for b in bad] == [
        (module[:-3].replace("/", "."), offender)]
    assert f"{module}:" in str(bad[0])


def test_a_cycle_is_caught_with_both_imports_named(tmp_path):
    (tmp_path / "mission").mkdir()
    (tmp_path / "mission" / "__init__.py").write_text("")
    (tmp_path / "mission" / "a.py").write_text("from mission.b import x\n")
    (tmp_path / "mission" / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from mission.a import y\n")
    found = imports(tmp_path, ("mission",))
    loops = cycles(_graph(found))
    assert loops == [["mission.a", "mission.b"]]
    text = _explain(loops[0], found)
    assert "mission/a.py:1: mission.a imports mission.b" in text
    assert "mission/b.py:3: mission.b imports mission.a" in text
