"""Every public name of the listed packages has a numpydoc docstring (issue #12, item 4).

A public name is a function, class or method defined (not imported) in a walked module, whose
name has no leading underscore, in a module that is not private (a listed module is walked even
when its own name starts with an underscore). Its docstring must have a summary line, only
numpydoc section titles, a ``Parameters`` section naming each parameter (a dataclass: an
``Attributes`` or ``Parameters`` section naming each field), and a ``Returns``/``Yields`` section
when it returns a value. Units cannot be checked mechanically; reviewers check those.

The section reader is small on purpose: ``numpydoc`` itself would bring Sphinx and fifteen other
packages into the test environment for this one test.
"""

from __future__ import annotations

import ast
import dataclasses
import doctest
import enum
import importlib
import inspect
import pkgutil
import re
import textwrap

import pytest

# Modules and packages (relative to ``barrierplan``) whose public names are checked: every
# package of the library (a new one is added here as it is documented).
PACKAGES = (
    "abstraction",
    "discrete",
    "report",
    "outputs",
    "errors",
    "_validate",
    "_pytree",
    "_jax",
    "scenario",
    "systems",
    "barriers",
    "controllers",
    "simulation",
    "pipeline",
    "evidence",
    "ltl",
    "cli",
)

# Modules inside PACKAGES that are not checked yet (none now: the campaign's rewrite is merged
# and documented). Name a module here while another branch rewrites it, so documenting it would
# only produce merge conflicts; the walk test checks each name is importable and skipped.
LATER: set[str] = set()

#: Public names excused from the check (none: every listed package is documented).
ALLOWLIST: frozenset = frozenset()

SECTIONS = frozenset({
    "Parameters", "Attributes", "Returns", "Yields", "Receives", "Other Parameters", "Raises",
    "Warns", "Warnings", "See Also", "Notes", "References", "Examples", "Methods",
})
_PARAM_SECTIONS = ("Parameters", "Other Parameters")


def _modules():
    for name in PACKAGES:
        module = importlib.import_module(f"barrierplan.{name}")
        yield module
        if hasattr(module, "__path__"):
            for info in pkgutil.walk_packages(module.__path__, prefix=f"{module.__name__}."):
                if info.name in LATER:
                    continue
                if not any(part.startswith("_") for part in info.name.split(".")[2:]):
                    yield importlib.import_module(info.name)


def _public_objects():
    """Yield (qualified name, object, owning class or None) for each public definition."""
    for module in _modules():
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isclass(obj):
                yield f"{module.__name__}.{name}", obj, None
                for attr, member in vars(obj).items():
                    if attr.startswith("_"):
                        continue
                    func = member.__func__ if isinstance(member, staticmethod | classmethod) else member
                    if isinstance(member, property):
                        func = member.fget
                    if inspect.isfunction(func) and func.__qualname__.startswith(obj.__qualname__ + "."):
                        yield f"{module.__name__}.{name}.{attr}", member, obj
            elif inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj, None


def _sections(doc: str) -> tuple[str, dict[str, list[str]]]:
    """Split a cleaned docstring into its summary paragraph and its sections' body lines."""
    lines = doc.splitlines()
    heads = [i for i in range(len(lines) - 1)
             if lines[i].strip() and re.fullmatch(r"-{3,}", lines[i + 1].strip())
             and not lines[i].startswith(" ")]
    summary = "\n".join(lines[: heads[0]] if heads else lines).strip().split("\n\n")[0]
    sections: dict[str, list[str]] = {}
    for k, i in enumerate(heads):
        end = heads[k + 1] if k + 1 < len(heads) else len(lines)
        sections.setdefault(lines[i].strip(), []).extend(lines[i + 2: end])
    return summary, sections


def _entry_names(body: list[str]) -> set[str]:
    """Names of a Parameters/Attributes section: the unindented ``name : type`` lines."""
    names = set()
    for line in body:
        if line.strip() and not line.startswith(" "):
            head = line.split(" : ")[0] if " : " in line else line
            names.update(n.strip().lstrip("*") for n in head.split(","))
    return names


def _parameters(func, method: bool) -> list[str]:
    names = list(inspect.signature(func).parameters)
    if method and names and names[0] in ("self", "cls"):
        names = names[1:]
    return names


def _own_nodes(fn_node):
    """The AST nodes of a function body, not descending into nested functions or classes."""
    stack = list(fn_node.body)
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef | ast.Lambda):
                stack.append(child)


def _returns_value(func) -> str | None:
    """'Returns', 'Yields' or None: what the function's documentation must describe."""
    ann = func.__annotations__.get("return", inspect.Signature.empty)
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    except (OSError, TypeError, SyntaxError):  # pragma: no cover - every listed module has source
        tree = None
    nodes = list(_own_nodes(tree.body[0])) if tree is not None else []
    if any(isinstance(n, ast.Yield | ast.YieldFrom) for n in nodes):
        return "Yields"
    if ann is not inspect.Signature.empty:
        return None if ann in (None, "None", "NoReturn", "Never") else "Returns"
    for n in nodes:
        if isinstance(n, ast.Return) and n.value is not None and not (
                isinstance(n.value, ast.Constant) and n.value.value is None):
            return "Returns"
    return None


