"""The fixture generator is an optional part: its third-party needs are pyproject's `synth`
extra, the rest of the toolkit imports without them, and its commands name the extra when
it is absent (they stopped with a ModuleNotFoundError traceback from deep inside before).

"Absent" is made real in a child interpreter: ``sys.modules[name] = None`` makes every
import of ``name`` fail there, as in a venv without the package.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tomllib
from pathlib import Path

from pipeline.synth import EXTRA_MODULES

REPO = Path(__file__).resolve().parents[2]

WITHOUT_EXTRA = "import sys\nfor m in {modules!r}:\n    sys.modules[m] = None\n"


def _run(code: str) -> subprocess.CompletedProcess:
    prologue = WITHOUT_EXTRA.format(modules=sorted(EXTRA_MODULES.values()))
    return subprocess.run([sys.executable, "-c", prologue + code], capture_output=True, text=True, cwd=REPO,
                          timeout=300)


def test_extra_lists_what_the_generator_checks():
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    names = sorted(re.match(r"[A-Za-z0-9_.-]+", req).group(0).lower() for req in extras["synth"])
    assert names == sorted(EXTRA_MODULES)
    main = [re.match(r"[A-Za-z0-9_.-]+", req).group(0).lower()
            for req in tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]]
    assert not set(main) & set(EXTRA_MODULES), "a synth-extra package is also a main dependency"


def test_toolkit_imports_without_the_extra():
    """Every module of pipeline/ (but pipeline/synth), stages/ and schemas/ imports."""
    res = _run(
        "import importlib, pkgutil\n"
        "done = []\n"
        "def walk(name):\n"
        "    module = importlib.import_module(name)\n"
        "    done.append(name)\n"
        "    for info in pkgutil.iter_modules(getattr(module, '__path__', [])):\n"
        "        if f'{name}.{info.name}' != 'pipeline.synth':\n"
        "            walk(f'{name}.{info.name}')\n"
        "for top in ('pipeline', 'stages', 'schemas'):\n"
        "    walk(top)\n"
        "assert 'pipeline.synth.bodies' not in sys.modules\n"
        "print(len(done), 'modules')\n"
    )
    assert res.returncode == 0, res.stderr[-3000:]
    n = int(res.stdout.split()[0])
    print(f"\nimported {n} modules with {sorted(EXTRA_MODULES)} absent")
    assert n > 50


def test_synth_commands_name_the_extra(tmp_path):
    commands = ("synth-bodies", "synth-sources", "synth-preview")
    res = _run(  # one process for the three (each run imports the toolkit anew otherwise)
        "from stages.cli import app\n"
        f"for command in {commands!r}:\n"
        "    print('@@', command, file=sys.stderr, flush=True)\n"
        "    try:\n"
        f"        app([command, '--out', {str(tmp_path / 'out')!r}])\n"
        "    except SystemExit as end:\n"
        "        print('@@ exit', end.code, file=sys.stderr, flush=True)\n"
    )
    runs = res.stderr.split("@@ ")[1:]
    assert [r.split()[0] for r in runs[::2]] == list(commands), res.stderr[-3000:]
    for command, message, end in zip(commands, runs[::2], runs[1::2], strict=True):
        assert end.split() == ["exit", "1"], (command, res.stderr[-2000:])
        assert "'synth' extra" in message and "pip install -e '.[synth]'" in message, message[-2000:]
        assert "Traceback" not in message, message[-2000:]
    assert not (tmp_path / "out").exists()
