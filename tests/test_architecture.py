"""Imports flow down the pipeline (docs/design.md): a subpackage never imports a later stage."""

import ast
import pathlib
import re

import pytest

SRC = pathlib.Path(__file__).resolve().parents[1] / "src" / "barrierplan"

# Lower rank = earlier in the pipeline. A module may import modules of a strictly lower rank,
# or of its own subpackage. `spec` and `systems` import nothing internal but `errors`/`_jax`.
RANK = {
    "errors": 0,
    "_jax": 0,
    "_pytree": 0.5,
    "_validate": 0.5,
    "ltl": 1,
    "systems": 1,
    "discrete": 2,
    "barriers": 2,
    "abstraction": 3,
    "controllers": 4,
    "simulation": 5,
    "scenario": 6,
    "report": 7,
    "pipeline": 8,
    "evidence": 8.5,
    "outputs": 8.7,
    "cli": 9,
    "__main__": 10,
    "__init__": 0,
}


def _unit(path: pathlib.Path) -> str:
    rel = path.relative_to(SRC)
    return rel.parts[0].removesuffix(".py")


def _imported_units(path: pathlib.Path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:  # relative: inside the same subpackage unless it climbs out
                if node.level >= 2 or (node.level == 1 and path.parent == SRC):
                    base = (node.module or "").split(".")[0] if node.module else None
                    names = [base] if base else [a.name for a in node.names]
                    for n in names:
                        yield n, node.lineno
                continue
            mod = node.module or ""
            if mod == "barrierplan":
                for a in node.names:
                    yield a.name, node.lineno
            elif mod.startswith("barrierplan."):
                yield mod.split(".")[1], node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("barrierplan."):
                    yield a.name.split(".")[1], node.lineno


def _edges():
    for path in sorted(SRC.rglob("*.py")):
        unit = _unit(path)
        for target, line in _imported_units(path):
            if target in ("__version__",):
                continue
            yield unit, target, f"{path.relative_to(SRC)}:{line}"


def test_every_unit_has_a_rank():
    units = {_unit(p) for p in SRC.rglob("*.py")}
    assert units <= set(RANK), f"give these a rank in RANK: {sorted(units - set(RANK))}"


@pytest.mark.parametrize("unit,target,where", list(_edges()))
def test_imports_flow_down_the_pipeline(unit, target, where):
    if unit == target:
        return
    assert target in RANK, f"{where}: imports unknown barrierplan unit {target!r}"
    assert RANK[target] < RANK[unit], (
        f"{where}: {unit} (rank {RANK[unit]}) imports {target} (rank {RANK[target]}), "
        "a later stage of the pipeline"
    )


def test_ltl_and_systems_import_nothing_internal():
    for unit in ("ltl", "systems"):
        for path in (SRC / unit).rglob("*.py"):
            for target, line in _imported_units(path):
                assert target in (unit, "errors", "_jax", "_pytree", "_validate"), (
                    f"{path.name}:{line} imports {target}")


def test_report_imports_nothing_internal():
    # Algorithms return data; report draws it from plain values (summary dicts, arrays).
    for path in (SRC / "report").rglob("*.py"):
        for target, line in _imported_units(path):
            assert target == "report", f"report/{path.name}:{line} imports barrierplan.{target}"


def _private_imports(path: pathlib.Path):
    """(module, line) of every import of a private module inside another subpackage."""
    tree = ast.parse(path.read_text(), filename=str(path))
    own = _unit(path)
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] != "barrierplan" or len(parts) < 3 or parts[1] == own:
                continue
            if any(p.startswith("_") and not p.startswith("__") for p in parts[2:]):
                yield name, node.lineno


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_imports_another_packages_private_module(path):
    found = list(_private_imports(path))
    assert not found, f"{path.relative_to(SRC)} imports private modules of other packages: {found}"


def test_the_documented_rank_table_is_this_one():
    doc = (SRC.parents[1] / "docs" / "design.md").read_text()
    table = {}
    for line in doc.splitlines():
        m = re.match(r"\|\s*([\d.]+)\s*\|(.*)\|\s*$", line)
        if m:
            for unit in re.findall(r"`([^`]+)`", m.group(2)):
                table[unit] = float(m.group(1))
    assert table == {k: float(v) for k, v in RANK.items()}, (
        "docs/design.md's rank table differs from RANK: update one of them")


def test_the_checker_sees_a_backward_edge(tmp_path):
    # The rule above must be able to fail: a module importing a later stage is seen.
    fake = tmp_path / "fake.py"
    fake.write_text("from barrierplan.report import figures\nimport barrierplan.cli\n")
    assert sorted(t for t, _ in _imported_units(fake)) == ["cli", "report"]
    assert RANK["report"] > RANK["ltl"]


# No function in src/ takes more than this many parameters (issue #12): settings travel as one
# frozen value (PlannerConfig, ClosedLoop, RoadmapSettings), so a new knob changes one class.
MAX_PARAMETERS = 8
#: Functions excused from the limit (none).
TOO_MANY_PARAMETERS_ALLOWED: frozenset = frozenset()


def _parameter_counts(path: pathlib.Path):
    """Yield (qualified name, line, count) for every function and method defined in ``path``.

    Positional-only, positional, keyword-only, ``*args`` and ``**kwargs`` count; a method's
    ``self``/``cls`` does not. Nested functions count too: they are functions in src/.
    """
    tree = ast.parse(path.read_text(), filename=str(path))

    def walk(node, prefix, in_class):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                a = child.args
                names = [x.arg for x in a.posonlyargs + a.args]
                if in_class and names and names[0] in ("self", "cls") and not any(
                        isinstance(d, ast.Name) and d.id == "staticmethod" for d in child.decorator_list):
                    names = names[1:]
                count = len(names) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)
                yield f"{prefix}{child.name}", child.lineno, count
                yield from walk(child, f"{prefix}{child.name}.", False)
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}{child.name}.", True)
            else:
                yield from walk(child, prefix, in_class)

    yield from walk(tree, "", False)


def _too_many_parameters():
    for path in sorted(SRC.rglob("*.py")):
        for name, line, count in _parameter_counts(path):
            if count > MAX_PARAMETERS:
                yield f"{path.relative_to(SRC).as_posix()}::{name}", line, count


def test_no_function_takes_more_than_eight_parameters():
    found = {key: (line, count) for key, line, count in _too_many_parameters()}
    offenders = sorted(f"{k} (line {line}): {count} parameters"
                       for k, (line, count) in found.items() if k not in TOO_MANY_PARAMETERS_ALLOWED)
    assert not offenders, (
        f"bundle the settings into one frozen value (at most {MAX_PARAMETERS} parameters): {offenders}")
    stale = sorted(TOO_MANY_PARAMETERS_ALLOWED - set(found))
    assert not stale, f"now within {MAX_PARAMETERS} parameters; drop from the allowlist: {stale}"


def test_the_parameter_count_sees_every_kind_of_parameter(tmp_path):
    # The rule above must be able to fail: every kind of parameter counts, self does not.
    fake = tmp_path / "fake.py"
    fake.write_text(
        "def f(a, /, b, *args, c, **kw):\n"
        "    def inner(x, y):\n        pass\n"
        "class K:\n"
        "    def m(self, a, b=1):\n        pass\n"
        "    @staticmethod\n    def s(self, a):\n        pass\n"
        "    @classmethod\n    def c(cls, *, a):\n        pass\n")
    assert [(n, c) for n, _, c in _parameter_counts(fake)] == [
        ("f", 5), ("f.inner", 2), ("K.m", 2), ("K.s", 2), ("K.c", 1)]