def _problems(qualname: str, obj, owner) -> list[str]:
    raw = obj.fget.__doc__ if isinstance(obj, property) else inspect.getdoc(obj) if not isinstance(
        obj, staticmethod | classmethod) else obj.__func__.__doc__
    if inspect.isclass(obj):
        raw = obj.__dict__.get("__doc__")
        if dataclasses.is_dataclass(obj) and raw and raw.startswith(obj.__name__ + "("):
            raw = None  # the signature dataclasses writes when the class has no docstring
    if not raw or not raw.strip():
        return ["no docstring"]
    doc = inspect.cleandoc(raw)
    summary, sections = _sections(doc)
    problems = []
    if not summary or not doc.splitlines()[0].strip():
        problems.append("no summary line")
    unknown = set(sections) - SECTIONS
    if unknown:
        problems.append(f"sections that are not numpydoc's: {sorted(unknown)}")
    documented = set().union(*(_entry_names(sections.get(s, [])) for s in _PARAM_SECTIONS))

    if isinstance(obj, property):
        return problems  # a property documents a value: its summary says what it is
    if inspect.isclass(obj):
        if issubclass(obj, enum.Enum) or issubclass(obj, BaseException):
            return problems
        if dataclasses.is_dataclass(obj):
            fields = [f.name for f in dataclasses.fields(obj) if not f.name.startswith("_")]
            documented |= _entry_names(sections.get("Attributes", []))
            missing = [f for f in fields if f not in documented]
            if missing:
                problems.append(f"fields not in Attributes/Parameters: {missing}")
            return problems
        init = obj.__dict__.get("__init__")
        # Only an __init__ written in the class: typing.Protocol installs its own.
        if inspect.isfunction(init) and init.__qualname__.startswith(obj.__qualname__ + "."):
            init_doc = _sections(inspect.cleandoc(init.__doc__ or ""))[1]
            for s in _PARAM_SECTIONS:
                documented |= _entry_names(init_doc.get(s, []))
            missing = [p for p in _parameters(init, True) if p not in documented]
            if missing:
                problems.append(f"__init__ parameters not in Parameters: {missing}")
        return problems

    func = obj.__func__ if isinstance(obj, staticmethod | classmethod) else obj
    params = _parameters(func, owner is not None and not isinstance(obj, staticmethod))
    missing = [p for p in params if p not in documented]
    if missing:
        problems.append(f"parameters not in Parameters: {missing}")
    stale = documented - set(params)
    if stale:
        problems.append(f"Parameters names what the signature lacks: {sorted(stale)}")
    need = _returns_value(func)
    if need == "Returns" and "Returns" not in sections:
        problems.append("returns a value but has no Returns section")
    if need == "Yields" and not {"Yields", "Returns"} & set(sections):
        problems.append("yields but has no Yields section")
    return problems


_ALL = sorted(_public_objects(), key=lambda item: item[0])
_OBJECTS = [(q, o, c) for q, o, c in _ALL if q not in ALLOWLIST]


def test_the_allowlist_holds_only_what_still_fails():
    found = {q: (o, c) for q, o, c in _ALL}
    assert ALLOWLIST <= set(found), f"not public names any more: {sorted(ALLOWLIST - set(found))}"
    fixed = sorted(q for q in ALLOWLIST if not _problems(q, *found[q]))
    assert not fixed, f"documented now; drop from ALLOWLIST: {fixed}"


def test_the_walk_finds_the_public_names():
    # The walk itself can fail silently (nothing found, so nothing fails): pin a few names.
    names = {q for q, _, _ in _OBJECTS}
    for expected in ("barrierplan.abstraction.roadmap.build_roadmap",
                     "barrierplan.discrete.verify.verify",
                     "barrierplan.scenario.Scenario",
                     "barrierplan.errors.ScenarioError"):
        assert expected in names
    assert len(names) > 100
    # LATER names real modules (a rename would leave it excusing nothing) and they are skipped.
    for name in LATER:
        importlib.import_module(name)
        assert not any(q.startswith(name + ".") for q in names)


@pytest.mark.parametrize("qualname,obj,owner", _OBJECTS, ids=[q for q, _, _ in _OBJECTS])
def test_public_name_has_a_numpydoc_docstring(qualname, obj, owner):
    problems = _problems(qualname, obj, owner)
    assert not problems, f"{qualname}: " + "; ".join(problems)


@pytest.mark.parametrize("module", list(_modules()), ids=lambda m: m.__name__)
def test_docstring_examples_hold(module):
    # An Examples block is documentation only while it is true (two had gone stale unseen).
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS, report=False)
    assert result.failed == 0, f"{module.__name__}: {result.failed} of {result.attempted} examples fail"


def test_the_reader_catches_what_it_should():
    """The checks fail on bad docstrings, so a green run means something."""

    def undocumented_param(speed, t):
        """Scale a speed.

        Parameters
        ----------
        speed : float
            Speed, m/s.

        Returns
        -------
        float
            Distance, m.
        """
        return speed * t

    def no_returns(x):
        """Double x.

        Parameters
        ----------
        x : float
            A length, m.
        """
        return 2 * x

    def grouped(a2, a3):
        """Do nothing with the arctan's slope and offset.

        Parameters
        ----------
        a2, a3 : float
            Slope (1/m) and offset.
        """

    @dataclasses.dataclass(frozen=True)
    class Box:
        """A box.

        Attributes
        ----------
        lower : float
            Lower corner, m.
        """

        lower: float
        upper: float

    assert _problems("p", undocumented_param, None) == ["parameters not in Parameters: ['t']"]
    assert _problems("r", no_returns, None) == ["returns a value but has no Returns section"]
    assert _problems("g", grouped, None) == []
    assert _problems("b", Box, None) == ["fields not in Attributes/Parameters: ['upper']"]


def test_every_module_of_the_library_is_walked():
    # A new top-level module or package must join PACKAGES (__init__ only re-exports names
    # defined elsewhere; __main__ is the `python -m` shim).
    import barrierplan

    top = {info.name for info in pkgutil.iter_modules(barrierplan.__path__)} - {"__main__", "examples"}
    assert top == set(PACKAGES), f"add to PACKAGES: {sorted(top - set(PACKAGES))}"
