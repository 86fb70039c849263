"""The package as a user meets it: version, constants, the stubs, the exception hierarchy, the CLI."""

from __future__ import annotations

import ast
import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

import solero
from solero import _core
from solero.cli import main

PKG = Path(solero.__file__).resolve().parent


def test_version_and_wheel_order():
    assert solero.__version__ == _core.__version__
    assert solero.WHEEL_NAMES == ("front", "front_left", "front_right", "rear_left", "rear_right", "rear")
    assert (PKG / "py.typed").is_file()


def test_exceptions_subclass_the_builtins():
    assert issubclass(solero.InputError, ValueError) and issubclass(solero.InputError, solero.SoleroError)
    assert issubclass(solero.FileFormatError, ValueError)


def stub_names():
    tree = ast.parse((PKG / "_core.pyi").read_text())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    consts = {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign)} - {"F64", "I64"}
    return funcs, consts


def stub_classes():
    tree = ast.parse((PKG / "_core.pyi").read_text())
    return {n.name: n for n in tree.body if isinstance(n, ast.ClassDef)}


def test_stub_matches_the_extension():
    funcs, consts = stub_names()
    classes = stub_classes()
    public = {n for n in dir(_core) if not n.startswith("_")}
    ext_classes = {n for n in public if isinstance(getattr(_core, n), type)}
    ext_funcs = {n for n in public if callable(getattr(_core, n))} - ext_classes
    ext_consts = {n for n in public if not callable(getattr(_core, n))} | {"__version__"}
    assert set(funcs) == ext_funcs, "functions of _core.pyi and of the extension differ"
    assert set(classes) == ext_classes, "classes of _core.pyi and of the extension differ"
    assert consts == ext_consts
    for name, node in classes.items():
        stub_members = {n.name for n in node.body if isinstance(n, ast.FunctionDef)} - {"__init__"}
        ext_members = {m for m in dir(getattr(_core, name)) if not m.startswith("_")}
        assert stub_members == ext_members, f"{name}: stub members differ from the extension's"
        assert ast.get_docstring(node), f"{name} has no docstring in the stub"
    for name, node in funcs.items():
        sig = inspect.signature(getattr(_core, name))
        stub_params = [a.arg for a in node.args.args]
        assert stub_params == list(sig.parameters), f"{name}: stub parameters {stub_params} != {list(sig.parameters)}"
        assert ast.get_docstring(node), f"{name} has no docstring in the stub"


def _stub_defaults(node: ast.FunctionDef) -> dict[str, object]:
    args = node.args.args[len(node.args.args) - len(node.args.defaults) :]
    return {a.arg: ast.literal_eval(d) for a, d in zip(args, node.args.defaults, strict=True)}


def test_odometry_defaults_agree_everywhere():
    """Every odometry setting's default is written in the Rust ``Default``, the two pyo3 signatures,
    the two stub entries and ``solero.odometry``'s signature: all six say the same."""
    from solero import odometry

    rust = _core.odometry_default_settings()
    settings = set(rust) - {"method"}
    funcs, _ = stub_names()
    init = next(n for n in stub_classes()["Odometry"].body if isinstance(n, ast.FunctionDef) and n.name == "__init__")
    places = {
        "_core.odometry_run": dict(inspect.signature(_core.odometry_run).parameters),
        "_core.Odometry": dict(inspect.signature(_core.Odometry).parameters),
        "solero.odometry.run_with_contacts": dict(inspect.signature(odometry.run_with_contacts).parameters),
    }
    defaults = {name: {k: p.default for k, p in params.items()} for name, params in places.items()}
    defaults["_core.pyi odometry_run"] = _stub_defaults(funcs["odometry_run"])
    defaults["_core.pyi Odometry.__init__"] = _stub_defaults(init)
    for place, values in defaults.items():
        missing = settings - set(values)
        assert not missing, f"{place} takes no {sorted(missing)}"
        for key in settings:
            assert values[key] == rust[key], (
                f"{place}: {key} defaults to {values[key]!r}, the Rust default is {rust[key]!r}"
            )
    keys = ("_core.Odometry", "_core.pyi Odometry.__init__", "solero.odometry.run_with_contacts")
    methods = [defaults[k]["method"] for k in keys]
    assert methods == [rust["method"]] * 3, methods


def test_wrong_python_types_never_panic():
    """Every extension function given junk raises a Python exception (no Rust panic crosses)."""
    funcs, _ = stub_names()
    junk = [None, "x", 3, [[1, 2]], {"a": 1}]
    for name, node in funcs.items():
        f = getattr(_core, name)
        nargs = len([a for a in node.args.args]) - len(node.args.defaults)
        if nargs == 0:
            continue  # nothing to give junk to
        for j in junk:
            with pytest.raises((TypeError, ValueError)):
                f(*([j] * nargs))


def test_cli_reproduce_writes_a_report(tmp_path):
    out = tmp_path / "report"
    assert main(["reproduce", "--quick", "--out", str(out), "--no-progress"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert {"provenance", "claims", "experiments"} <= set(metrics)
    ids = [c["id"] for c in metrics["claims"]]
    assert len(ids) == len(set(ids)) == len(solero.experiments.PAPER_CLAIMS)
    for c in metrics["claims"]:
        assert c["measured"] and c["verdict"] in ("holds", "does not hold", "not judged")
    html = (out / "index.html").read_text()
    md = (out / "report.md").read_text()
    for c in metrics["claims"]:
        assert c["id"] in html and c["id"] in md
    assert metrics["provenance"]["solero_version"] == solero.__version__


def test_cli_errors_and_help(capsys):
    assert main(["reproduce", "--only", "no_such_experiment", "--out", "/nonexistent/never"]) == 2
    assert "unknown experiment" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    assert "reproduce" in capsys.readouterr().out
    assert main(["experiments"]) == 0


def test_console_script_is_installed():
    out = subprocess.run([sys.executable, "-m", "solero.cli", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"solero {solero.__version__}"


def test_ci_runs_the_readme_test_command_verbatim():
    """README command (2) is the line .ci/run executes, character for character."""
    repo = Path(__file__).resolve().parent.parent
    readme = (repo / "README.md").read_text()
    blocks = [b.split("```", 1)[0].strip() for b in readme.split("```sh\n")[1:]]
    assert len(blocks) == 2, "the README has exactly two set-up commands"
    ci = (repo / ".ci" / "run").read_text().splitlines()
    assert blocks[1] in ci
    assert blocks[0].endswith("solero reproduce --out solero-report")


def test_the_extension_is_built_for_the_stable_abi():
    """One wheel serves every CPython >= 3.10 (pyo3's abi3-py310): the installed wheel's tag says
    abi3 and the extension module is ``_core.abi3.so``. Checked on an install from a wheel (as
    ``pip install .`` makes); a development copy of the module has no wheel to check."""
    import importlib.metadata as md

    origin = Path(solero.__file__).resolve().parent
    try:
        dist = md.distribution("solero")
    except md.PackageNotFoundError:
        pytest.skip("solero is not installed from a wheel (no distribution metadata)")
    files = [f for f in (dist.files or []) if f.name.startswith("_core.") and f.suffix == ".so"]
    if not files or Path(dist.locate_file(files[0])).resolve().parent != origin:
        pytest.skip(f"the imported solero ({origin}) is not the installed wheel's")
    wheel = dist.read_text("WHEEL") or ""
    tags = [line.split(":", 1)[1].strip() for line in wheel.splitlines() if line.startswith("Tag:")]
    assert tags and all("-abi3-" in t for t in tags), tags
    assert Path(_core.__file__).name == "_core.abi3.so", _core.__file__
