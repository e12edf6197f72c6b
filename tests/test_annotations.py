"""Every public function and method of zpolicy is annotated (issue: "`py.typed`; public functions annotated").

``zpolicy/py.typed`` tells type checkers to trust the library's annotations, so the public API has to carry them.
Public means: a function or class defined in a module whose dotted name has no part starting with ``_``, whose own
name has no leading underscore; for a class, its methods without a leading underscore (properties, static and class
methods, Protocol methods included) plus ``__init__`` and ``__call__``. Every parameter except the bound
``self``/``cls`` must be annotated (``*args``/``**kwargs`` too), and so must the return (``__init__`` may leave it
out). ``typing.get_type_hints`` must resolve every annotation of those functions and of the public classes (dataclass
fields, Protocol attributes), which catches typos and missing imports in the string annotations that
``from __future__ import annotations`` makes. No type checker is run (no new dependency): an ``inspect`` check only.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import sys
import typing
from collections.abc import Callable, Iterator
from types import ModuleType

import zpolicy

# Modules skipped while they are being rewritten (a temporary allow-list; empty means every module is checked).
PENDING: set[str] = set()  # modules skipped while being rewritten (none now)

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
        if name in PENDING:
            continue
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
    """(qualified name, function, whether its first parameter is bound, its module), public API outside PENDING."""
    for module in _public_modules():
        for name, obj in _public_classes_and_functions(module):
            if inspect.isclass(obj):
                for method_name, func, bound in _methods(obj):
                    yield f"{module.__name__}.{name}.{method_name}", func, bound, module
            else:
                yield f"{module.__name__}.{name}", obj, False, module


def _missing(func: Callable[..., object], bound: bool, name: str) -> list[str]:
    """The parameters of ``func`` without an annotation, and ``"return"`` if the return has none."""
    signature = inspect.signature(func)
    params = list(signature.parameters.values())
    if bound:
        params = params[1:]
    missing = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    if signature.return_annotation is inspect.Signature.empty and not name.endswith(".__init__"):
        missing.append("return")
    return missing


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _type_checking_namespace(module: ModuleType) -> dict[str, object]:
    """The names ``module`` imports only under ``if TYPE_CHECKING:`` (at its top level), imported here.

    get_type_hints evaluates annotations in the module's globals, where these names are absent; with them as the
    local namespace an annotation resolves exactly when the module really imports what it names. Each statement runs
    alone, so an optional extra that is not installed leaves out only its own names.
    """
    namespace: dict[str, object] = {}
    context = {"__name__": module.__name__, "__package__": module.__package__}  # for relative imports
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
    assert not [name for name in names if any(name.startswith(module + ".") for module in PENDING)]


def test_every_public_function_and_method_is_annotated() -> None:
    unannotated = []
    for name, func, bound, _ in _public_callables():
        missing = _missing(func, bound, name)
        if missing:
            unannotated.append(f"{name}: {', '.join(missing)}")
    assert not unannotated, "unannotated public API (parameters, or 'return'):\n  " + "\n  ".join(unannotated)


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
