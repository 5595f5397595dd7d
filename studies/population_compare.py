"""Step 17's population table: the candidate laws' rows (studies/results/population_candidate,
or the population study folders given) beside the baselines' rows (population_baseline, seed 16,
or the folder given: population_seed17 for the held-out seed) on the same arms and tasks, in
population_report's tables; only the arms whose every
case is done in every candidate folder are counted, so a study stopped part way compares like
with like.

    python -m studies.population_compare [--candidates DIR ...] [--baseline DIR] [--out DIR/compare.md]
"""
from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import pyarrow.parquet as pq
import yaml
from soft_arm_study.population_report import tables

ROOT = Path(__file__).resolve().parents[1]
CANDIDATE = ROOT / "studies/results/population_candidate"
BASELINE = ROOT / "studies/results/population_baseline"


def compared_rows(candidates=(CANDIDATE,), baseline=BASELINE) -> tuple[list[dict], int]:
    """(baseline rows then each candidate's rows on the arms every candidate study finished, their
    count)."""
    cands = [pq.read_table(Path(c) / "results.parquet").to_pylist() for c in candidates]
    tasks = set.intersection(*({r["task"] for r in cand} for cand in cands))
    arms = None
    for cand in cands:
        per_arm = Counter(r["arm"] for r in cand if r["task"] in tasks)
        done = {a for a, n in per_arm.items() if n == len(tasks)}
        arms = done if arms is None else arms & done
    base = pq.read_table(Path(baseline) / "results.parquet").to_pylist()
    base_arms = Counter(r["arm"] for r in base if r["task"] in tasks)
    whole = {a for a, n in base_arms.items() if n == max(base_arms.values())}
    arms &= whole   # a baseline stopped part way: its whole arms only
    base = [r for r in base if r["arm"] in arms and r["task"] in tasks]
    return base + [r for cand in cands for r in cand if r["arm"] in arms and r["task"] in tasks], len(arms)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="population_compare", description=__doc__.split("\n\n")[0])
    ap.add_argument("--candidates", type=Path, nargs="+", default=[CANDIDATE],
                    help="population study folders (default: studies/results/population_candidate)")
    ap.add_argument("--baseline", type=Path, default=BASELINE,
                    help="the baselines' population study folder (default: studies/results/population_baseline)")
    ap.add_argument("--out", type=Path, help="default: compare.md in the first candidate folder")
    args = ap.parse_args(argv)
    folders = [c.resolve() for c in args.candidates]
    out = args.out or folders[0] / "compare.md"
    baseline = args.baseline.resolve()
    rows, n = compared_rows(folders, baseline)
    seeds = sorted({yaml.safe_load((c / "study.yaml").read_text())["population"]["seed"] for c in folders})

    def shown(c):
        return str(c.relative_to(ROOT)) if c.is_relative_to(ROOT) else str(c)
    text = (f"# The Step 17 candidates against the baselines (seed {', '.join(map(str, seeds))}, the same {n} arms "
            f"and targets)\n\nMade by `python -m studies.population_compare` from "
            f"{' and '.join(shown(c) for c in folders)} and {shown(baseline)}.\n\n{tables(rows)}\n")
    out.write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
