"""Helpers of the tests that run the repository's scripts: in a subprocess (:func:`run_script`)
or in this process (:func:`load_script`, :func:`main_error`), and the one-line-error check.

(``tests/`` is on ``sys.path``: pytest puts the directory of the root ``conftest.py`` there.)
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: a PPO preset that trains in seconds (256 steps, evaluated and checkpointed at 128 and 256)
TINY = """
default:
  n_timesteps: 256
  n_envs: 2
  n_steps: 64
  batch_size: 64
  n_epochs: 1
  normalize: true
  eval_freq: 128
  eval_episodes: 1
  checkpoint_freq: 128
  policy_kwargs: {net_arch: [16], activation_fn: tanh}
"""


def run_script(
    script: str | Path,
    *args: str,
    cwd: Path = ROOT,
    env: Mapping[str, str] | None = None,
    timeout: float = 600,
) -> subprocess.CompletedProcess[str]:
    """Run ``python ROOT/script args...`` and capture its output as text.

    The script inherits this process's environment (the BLAS and CPU-dispatch settings of
    ``make test-portable`` included), with ``env``'s variables set on top.
    """
    return subprocess.run(
        [sys.executable, str(ROOT / script), *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, **(env or {})},
    )


def assert_one_line_error(proc: subprocess.CompletedProcess[str], fragment: str) -> str:
    """The process exited with status 2 and one stderr line containing ``fragment``, no
    traceback; returns that line."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    assert "Traceback" not in proc.stderr, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-2000:]
    assert fragment in lines[0], lines[0]
    return lines[0]


def load_script(script: str | Path) -> Any:
    """A script of the repository as a module (its ``main(argv)`` runs in this process)."""
    name = Path(script).stem
    spec = importlib.util.spec_from_file_location(name, ROOT / script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(name, module)  # (dataclasses look their module up)
    spec.loader.exec_module(module)
    return module


def main_error(
    main: Callable[[Sequence[str]], Any], argv: list[str], capsys: pytest.CaptureFixture[str]
) -> str:
    """Run a script's ``main`` through :func:`agents.cli.run_main`; assert exit status 2 (its
    own or argparse's) and one stderr line; return that line."""
    from agents.cli import run_main

    try:
        status = run_main(main, argv)
    except SystemExit as exc:  # argparse's own errors
        status = exc.code
    assert status == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]
