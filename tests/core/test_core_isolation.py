"""``import trajext_gym.core`` stays numpy-only (docs/ARCHITECTURE.md, the layers)."""

from __future__ import annotations

import json
import subprocess
import sys

FORBIDDEN = ("gymnasium", "pymunk", "torch", "pygame", "matplotlib")


def test_core_import_pulls_in_no_heavy_library() -> None:
    code = (
        "import json, sys\n"
        "import trajext_gym.core\n"
        "from trajext_gym.core import ExtensionSolver, run_case\n"
        "run_case('case1', ExtensionSolver())\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    assert loaded == []


def test_the_check_itself_detects_a_heavy_import() -> None:
    """Guard against a vacuous check: the same probe sees matplotlib once it is imported."""
    code = (
        "import json, sys\n"
        "import trajext_gym.core, matplotlib\n"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert "matplotlib" in json.loads(out.stdout.strip().splitlines()[-1])
