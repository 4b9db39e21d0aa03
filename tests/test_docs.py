"""The docs name every public object: a new public name or accessor method without an API
entry fails here (the docs build itself runs in .ci/run); public docstrings pass the
numpydoc checks docs/conf.py names; the README stays short and its test command is the one
.ci/run runs; every notebook has a gallery card and thumbnail."""

from __future__ import annotations

import ast
import importlib
import inspect
import re
import sys
from pathlib import Path

import pytest

import hyperseed_nb as hs
from hyperseed_nb.accessor import HyperseedAccessor

ROOT = Path(__file__).resolve().parent.parent
API = ROOT / "docs" / "api"
ACCESSOR = "xarray.Dataset.hyperseed."


def documented(text: str) -> set[str]:
    """The full names an API page's source lists: autosummary entries (under their
    ``currentmodule``) and ``.. data::`` directives."""
    names: set[str] = set()
    module = ""
    in_summary = False
    for line in text.splitlines():
        if m := re.match(r"\.\. currentmodule:: (\S+)", line):
            module, in_summary = m.group(1), False
        elif line.startswith(".. autosummary::"):
            in_summary = True
        elif m := re.match(r"\.\. (?:auto)?data:: (\S+)", line):
            names.add(f"{module}.{m.group(1)}")
            in_summary = False
        elif in_summary:
            entry = line.strip()
            if line and not line.startswith(" "):
                in_summary = False
            elif entry and not entry.startswith(":"):
                names.add(f"{module}.{entry.lstrip('~')}")
    return names


def resolve(full: str):
    """The object a documented full name stands for (None if it names nothing)."""
    parts = full.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            obj = getattr(obj, attr, None)
        return obj
    return None


def undocumented(names: set[str]) -> tuple[list[str], list[str]]:
    """(entries of ``hyperseed_nb.__all__``, accessor members) that ``names`` misses."""
    objects = {id(resolve(n)) for n in names if not n.startswith(ACCESSOR)}
    missing = [
        n
        for n in hs.__all__
        if f"hyperseed_nb.{n}" not in names
        and not (isinstance(getattr(hs, n), type(sys)) and id(getattr(hs, n)) in objects)
    ]
    methods = [n for n in vars(HyperseedAccessor) if not n.startswith("_")]
    return missing, [m for m in methods if ACCESSOR + m not in names]


@pytest.fixture(scope="module")
def api_names() -> set[str]:
    return set().union(*(documented(p.read_text()) for p in API.glob("*.rst")))


def test_api_pages_name_every_public_name_and_accessor_method(api_names):
    missing, methods = undocumented(api_names)
    assert not missing, f"add these names of hyperseed_nb.__all__ to docs/api/: {missing}"
    assert not methods, f"add these ds.hyperseed members to docs/api/index.rst: {methods}"


def test_the_check_sees_a_missing_name(api_names):
    """The check above can fail: without one entry, it names that entry."""
    assert undocumented(api_names - {"hyperseed_nb.from_director"})[0] == ["from_director"]
    assert undocumented(api_names - {ACCESSOR + "lic"})[1] == ["lic"]
    modules = {n for n in api_names if n.endswith("sources.datasets")}
    assert undocumented(api_names - modules)[0] == ["datasets"]


def test_api_entries_name_real_objects(api_names):
    """No entry points at a name that is gone (the build would warn, but say which here)."""
    stale = [n for n in api_names if not n.startswith(ACCESSOR) and resolve(n) is None]
    assert not stale, f"docs/api entries that name nothing: {stale}"


def test_readme_is_short_and_its_test_command_is_the_ci_one():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    ci = (ROOT / ".ci" / "run").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, re.S)
    tests = [b for b in blocks if "pytest" in b]
    demo = [b for b in blocks if "hyperseed-nb demo" in b]
    assert len(tests) == 1 and len(demo) == 1, "one test command and one demo command"
    assert tests[0] in ci.splitlines(), ".ci/run must run the README's test command"


def test_every_notebook_has_a_gallery_card_and_thumbnail():
    sys.path.insert(0, str(ROOT / "docs" / "tools"))
    try:
        import gallery
    finally:
        sys.path.pop(0)
    gallery.check()


def _conf_value(name: str):
    """A literal assigned in docs/conf.py (read, not run: running it copies notebooks)."""
    tree = ast.parse((ROOT / "docs" / "conf.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == name for t in node.targets
        ):
            return ast.literal_eval(node.value)
    raise KeyError(name)


def _public_callables() -> list[str]:
    """Every public function, class and class member (method, property) the API pages
    document: the entries of ``__all__``, the functions of its modules, the accessor's."""
    names = []
    for n in hs.__all__:
        obj = getattr(hs, n)
        if inspect.ismodule(obj):
            members = getattr(obj, "__all__", None) or [
                k for k, v in vars(obj).items() if getattr(v, "__module__", None) == obj.__name__
            ]
            names += [f"{obj.__name__}.{k}" for k in members if callable(getattr(obj, k))]
        elif inspect.isclass(obj):
            names.append(f"hyperseed_nb.{n}")
            names += [
                f"hyperseed_nb.{n}.{k}"
                for k, v in vars(obj).items()
                if not k.startswith("_")
                and (inspect.isfunction(v) or isinstance(v, (property, classmethod, staticmethod)))
            ]
        elif callable(obj):
            names.append(f"hyperseed_nb.{n}")
    names += [f"hyperseed_nb.accessor.HyperseedAccessor.{k}" for k in vars(HyperseedAccessor)]
    return [n for n in names if not n.rpartition(".")[2].startswith("_")]


def test_public_docstrings_pass_numpydoc_validation():
    """The checks of the docs build, on class members too (the build skips properties)."""
    validate = pytest.importorskip("numpydoc.validate")
    checks = validate.get_validation_checks(_conf_value("numpydoc_validation_checks"))
    failures = {}
    for name in _public_callables():
        errors = [e for e in validate.validate(name)["errors"] if e[0] in checks]
        if errors:
            failures[name] = errors
    assert not failures, f"docstrings failing numpydoc validation: {failures}"
