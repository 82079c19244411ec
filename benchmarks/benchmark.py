"""The README's benchmark, regenerated with one command: ``make benchmark``.

Runs every evaluation of the benchmark on the committed models (``evaluate.py --seed 7``:
episodes ``1,070,000 + i``, disjoint from every seed of training, model selection and
validation), writes their JSON (and the figures) to ``docs/results/``, then renders the table
from those files and puts it into ``README.md`` and ``docs/results/README.md`` between the
markers ``<!-- benchmark-table -->`` and ``<!-- /benchmark-table -->``.

The evaluations (each pairs its designators with pursuit on the same episodes):

* ``benchmark.json``: random, pursuit, feasible_search, safety_critic (3 seeds); 200 episodes;
* ``planner.json``: pursuit, planner; 200 episodes;
* ``headroom_oracle.json``: pursuit, oracle (privileged); the first 50 episodes;
* ``end_to_end.json``: pursuit, maskable_ppo_brake (3 seeds; no designator inside); 200;
* ``shield.json``: pursuit, maskable_ppo_brake_shield (the same policies with a learned shield,
  ``agents.shield``; 3 seeds; no designator inside); 200;
* ``from_scratch.json``: pursuit, the shielded policies of the ``maskable_ppo_brake_fast`` preset
  (1M steps + a shield on 1,000 episodes, 6.7-10.8 min per run; 3 seeds); 200;
* ``polar.json``: pursuit, ``ppo_polar`` and ``ppo_polar_shield`` (PPO on the continuous
  ``PolarWaypoints`` action, 1M steps, alone and with its shield; 3 seeds; the table shows the
  shielded row); 200.

``--table-only`` re-renders the table from the JSON files already there; ``--only NAME ...``
runs those evaluations alone, then re-renders; ``--jobs`` runs that many evaluations at once
(each is one process; the returns do not depend on it, the ``ms/decision`` figures do).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
ENVS = (
    "TrajExt/LeaderFollow-v0",
    "TrajExt/LeaderFollowOpen-v0",
    "TrajExt/LeaderFollowCluttered-v0",
)
MODELS = [f"models/LeaderFollow-v0/safety_critic_seed{k}" for k in range(3)]
END_TO_END = [f"models/LeaderFollow-v0/maskable_ppo_brake_seed{k}" for k in range(3)]
SHIELDED = [f"models/LeaderFollow-v0/maskable_ppo_brake_shield_seed{k}" for k in range(3)]
FAST = [f"models/LeaderFollow-v0/maskable_ppo_brake_fast_shield_seed{k}" for k in range(3)]
POLAR = [f"models/LeaderFollow-v0/ppo_polar{s}_seed{k}" for s in ("", "_shield") for k in range(3)]
SEED = 7
START, END = "<!-- benchmark-table -->", "<!-- /benchmark-table -->"

#: JSON file → (evaluate.py arguments after --env, designators in table order)
RUNS: dict[str, tuple[list[str], list[str]]] = {
    "benchmark.json": (
        [
            "--episodes",
            "200",
            "--designators",
            "random",
            "pursuit",
            "feasible_search",
            "--model",
            *MODELS,
            "--plots",
            str(RESULTS),
        ],
        ["random", "pursuit", "feasible_search", "safety_critic"],
    ),
    "planner.json": (["--episodes", "200", "--designators", "pursuit", "planner"], ["planner"]),
    "headroom_oracle.json": (
        ["--episodes", "50", "--designators", "pursuit", "oracle"],
        ["oracle"],
    ),
    "end_to_end.json": (
        ["--episodes", "200", "--designators", "pursuit", "--model", *END_TO_END],
        ["maskable_ppo_brake"],
    ),
    "shield.json": (
        ["--episodes", "200", "--designators", "pursuit", "--model", *SHIELDED],
        ["maskable_ppo_brake_shield"],
    ),
    "from_scratch.json": (
        ["--episodes", "200", "--designators", "pursuit", "--model", *FAST],
        ["maskable_ppo_brake_fast_shield"],
    ),
    "polar.json": (
        ["--episodes", "200", "--designators", "pursuit", "--model", *POLAR],
        ["ppo_polar_shield"],
    ),
}
LABELS = {
    "safety_critic": "safety_critic (3 seeds)",
    "planner": "planner (search, observation only)",
    "oracle": "oracle (privileged; first 50 episodes)",
    "maskable_ppo_brake": "maskable_ppo_brake (3 seeds, network only)",
    "maskable_ppo_brake_shield": "maskable_ppo_brake_shield (3 seeds, networks only)",
    "maskable_ppo_brake_fast_shield": "maskable_ppo_brake_fast, shielded (3 seeds, ≤ 11 min each)",
    "ppo_polar_shield": "ppo_polar (continuous action), shielded (3 seeds, ≤ 12 min each)",
}


def evaluate(name: str) -> float:
    """Run the evaluation that writes ``docs/results/<name>``; returns its wall time [s]."""
    args, _ = RUNS[name]
    cmd = [sys.executable, str(ROOT / "evaluate.py"), "--env", *ENVS, "--seed", str(SEED), *args]
    cmd += ["--json", str(RESULTS / name), "--no-progress-bar"]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"benchmark: {name} failed: {proc.stderr.strip().splitlines()[-1:]}")
    return time.perf_counter() - t0


def _fmt(x: float, signed: bool = False) -> str:
    return f"{x:+.1f}" if signed else f"{x:.1f}"


def _row(env: str, name: str, result: dict[str, Any]) -> str:
    m = result["designators"][name]
    lo, hi = m["ci95_return"]
    cells = [env, LABELS.get(name, name), f"{_fmt(m['mean_return'])} [{_fmt(lo)}, {_fmt(hi)}]"]
    comp = result["comparisons"].get(name)
    if comp is None:
        cells += ["—", "—"]
    else:
        d = comp["paired_difference"]
        verdict = {"better": "**better**", "worse": "**worse**"}.get(d["verdict"], "**on par**")
        cells.append(
            f"{_fmt(d['mean'], True)} [{_fmt(d['ci'][0], True)}, {_fmt(d['ci'][1], True)}] {verdict}"
        )
        cells.append(f"{comp['probability_of_improvement']['probability']:.2f}")
    cells += [
        f"{m['collision_rate']:.2f}",
        f"{m['lost_rate']:.2f}",
        _fmt(m["restriction_failures_per_episode"]),
        # (results written before evaluate.py counted deliberate brakes have none to count)
        _fmt(m.get("brakes_per_episode", 0.0)),
    ]
    cells.append(f"{m['mean_decision_ms']:.2f}")
    return "| " + " | ".join(cells) + " |"


def table(results: dict[str, list[dict[str, Any]]]) -> str:
    """The markdown table of every run's designators, per env in :data:`ENVS` order."""
    head = (
        "| env | designator | return [95% CI] | Δ vs pursuit, paired [95% CI] | P(better) "
        "| collision | lost | rejections/ep | brakes/ep | ms/decision |\n"
        "|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for env in ENVS:
        label = env.split("/")[1]
        for name, (_, shown) in RUNS.items():
            result = next(r for r in results[name] if r["env_id"] == env)
            for designator in shown:
                lines.append(_row(label, designator, result))
                label = ""
    return "\n".join(lines)


def insert(path: Path, text: str) -> None:
    """Replace what lies between the markers in ``path`` with ``text``."""
    doc = path.read_text()
    if doc.count(START) != 1 or doc.count(END) != 1:
        raise SystemExit(f"benchmark: {path} needs one {START} and one {END} marker")
    head, rest = doc.split(START)
    _, tail = rest.split(END)
    path.write_text(f"{head}{START}\n{text}\n{END}{tail}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table-only", action="store_true", help="only re-render the table")
    parser.add_argument("--jobs", type=int, default=2, help="evaluations run at once (default 2)")
    parser.add_argument("--only", nargs="+", choices=sorted(RUNS), help="run only these")
    args = parser.parse_args(argv)
    if args.jobs < 1:
        parser.error(f"--jobs must be >= 1, got {args.jobs}")
    if args.table_only and args.only:
        parser.error("--table-only and --only exclude each other")
    docs = [ROOT / "README.md", RESULTS / "README.md"]
    for path in docs:
        if path.read_text().count(START) != 1:
            parser.error(f"{path} needs one {START} and one {END} marker")
    if not args.table_only:
        names = args.only or list(RUNS)
        with ThreadPoolExecutor(args.jobs) as pool:
            for name, wall in zip(names, pool.map(evaluate, names), strict=True):
                print(f"{name}: {wall / 60:.1f} min")
    results = {name: json.loads((RESULTS / name).read_text()) for name in RUNS}
    text = table(results)
    for path in docs:
        insert(path, text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
