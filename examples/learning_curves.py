"""Learning curves over training seeds, with 95% CIs, from ``train.py`` run folders.

Example::

    python examples/learning_curves.py runs/ppo_s0 runs/ppo_s1 runs/ppo_s2 \\
        runs/mppo_s0 runs/mppo_s1 runs/mppo_s2 --out docs/results/learning_curves.png

Runs are grouped by the designator name in their ``manifest.json`` (the seeds of one preset form
one curve). The score at a step is the mean return of that EvalCallback evaluation (its episodes,
env and reward as configured for training); the band is a Student-t 95% CI across the seeds
(``agents.stats.learning_curves``). ``--json`` also writes the curves.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from agents.cli import parse_args, run_main


@dataclass
class CurveArgs:
    """Command-line arguments of ``learning_curves.py``."""

    runs: list[str] = field(default_factory=list, metadata={"help": "train.py run folders"})
    out: str = field(default="learning_curves.png", metadata={"help": "PNG to write"})
    json: str | None = field(default=None, metadata={"help": "also write the curves as JSON"})
    title: str | None = field(default=None, metadata={"help": "figure title"})

    def __post_init__(self) -> None:
        if not self.runs:
            raise ValueError("--runs: name at least one train.py run folder")
        for run in self.runs:
            if not (Path(run) / "eval" / "evaluations.npz").is_file():
                raise ValueError(f"--runs: {run} has no eval/evaluations.npz (EvalCallback log)")
        if Path(self.out).is_dir():
            raise ValueError(f"--out {self.out} is a directory; name a .png file")


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(CurveArgs, __doc__.splitlines()[0], argv)
    from agents.bundle import read_bundle
    from agents.stats import learning_curves, plot_learning_curves

    groups: dict[str, list[str]] = {}
    for run in args.runs:
        groups.setdefault(read_bundle(run).name, []).append(run)
    curves = {name: learning_curves(runs) for name, runs in groups.items()}
    path = plot_learning_curves(curves, args.out, title=args.title)
    if args.json:
        Path(args.json).write_text(json.dumps(curves, indent=2))
    print(f"wrote {path} ({', '.join(f'{k}: {len(v)} seeds' for k, v in groups.items())})")
    return 0


if __name__ == "__main__":
    sys.exit(run_main(main))
