"""study-migrate: keep a study folder's rows when its study file is edited without changing what
its cases run, e.g. a variant's setting pinned to the value it had when a default changes
(controller.physical.design: step10, when the physical law's default became Step 17's design).

    study-migrate FILE --out DIR [--check K]

A case's id hashes its overrides, so such an edit gives every case of the variant a new id, and
the folder (whose study.yaml is the old text) refuses the new file. This matches the old file's
cases (DIR/study.yaml) to the new file's by their place in the study, refuses unless each pair
has the same arm, task, base, variant names and axis values, gives each row its new id (its JSON
and the table's case column; every other cell stays) and writes the new text to DIR/study.yaml.
--check K first runs K of the cases that move again (evenly spread over them, in process) and
compares the status, the error and every metric with their rows, bitwise; when one differs it
names it, leaves the folder as it was and exits 1 (run with the kernels the rows were computed
on, e.g. OPENBLAS_CORETYPE, docs/studies.md). Exit 0 when done, 2 for a folder or file that
cannot be migrated (one line naming why).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

from soft_arm_common.errors import ParameterError

from .cases import Case, expand
from .results import STUDY_COPY, Results
from .study_file import Study, StudyError, load_study

__all__ = ["Plan", "apply", "check_rows", "main", "plan"]


@dataclass(frozen=True)
class Plan:
    """A migration worked out, nothing moved yet: each row (by its id now) with the new study's
    case it is the row of."""

    study: Study
    out: Path
    rows: dict    # id now -> row
    cases: dict   # id now -> the new study's case

    @property
    def moving(self) -> list:
        """The new study's cases whose row changes id, in study order."""
        return sorted((c for i, c in self.cases.items() if c.id != i), key=lambda c: c.index)


def _same_run(old: Case, new: Case) -> str | None:
    """Why two cases at the same place are not the same run, or None."""
    for k in sorted(set(old.labels) | set(new.labels)):
        if old.labels.get(k) != new.labels.get(k):
            return f"{k} {old.labels.get(k)!r} -> {new.labels.get(k)!r}"
    if old.values != new.values:
        return f"axis values {old.values} -> {new.values}"
    return None


def plan(study: Study, out: Path) -> Plan:
    """Match DIR's rows to `study`'s cases (StudyError naming the first case that is not the same
    run, or a row of no case of either file). A row already under its new id stays."""
    out = Path(out)
    copy = out / STUDY_COPY
    if not copy.is_file():
        raise StudyError(f"--out {out}: no {STUDY_COPY} there (not a study's folder)")
    old_cases, new_cases = expand(load_study(copy)), expand(study)
    if len(old_cases) != len(new_cases):
        raise StudyError(f"{study.path}: {len(new_cases)} cases, the folder's study {len(old_cases)}: not the same "
                         f"study")
    of = {n.id: n for n in new_cases}
    for o, n in zip(old_cases, new_cases, strict=True):
        why = _same_run(o, n)
        if why is not None:
            raise StudyError(f"case {o.index}: not the same run in {study.path} ({why})")
        of[o.id] = n
    rows = {r["case"]: r for r in (json.loads(p.read_text()) for p in sorted((out / "cases").glob("*.json")))}
    for i in rows:
        if i not in of:
            raise StudyError(f"--out {out}: row {i} is no case of its {STUDY_COPY} nor of {study.path}")
    return Plan(study, out, rows, {i: of[i] for i in rows})


def apply(p: Plan) -> tuple[int, int]:
    """Move the rows to their new ids (JSON and the table's case column) and the new text to
    DIR/study.yaml: (moved, kept). Each row is written under its new id before the old one goes,
    and study.yaml changes last, so a stop loses no row and the same command goes on."""
    copy = p.out / STUDY_COPY
    results = Results(p.out, copy.read_text())
    moved = 0
    for i, case in p.cases.items():
        if case.id != i:
            results.add({**p.rows[i], "case": case.id})
            (p.out / "cases" / f"{i}.json").unlink()
            moved += 1
    _renamed_table(p.out / "results.parquet", {i: c.id for i, c in p.cases.items()})
    copy.write_text(p.study.path.read_text() if p.study.path else repr(p.study))
    return moved, len(p.cases) - moved


def _renamed_table(path: Path, ids: dict) -> None:
    """results.parquet with its case column moved to the new ids, every other cell as it was (the
    reports beside it name no case id, and stay)."""
    if not path.is_file():
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    cases = [ids.get(c, c) for c in table.column("case").to_pylist()]
    pq.write_table(table.set_column(table.schema.get_field_index("case"), "case", pa.array(cases)), path)


def _equal(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))


def check_rows(p: Plan, k: int, cases: list[Case] | None = None) -> list[str]:
    """Run k of the moving cases (or of `cases`; none moving: of every case with a row) again,
    evenly spread, in process, and compare the status, the error and every metric with the row,
    bitwise: the differences, one line a case ([] when each is the row)."""
    from .run_case import run_case

    pool = cases if cases is not None else (p.moving or sorted(p.cases.values(), key=lambda c: c.index))
    row_of = {c.id: p.rows[i] for i, c in p.cases.items()}
    picked = {c.id: c for c in (pool[round(j * (len(pool) - 1) / max(k - 1, 1))] for j in range(min(k, len(pool))))}
    lines = []
    for case in picked.values():
        again, row = run_case(p.study, p.out, case), row_of[case.id]
        diff = [m for m in ("status", "error", *p.study.metrics) if not _equal(again.get(m), row.get(m))]
        named = ", ".join(f"{key} {case.labels[key]}" for key in ("arm", "task", "variant") if key in case.labels)
        if diff:
            lines.append(f"case {case.index} ({named}): differs in {', '.join(diff)} (e.g. {diff[0]} "
                         f"{row.get(diff[0])!r} -> {again.get(diff[0])!r})")
        else:
            print(f"[study-migrate] case {case.index} ({named}): bitwise the row", flush=True)
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="study-migrate", description=__doc__.split("\n\n")[0])
    ap.add_argument("file", type=Path, help="the edited study file (YAML)")
    ap.add_argument("--out", type=Path, required=True, help="the study's folder")
    ap.add_argument("--check", type=int, default=0, metavar="K", help="run K moved cases again and compare")
    args = ap.parse_args(argv)
    try:
        if args.check < 0:
            raise StudyError(f"--check {args.check}: must be >= 0")
        study = load_study(args.file)
        p = plan(study, args.out)
    except ParameterError as e:
        print(f"study-migrate: {e}", file=sys.stderr)
        return 2
    diff = check_rows(p, args.check) if args.check else []
    for line in diff:
        print(f"study-migrate: {line}", file=sys.stderr)
    if diff:
        print(f"study-migrate: {args.out} left as it was", file=sys.stderr)
        return 1
    moved, kept = apply(p)
    print(f"[study-migrate] {study.name}: {moved} rows moved to their new ids, {kept} kept")
    return 0


if __name__ == "__main__":
    sys.exit(main())
