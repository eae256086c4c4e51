"""The type stubs describe the module that is there: every class, function, method and attribute the stubs
name exists at run time, everything public at run time is in the stubs, and each has a docstring for help()."""

import ast
from pathlib import Path

import cdsp
from cdsp import _cdsp

STUBS = Path(cdsp.__file__).with_name("_cdsp.pyi")


def stub_names():
    tree = ast.parse(STUBS.read_text())
    classes, functions = {}, set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                    members.add(item.target.id)
            classes[node.name] = members
        elif isinstance(node, ast.FunctionDef):
            functions.add(node.name)
    return classes, functions


def test_stubs_match_the_module():
    classes, functions = stub_names()
    assert STUBS.is_file() and Path(cdsp.__file__).with_name("py.typed").is_file()
    public = {n for n in dir(_cdsp) if not n.startswith("_")}
    assert public == set(classes) | functions, public ^ (set(classes) | functions)
    for name in functions:
        assert callable(getattr(_cdsp, name)) and getattr(_cdsp, name).__doc__, name
    for name, members in classes.items():
        runtime = getattr(_cdsp, name)
        missing = {m for m in members if not hasattr(runtime, m)}
        assert not missing, (name, missing)
        assert runtime.__doc__, name
        if not issubclass(runtime, Exception):
            extra = {m for m in vars(runtime) if not m.startswith("_")} - members
            assert not extra, (name, extra)
            undocumented = {m for m in members if not m.startswith("_") and not getattr(runtime, m).__doc__}
            assert not undocumented, (name, undocumented)
    assert set(cdsp.__all__) == public | {"__version__"}
