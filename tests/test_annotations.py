"""The library's annotation rule (issue: "`py.typed`; public functions annotated"), and what mypy does not check.

``zpolicy/py.typed`` tells type checkers to trust the library's annotations. The rule is mypy's: the
``[[tool.mypy.overrides]]`` for ``zpolicy`` in ``pyproject.toml`` sets ``disallow_untyped_defs`` and
``disallow_incomplete_defs``, so ``make lint`` (run by ``.ci/run``) fails on any function of the library, public or
private, with a parameter or the return unannotated, and on a name in an annotation that it cannot resolve.
:func:`test_mypy_requires_every_library_function_annotated` keeps the rule from being removed or loosened silently.

mypy does not evaluate annotations; ``typing.get_type_hints`` does, at runtime (``pipeline/core/config.py`` calls it on
the library's dataclasses, which are the config sections' schemas). mypy sees the packages without type information
(``ignore_missing_imports``: mujoco, scipy, python-control) as ``Any``, so a typo such as ``mujoco.MjModle`` passes
it, and an annotation can be valid in the stubs yet fail at runtime (``multiprocessing.queues.Queue[int]``: generic in
the stubs only). :func:`test_every_public_annotation_resolves` evaluates every annotation of the public API: the
functions and classes defined in a module whose dotted name has no part starting with ``_``, whose own name has no
leading underscore; of a class, its own annotations (dataclass fields, Protocol attributes) and its methods without a
leading underscore (properties, static and class methods, Protocol methods included) plus ``__init__`` and
``__call__``. A name that a module imports only under ``if TYPE_CHECKING:`` resolves when that import works.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
import sys
import tomllib
import typing
from collections.abc import Callable, Iterator
from types import ModuleType

from conftest import ROOT

import zpolicy

PUBLIC_DUNDERS = {"__init__", "__call__"}

# Optional extras (pyproject's [project.optional-dependencies]) that a module or a TYPE_CHECKING block may import.
# Where one is not installed, the modules that import it at the top are skipped, and an annotation naming it is the
# one unresolved name tolerated.
OPTIONAL = {"control"}  # `analysis`: zpolicy.analysis* import it at the top, ZPolicy.to_tf when called


def _public_modules() -> Iterator[ModuleType]:
    names = [zpolicy.__name__]
    for info in pkgutil.walk_packages(zpolicy.__path__, prefix=zpolicy.__name__ + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    for name in names:
        try:
            yield importlib.import_module(name)
        except ModuleNotFoundError as error:
            if error.name not in OPTIONAL:
                raise  # an optional extra that is not installed here skips the module; anything else fails


def _public_classes_and_functions(module: ModuleType) -> Iterator[tuple[str, object]]:
    for name, obj in sorted(vars(module).items()):
        if not name.startswith("_") and getattr(obj, "__module__", None) == module.__name__ \
                and (inspect.isfunction(obj) or inspect.isclass(obj)):
            yield name, obj


def _methods(cls: type) -> Iterator[tuple[str, Callable[..., object], bool]]:
    """(name, function, whether its first parameter is bound) for the public methods ``cls`` itself defines.

    A function whose ``__qualname__`` is not ``cls``'s is not the class's own code and is skipped: ``typing.Protocol``
    installs its ``_no_init_or_replace_init(self, *args, **kwargs)`` as ``__init__``. Dataclass-generated methods
    carry the class's qualname and the field annotations, so they are checked.
    """
    for name, attr in vars(cls).items():
        if name.startswith("_") and name not in PUBLIC_DUNDERS:
            continue
        if isinstance(attr, staticmethod):
            yield name, attr.__func__, False
        elif isinstance(attr, classmethod):
            yield name, attr.__func__, True
        elif isinstance(attr, property):
            for part, accessor in (("fget", attr.fget), ("fset", attr.fset), ("fdel", attr.fdel)):
                if accessor is not None:
                    yield f"{name}.{part}", accessor, True
        elif inspect.isfunction(attr) and attr.__qualname__.startswith(cls.__qualname__ + "."):
            yield name, attr, True


def _public_callables() -> Iterator[tuple[str, Callable[..., object], bool, ModuleType]]:
    """(qualified name, function, whether its first parameter is bound, its module) of the public API."""
    for module in _public_modules():
        for name, obj in _public_classes_and_functions(module):
            if inspect.isclass(obj):
                for method_name, func, bound in _methods(obj):
                    yield f"{module.__name__}.{name}.{method_name}", func, bound, module
            else:
                yield f"{module.__name__}.{name}", obj, False, module


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _type_checking_namespace(module: ModuleType) -> dict[str, object]:
    """The names ``module`` defines only under ``if TYPE_CHECKING:`` (at its top level): imports, type aliases.

    get_type_hints evaluates annotations in the module's globals, where these names are absent; with them as the
    local namespace an annotation resolves exactly when the module really imports what it names. Each statement runs
    alone, on a copy of the module's globals (an alias there names the module's classes; relative imports need
    ``__package__``), so an optional extra that is not installed leaves out only its own names.
    """
    namespace: dict[str, object] = {}
    context = vars(module)
    for node in ast.parse(inspect.getsource(module)).body:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for statement in node.body:
                code = compile(ast.Module(body=[statement], type_ignores=[]), module.__file__, "exec")
                try:
                    exec(code, dict(context), namespace)
                except ModuleNotFoundError as error:
                    if error.name not in OPTIONAL:
                        raise
    return namespace


def test_the_public_api_is_found() -> None:
    names = {name for name, _, _, _ in _public_callables()}
    # A sample from several modules and kinds of callable, so that a broken walk cannot pass the other tests vacuously.
    expected = {
        "zpolicy.policy.theta_to_ba",  # module-level function
        "zpolicy.policy.ZPolicy.filter",  # method
        "zpolicy.policy.ZPolicy.b.fget",  # property
        "zpolicy.policy.BatchedFilter.__init__",  # hand-written __init__
        "zpolicy.policy.ZPolicy.__init__",  # dataclass-generated __init__
        "zpolicy.history.History.from_arrays",  # classmethod
        "zpolicy.plants.base.MujocoPlant.build_model",  # staticmethod
        "zpolicy.plants.base.Plant.batch",  # Protocol method
        "zpolicy.plants.cartpole.CartPoleBatch.apply",  # subpackage
        "zpolicy.estimators.enac",
    }
    assert expected <= names, sorted(expected - names)
    assert "zpolicy.plants.base.Plant.__init__" not in names, "typing.Protocol's own __init__ is not the API"
    assert not [name for name in names if name.split(".")[1] == "_files"], "private modules are not public API"


def test_every_public_annotation_resolves() -> None:
    targets: list[tuple[str, object, ModuleType]] = []
    for module in _public_modules():
        targets += [(f"{module.__name__}.{name}", obj, module)
                    for name, obj in _public_classes_and_functions(module) if inspect.isclass(obj)]
    targets += [(name, func, module) for name, func, _, module in _public_callables()]
    namespaces: dict[str, dict[str, object]] = {}
    broken = []
    for name, obj, module in targets:
        if module.__name__ not in namespaces:
            namespaces[module.__name__] = _type_checking_namespace(module)
        try:
            typing.get_type_hints(obj, localns=namespaces[module.__name__])
        except NameError as error:  # a typo, or a name the module does not import
            if error.name in OPTIONAL and error.name not in sys.modules:
                continue  # names an optional extra that is not installed here
            broken.append(f"{name}: NameError: {error}")
        except Exception as error:  # e.g. TypeError for an expression that is not a type
            broken.append(f"{name}: {type(error).__name__}: {error}")
    assert not broken, "annotations that typing.get_type_hints cannot resolve:\n  " + "\n  ".join(broken)


# The options of the rule; mypy's own defaults are False, so a missing key is the rule removed.
RULE = ("disallow_untyped_defs", "disallow_incomplete_defs")


def _is_library(pattern: str) -> bool:
    return pattern == "zpolicy" or pattern.startswith("zpolicy.")


def test_mypy_requires_every_library_function_annotated() -> None:
    mypy = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert "zpolicy" in mypy["files"], "make lint runs mypy on [tool.mypy]'s files; the library must be one"
    overrides = mypy.get("overrides", [])
    rule = [o for o in overrides if {"zpolicy", "zpolicy.*"} <= set(o["module"])]
    assert len(rule) == 1, "pyproject.toml needs one [[tool.mypy.overrides]] for module = [\"zpolicy\", \"zpolicy.*\"]"
    assert all(rule[0].get(option) is True for option in RULE), f"the zpolicy override must set {' and '.join(RULE)}"
    # Nothing turns it off for part of the library: a more specific override, or an inline ``# mypy:`` comment.
    for override in overrides:
        modules = [override["module"]] if isinstance(override["module"], str) else override["module"]
        if any(_is_library(m) for m in modules):
            assert not override.get("ignore_errors") and all(override.get(o, True) is True for o in RULE), override
    inline = [f"{path.relative_to(ROOT)}:{n}" for path in sorted((ROOT / "zpolicy").rglob("*.py"))
              for n, line in enumerate(path.read_text().splitlines(), 1)
              if re.match(r"\s*#\s*mypy:", line) or "no-untyped-def" in line]
    assert not inline, f"inline mypy configuration or a no-untyped-def ignore in the library: {inline}"


def test_make_lint_runs_mypy_and_ci_runs_make_lint() -> None:
    recipe = re.search(r"^lint:.*\n((?:\t.*\n)+)", (ROOT / "Makefile").read_text(), re.M)
    assert recipe and re.search(r"^\t\$\(BIN\)/mypy\s*$", recipe.group(1), re.M), \
        "make lint must run mypy with [tool.mypy]'s files (no file arguments)"
    assert re.search(r"^make lint\b", (ROOT / ".ci" / "run").read_text(), re.M), ".ci/run must run make lint"
