"""The shielded end-to-end policies against the same policies without a shield and against the
planner, paired on the benchmark's episodes: reads ``docs/results/end_to_end.json``,
``shield.json`` and ``planner.json`` (all ``evaluate.py --seed 7``, 200 episodes per level, the
same episodes) and prints, per level, the paired differences (bootstrap 95% CI over episodes and
seeds, ``agents.stats``), collisions, unintended rejections and brakes per 100 steps.

    .venv/bin/python docs/results/scripts/shield_vs_base.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from agents.stats import paired_difference

RESULTS = Path(__file__).resolve().parents[1]


def main() -> None:
    base = json.loads((RESULTS / "end_to_end.json").read_text())
    shield = json.loads((RESULTS / "shield.json").read_text())
    planner = json.loads((RESULTS / "planner.json").read_text())
    for b, s, p in zip(base, shield, planner, strict=True):
        keys = [(r["env_id"], r["seed"], r["episodes"]) for r in (b, s, p)]
        if len(set(keys)) != 1:
            raise SystemExit(f"the three files are not the same episodes: {keys}")
        mp = p["designators"]["planner"]
        mb = b["designators"]["maskable_ppo_brake"]
        ms = s["designators"]["maskable_ppo_brake_shield"]
        rb = np.asarray(mb["returns"]).reshape(3, -1)
        rs = np.asarray(ms["returns"]).reshape(3, -1)
        d = paired_difference(rs, rb)
        dp = paired_difference(rs, np.asarray(mp["returns"]))
        per100 = {
            k: 100 * m[f"{k}_per_episode"] / m["mean_length"]
            for m in (ms,)
            for k in ("restriction_failures", "brakes")
        }
        print(
            f"{s['env_id']}: shield {ms['mean_return']:.1f} vs {mb['mean_return']:.1f}, paired "
            f"{d.mean:+.1f} [{d.ci[0]:+.1f}, {d.ci[1]:+.1f}] {d.verdict}; collision "
            f"{ms['collision_rate']:.2f} vs {mb['collision_rate']:.2f}; per 100 steps "
            f"unintended rejections {per100['restriction_failures']:.1f}, brakes "
            f"{per100['brakes']:.1f}; per seed "
            + ", ".join(f"{x['mean_return']:.1f}" for x in ms["seeds"])
            + f"; vs planner {mp['mean_return']:.1f}: {dp.mean:+.1f} [{dp.ci[0]:+.1f}, "
            f"{dp.ci[1]:+.1f}] {dp.verdict} (planner collision {mp['collision_rate']:.2f})"
        )


if __name__ == "__main__":
    main()
