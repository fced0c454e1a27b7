"""The wheel and the sdist carry what an installed barrierplan and its tests need."""

import shutil
import subprocess
import sys
import tarfile
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tree(tmp_path: Path) -> Path:
    """A copy of the checkout's sources (the build writes build/ and *.egg-info beside them)."""
    src = tmp_path / "src-tree"
    ignore = shutil.ignore_patterns(".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__",
                                    ".pytest_cache", ".ruff_cache", ".hypothesis", ".jax_cache")
    shutil.copytree(ROOT, src, symlinks=True, ignore=ignore)
    return src


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("build")
    tree = _tree(tmp)
    dist = tmp / "dist"
    pip = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", str(tree),
           "-w", str(dist)]
    r = subprocess.run(pip, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run([sys.executable, "-c", "from setuptools import build_meta as b; "
                        f"print(b.build_sdist({str(dist)!r}))"], cwd=tree, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("barrierplan-*.whl")
    (sdist,) = dist.glob("barrierplan-*.tar.gz")
    return wheel, sdist


def test_the_wheel_holds_the_examples_py_typed_and_the_license(built):
    wheel, _ = built
    names = set(zipfile.ZipFile(wheel).namelist())
    for ex in sorted((ROOT / "examples").glob("*.toml")):
        assert f"barrierplan/examples/{ex.name}" in names
    assert "barrierplan/py.typed" in names
    license_ = [n for n in names if n.endswith(".dist-info/licenses/LICENSE")]
    assert license_, sorted(n for n in names if "dist-info" in n)
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert "License-Expression: MIT" in meta and "Requires-Dist: tomli-w>=1.1" in meta
    # the examples in the wheel are the checkout's
    z = zipfile.ZipFile(wheel)
    for ex in sorted((ROOT / "examples").glob("*.toml")):
        assert z.read(f"barrierplan/examples/{ex.name}") == ex.read_bytes()


def test_the_sdist_holds_the_whole_test_tree(built):
    _, sdist = built
    with tarfile.open(sdist) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    tests = {p.relative_to(ROOT).as_posix() for p in (ROOT / "tests").rglob("*")
             if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
    assert tests and tests <= names, sorted(tests - names)
    for name in ("LICENSE", "README.md", "pyproject.toml", "requirements.lock", "Makefile",
                 "src/barrierplan/py.typed", "src/barrierplan/examples/response.toml",
                 "examples/response.toml"):
        assert name in names, name


def test_tomli_w_floor_has_the_indent_argument():
    # scenario.dumps calls tomli_w.dumps(..., indent=0); tomli-w added `indent` in 1.1.0.
    import inspect

    import tomli_w

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    (req,) = [d for d in deps if d.startswith("tomli-w")]
    floor = tuple(int(x) for x in req.split(">=")[1].split("."))
    assert floor >= (1, 1), req
    assert "indent" in inspect.signature(tomli_w.dumps).parameters


# The lowest releases tools/check_floors.sh found to work, and why no lower one does
# (README, Development). A floor below one of these installs a release the CLI fails with.
CHECKED_FLOORS = {
    "jax": ((0, 4, 36), "register_dataclass infers the fields (controllers/hybrid.py)"),
    "jaxlib": ((0, 4, 36), "jax's own"),
    "scipy": ((1, 15), "csgraph.dijkstra takes int64 indices (discrete/policy.py)"),
    "matplotlib": ((3, 8, 4), "the first 3.8 built for numpy 2"),
    "numpy": ((2, 0), "numpy 2's API"),
    "pyarrow": ((16,), "the first built for numpy 2 (14 fails to import)"),
    "cma": ((3, 4), "3.3 calls np.array(copy=False), an error in numpy 2"),
}


def _floors() -> dict[str, tuple[int, ...]]:
    p = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = p["dependencies"] + [r for extra in p["optional-dependencies"].values() for r in extra]
    out = {}
    for r in reqs:
        name, _, floor = r.partition(">=")
        out[name.split("[")[0].strip()] = tuple(int(x) for x in floor.split(",")[0].split("."))
    return out


@pytest.mark.parametrize("name", sorted(CHECKED_FLOORS))
def test_floors_are_not_below_the_checked_ones(name):
    floor = _floors()[name]
    least, why = CHECKED_FLOORS[name]
    assert floor >= least, f"{name}>={'.'.join(map(str, floor))} admits a release that fails: {why}"

