"""``ficl/_ficl.pyi`` against the built extension module: the same names, the same parameters.

The stubs are written by hand from crates/py; this test is what keeps them from drifting. It reads
the stub file with ``ast`` and the module with ``inspect`` (PyO3 gives every method a text
signature), and checks that the installed package ships the stubs and its ``py.typed`` marker.
"""

import ast
import importlib.resources
import inspect

import pytest

from ficl import _ficl

#: The stubs the installed package ships (from this checkout's python/ficl/ when it was installed
#: from it, as scripts/test-python.sh does).
STUB = importlib.resources.files("ficl").joinpath("_ficl.pyi")


def stub_tree():
    return ast.parse(STUB.read_text())


def stub_constants(tree):
    return {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}


def stub_classes(tree):
    return {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}


def params(fn: ast.FunctionDef):
    a = fn.args
    names = [p.arg for p in a.posonlyargs + a.args + a.kwonlyargs]
    return [n for n in names if n != "self"]


def test_the_installed_package_ships_the_stubs_and_py_typed():
    files = importlib.resources.files("ficl")
    assert files.joinpath("_ficl.pyi").is_file()
    assert files.joinpath("py.typed").is_file()


def test_module_names_match():
    tree = stub_tree()
    public = {n for n in dir(_ficl) if not n.startswith("_")} | {"__version__"}
    stubbed = stub_constants(tree) | set(stub_classes(tree))
    # Observation and Finished are type aliases of the stub only.
    stubbed -= {"Observation", "Finished"}
    assert stubbed == public


@pytest.mark.parametrize("name", ["VecEnvCore", "Teacher", "SummaryWriter"])
def test_class_members_and_parameters_match(name):
    node = stub_classes(stub_tree())[name]
    cls = getattr(_ficl, name)
    methods = {f.name: f for f in node.body if isinstance(f, ast.FunctionDef)}
    members = {m for m in methods if not m.startswith("__")} | {m for m in methods if m in ("__enter__", "__exit__")}
    actual = {m for m in vars(cls) if not m.startswith("__")} | {m for m in ("__enter__", "__exit__") if m in vars(cls)}
    assert members == actual
    for m, fn in methods.items():
        if m == "__init__":
            target = cls
        elif isinstance(inspect.getattr_static(cls, m), property) or type(inspect.getattr_static(cls, m)).__name__ == "getset_descriptor":
            continue
        else:
            target = getattr(cls, m)
        try:
            sig = inspect.signature(target)
        except (TypeError, ValueError):
            pytest.fail(f"{name}.{m} has no text signature to check the stub against")
        got = [p for p in sig.parameters if p not in ("self", "slf", "$self")]
        assert params(fn) == got, f"{name}.{m}"
