"""study: run a study file on Dask distributed.

    study FILE [--scheduler tcp://HOST:PORT] [--workers N] [--out DIR] [--limit K]

Every case is checked by the scenario layer before any runs. Finished cases have a row in
DIR/cases/ and are not run again: a study stopped half-way (Ctrl-C, a lost machine) goes on where
it was when started again with the same file and --out. At the end: DIR/results.parquet (one row
a case), the plots and DIR/summary.md (and DIR/failures.md, every failure by cause, for a
population study). Exit 0 when every case has a row (its status says how it
went), 2 for a study that cannot be run (one line naming the field), 130 on Ctrl-C.
"""
from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path

from soft_arm_common.errors import ParameterError

from .cases import Case, expand
from .results import Results
from .study_file import Study, StudyError, load_study


def check_cases(study: Study, cases: list[Case]) -> None:
    """Each case's scenario, built now (StudyError naming the case and the scenario's error)."""
    from .run_case import scenario_of

    for case in cases:
        try:
            scenario_of(study, case)
        except ParameterError as e:
            named = {**{k: case.labels[k] for k in ("arm", "base", "task", "variant", "variant_2")
                        if k in case.labels}, **case.values}
            raise StudyError(f"case {case.index} ({', '.join(f'{k} = {v!r}' for k, v in named.items())}): "
                             f"{e}") from None


def run_study(study: Study, out: Path, scheduler: str | None = None, workers: int | None = None,
              limit: int | None = None, progress: bool = True) -> dict:
    """Run the study's cases not done yet; returns the paths made and the counts by status."""
    from tqdm import tqdm

    from . import report
    from .engine import DaskEngine
    from .run_case import lost_row, run_case

    if study.tune is not None:
        return _tune(study, Path(out), scheduler, workers, progress)
    cases = expand(study)
    if limit is not None:
        cases = cases[:limit]
    check_cases(study, cases)
    results = Results(out, study.path.read_text() if study.path else repr(study))
    done = results.done()
    todo = [c for c in cases if c.id not in done]
    failures = sum(1 for r in results.rows() if r["status"] != "ok" and r["case"] in {c.id for c in cases})
    if todo:
        engine = DaskEngine(scheduler, workers)
        bar = tqdm(total=len(cases), initial=len(cases) - len(todo), desc=study.name, unit="case",
                   disable=not progress, file=sys.stderr, dynamic_ncols=True)
        bar.set_postfix(failed=failures, workers=engine.workers)
        try:
            for case, row in engine.map(run_case, todo, study, out):
                if isinstance(row, BaseException):
                    row = lost_row(study, case, row)
                results.add(row)
                failures += row["status"] != "ok"
                bar.set_postfix(failed=failures, workers=engine.workers)
                bar.update(1)
        finally:
            bar.close()
            engine.close()
    wanted = {c.id for c in cases}
    rows = [r for r in results.rows() if r["case"] in wanted]
    table = results.write_table(rows)
    figures = report.plots(study, rows, Path(out))
    md = Path(out) / "summary.md"
    md.write_text(report.summary(study, rows, figures, table))
    listed = report.failures(study, rows)
    if listed is not None:
        (Path(out) / "failures.md").write_text(listed)
    counts = dict(Counter(r["status"] for r in rows))
    return {"table": table, "summary": md, "figures": figures, "counts": counts, "ran": len(todo),
            "resumed": len(cases) - len(todo)}


def _tune(study: Study, out: Path, scheduler, workers, progress: bool) -> dict:
    """A tuning study (tune.py): the trials and the held-out score, then the table and tuning.md."""
    from tqdm import tqdm

    from . import tune
    from .engine import DaskEngine

    check_cases(study, expand(study)[:1])
    results = Results(out, study.path.read_text() if study.path else repr(study))
    before = len(results.done())
    engine = DaskEngine(scheduler, workers)
    t = study.tune
    per_trial = study.population["size"] * len(study.population["tasks"])
    total = per_trial * (t["trials"] + 1) + 2 * t["held_out"]["size"] * len(study.population["tasks"])
    bar = tqdm(total=total, initial=min(before, total), desc=study.name, unit="case", disable=not progress,
               file=sys.stderr, dynamic_ncols=True)
    try:
        fig = tune.run_tuning(study, out, engine, results, bar)
    finally:
        bar.close()
        engine.close()
    rows = results.rows()
    table = results.write_table(rows)
    md = out / "tuning.md"
    md.write_text(tune.report(study, fig))
    counts = dict(Counter(r["status"] for r in rows))
    return {"table": table, "summary": md, "figures": [], "counts": counts, "ran": len(rows) - before,
            "resumed": before}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="study", description=__doc__.split("\n\n")[0])
    ap.add_argument("file", type=Path, help="the study file (YAML)")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (default: a LocalCluster)")
    ap.add_argument("--workers", type=int, help="LocalCluster workers (default: one per core)")
    ap.add_argument("--out", type=Path, help="the study's folder (default: runs/studies/<name>)")
    ap.add_argument("--limit", type=int, metavar="K", help="the first K cases only (a smoke test)")
    args = ap.parse_args(argv)
    try:
        if args.limit is not None and args.limit < 1:
            raise StudyError(f"--limit {args.limit}: must be >= 1")
        if args.workers is not None and args.workers < 1:
            raise StudyError(f"--workers {args.workers}: must be >= 1")
        study = load_study(args.file)
        out = args.out or Path("runs/studies") / study.name
        r = run_study(study, out, args.scheduler, args.workers, args.limit)
    except ParameterError as e:
        print(f"study: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("study: stopped by SIGINT (Ctrl-C); the finished cases are kept: run the same command to go on",
              file=sys.stderr)
        return 130
    print(f"[study] {study.name}: {r['ran']} cases run, {r['resumed']} done before; "
          + ", ".join(f"{n} {s}" for s, n in r["counts"].items()))
    print(f"  table    {r['table']}")
    print(f"  summary  {r['summary']}")
    for f in r["figures"]:
        print(f"  figure   {f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
