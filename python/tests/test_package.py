"""The package's surface: the type stubs match the native module, the
example script runs, and the exceptions are where the docs say."""

import ast
import pathlib
import subprocess
import sys

import pytest

import flexjoint as fj
from flexjoint import _flexjoint

STUBS = pathlib.Path(fj.__file__).with_name("_flexjoint.pyi")


def stub_classes():
    tree = ast.parse(STUBS.read_text())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name not in ("ControllerLike",):
            members = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
            members |= {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
            yield node.name, members


def test_the_stubs_name_what_the_module_has():
    assert STUBS.is_file()
    names = list(stub_classes())
    assert {n for n, _ in names} >= {"Robot", "Scenario", "RunResult", "Plant", "Observer", "Controller", "Sweep"}
    for cls, members in names:
        runtime = getattr(_flexjoint, cls)
        for m in members:
            if m.startswith("__") and m != "__len__" and m != "__init__":
                continue
            if m == "__init__" or issubclass(runtime, BaseException):
                continue  # exception attributes are set per instance
            assert hasattr(runtime, m), f"{cls}.{m} is in the stubs but not in the module"
    tree = ast.parse(STUBS.read_text())
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert all(hasattr(_flexjoint, f) for f in functions)


def test_docstrings_are_there():
    for obj in (fj.Robot, fj.Robot.mass_matrix, fj.Scenario.run, fj.Scenario.from_file, fj.identify, fj.sweep):
        assert obj.__doc__ and len(obj.__doc__) > 20, obj


def test_exception_hierarchy():
    assert issubclass(fj.InputError, fj.FlexjointError)
    assert issubclass(fj.DivergedError, fj.FlexjointError)
    assert fj.InputError.__module__ == "flexjoint"


def test_the_example_reproduces_the_tracking_figure(root, tmp_path):
    pytest.importorskip("matplotlib")
    script = root / "python" / "examples" / "paper_tracking.py"
    p = subprocess.run(
        [sys.executable, str(script), "--out", str(tmp_path), "--duration", "2.0"],
        capture_output=True, text=True,
    )
    assert p.returncode == 0, p.stderr
    png = tmp_path / "paper_tracking.png"
    assert png.is_file() and png.stat().st_size > 20_000
    assert (tmp_path / "run" / "trace.csv").is_file()
