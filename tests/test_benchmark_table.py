"""The benchmark table in README.md and docs/results/README.md is what ``make benchmark``
renders from the committed ``docs/results/*.json`` (so a new row cannot be pasted by hand)."""

from __future__ import annotations

import json

from _scripts import ROOT, load_script


def test_the_readme_tables_are_rendered_from_the_committed_results() -> None:
    bench = load_script("benchmarks/benchmark.py")
    results = {name: json.loads((bench.RESULTS / name).read_text()) for name in bench.RUNS}
    text = bench.table(results)
    for path in (ROOT / "README.md", bench.RESULTS / "README.md"):
        doc = path.read_text()
        inside = doc.split(bench.START)[1].split(bench.END)[0]
        assert inside.strip() == text.strip(), path
