"""The package layout (docs/develop.md): no import cycles, no private name used outside its
module, a runtime controller that imports nothing from synth, and a light ``import synth``."""
import ast
import subprocess
import sys

import pytest

from tests.fixtures import ROOT

HEAVY = ("sympy", "scipy", "cvxpy", "casadi", "matplotlib")


def test_no_import_cycles_and_no_private_names_across_modules():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "import_graph.py")],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "import cycles (strongly connected components, imports inside functions counted): 0" in r.stdout
    assert "private names used outside their module: 0" in r.stdout


def test_runtime_imports_only_the_standard_library():
    """synth/deploy/runtime.py is to be ported as is: standard library only (numpy inside
    Controller.state_space, an analysis helper, is the one exception)."""
    tree = ast.parse((ROOT / "synth" / "deploy" / "runtime.py").read_text())
    top = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            top |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"relative import in runtime.py: line {node.lineno}"
            top.add(node.module.split(".")[0])
    assert top - {"numpy"} <= set(sys.stdlib_module_names) | {"__future__"}, top


def _loaded_after(code: str) -> list[str]:
    probe = "\nimport sys\nprint(' '.join(m for m in %r if m in sys.modules))" % (HEAVY,)
    r = subprocess.run([sys.executable, "-c", code + probe], capture_output=True, text=True,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines()[-1].split() if r.stdout.strip() else []


def test_import_synth_loads_no_heavy_module():
    assert _loaded_after("import synth") == []


@pytest.mark.parametrize("argv", [["--help"], ["check", "--help"], ["synthesize", "--help"]])
def test_cli_help_loads_no_heavy_module(argv):
    code = ("import sys\nsys.argv = ['synth'] + %r\nfrom synth.cli import app\n"
            "try:\n    app(standalone_mode=True)\nexcept SystemExit:\n    pass" % (argv,))
    assert _loaded_after(code) == []


def test_lazy_public_api():
    import synth
    from synth.certification.certify import certify
    from synth.synthesis.synthesize import synthesize

    assert synth.synthesize is synthesize and synth.certify is certify
    assert set(synth.__all__) <= set(dir(synth))
    for name in synth.__all__:
        assert getattr(synth, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nonexistent'"):
        synth.nonexistent


# docs/develop.md: a module imports only from its own subpackage and the layers above it.
LAYERS = ["errors", "status", "display", "units", "model", "spec", "certification", "deploy", "plot", "synthesis", "sim",
          "paper", "report", "sweep", "cli"]


def test_imports_go_up_the_layers():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "import_graph.py"), "--edges"],
                       capture_output=True, text=True, cwd=ROOT, check=True)
    wrong = []
    for line in r.stdout.splitlines():
        a, b = ((m.split(".") + [""])[1] for m in line.split(" -> "))
        if a in LAYERS and b in LAYERS and LAYERS.index(b) > LAYERS.index(a):
            wrong.append(line)
    assert not wrong, wrong


MAX_FUNCTION_LINES = 100


def long_functions(folder=ROOT / "synth", limit: int = MAX_FUNCTION_LINES) -> list[tuple[int, str]]:
    """(lines, "path:line name") of every function or method under ``folder`` longer than
    ``limit`` lines (decorators excluded, docstring included: from ``def`` to its last line)."""
    out = []
    for path in sorted(folder.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > limit:
                    out.append((n, f"{path.relative_to(folder)}:{node.lineno} {node.name}"))
    return sorted(out, reverse=True)


def test_no_function_over_100_lines():
    assert long_functions() == []


def test_long_function_check_can_fail(tmp_path):
    """A 101-line function (and a 101-line method) is reported, a 100-line one is not."""
    (tmp_path / "m.py").write_text("def ok():\n" + "    x = 1\n" * 99 + "\n\ndef long():\n"
                                   + "    x = 1\n" * 100 + "\n\nclass C:\n    def meth(self):\n"
                                   + "        x = 1\n" * 100)
    assert long_functions(tmp_path) == [(101, "m.py:207 meth"), (101, "m.py:103 long")]
