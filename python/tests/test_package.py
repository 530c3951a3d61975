"""The package: what it exports, its stubs and docstrings, and the example script."""

import ast
import inspect
import subprocess
import sys
from pathlib import Path

import primo

PACKAGE = Path(__file__).resolve().parents[1]
STUBS = PACKAGE / "primo" / "__init__.pyi"


def stub_tree():
    return ast.parse(STUBS.read_text())


def test_every_public_name_is_documented_and_stubbed():
    tree = stub_tree()
    top = {
        n.name: n
        for n in tree.body
        if isinstance(n, (ast.ClassDef, ast.FunctionDef))
    }
    for name in primo.__all__:
        obj = getattr(primo, name)
        if name == "__version__":
            assert isinstance(obj, str)
            continue
        assert name in top, f"{name} is not in {STUBS.name}"
        assert inspect.getdoc(obj), f"{name} has no docstring"


def test_stubbed_methods_exist_and_have_docstrings():
    for node in stub_tree().body:
        if not isinstance(node, ast.ClassDef) or not hasattr(primo, node.name):
            continue
        cls = getattr(primo, node.name)
        if issubclass(cls, BaseException):
            continue
        for item in node.body:
            if isinstance(item, ast.FunctionDef) and item.name != "__init__":
                assert hasattr(cls, item.name), f"{node.name}.{item.name} is stubbed but missing"
                if not item.name.startswith("__"):
                    assert inspect.getdoc(getattr(cls, item.name)), (
                        f"{node.name}.{item.name} has no docstring"
                    )
        stubbed = {i.name for i in node.body if isinstance(i, ast.FunctionDef)}
        public = {n for n in dir(cls) if not n.startswith("_")}
        assert public <= stubbed, f"{node.name}: not stubbed: {sorted(public - stubbed)}"


def test_stubbed_function_parameters_match():
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef) and node.name != "train":
            sig = inspect.signature(getattr(primo, node.name))
            a = node.args
            stubbed = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
            assert list(sig.parameters) == stubbed, node.name


def test_the_example_runs(tmp_path):
    script = PACKAGE / "examples" / "train_and_simulate.py"
    p = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 0, p.stderr
    assert "dispersion" in p.stdout
    assert (tmp_path / "dispersion.csv").is_file()


def test_stubbed_constructor_parameters_match():
    for node in stub_tree().body:
        if not isinstance(node, ast.ClassDef) or not hasattr(primo, node.name):
            continue
        init = [i for i in node.body if isinstance(i, ast.FunctionDef) and i.name == "__init__"]
        if not init or issubclass(getattr(primo, node.name), BaseException):
            continue
        a = init[0].args
        stubbed = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs][1:]  # no self
        sig = inspect.signature(getattr(primo, node.name))
        assert list(sig.parameters) == stubbed, node.name
        kw_only = [p for p, v in sig.parameters.items() if v.kind is v.KEYWORD_ONLY]
        assert kw_only == [x.arg for x in a.kwonlyargs], node.name
