"""A study's results: one JSON row a finished case (cases/<id>.json, written atomically, so a
study stopped half-way resumes where it was), and the table of all rows as one Parquet file
(results.parquet: axis values, metrics, wall time, status, error)."""
from __future__ import annotations

import json
import math
from pathlib import Path

from .study_file import StudyError

STUDY_COPY = "study.yaml"


class Results:
    def __init__(self, out: Path, study_text: str):
        """out: the study's folder. A folder of another study (its study.yaml differs) is refused."""
        self.out = Path(out)
        self.folder = self.out / "cases"
        copy = self.out / STUDY_COPY
        if copy.exists() and copy.read_text() != study_text:
            raise StudyError(f"--out {self.out}: holds another study (its {STUDY_COPY} differs); resume takes the "
                             f"same study file, or give a new --out")
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            copy.write_text(study_text)
        except OSError as e:
            raise StudyError(f"--out {self.out}: cannot write there ({e.strerror or e})") from None

    def done(self) -> set[str]:
        """The ids of the cases with a row (finished: ok or not)."""
        return {p.stem for p in self.folder.glob("*.json")}

    def add(self, row: dict) -> None:
        tmp = self.folder / f"{row['case']}.json.tmp"
        tmp.write_text(json.dumps(row, default=float))
        tmp.replace(self.folder / f"{row['case']}.json")

    def rows(self) -> list[dict]:
        return sorted((json.loads(p.read_text()) for p in self.folder.glob("*.json")), key=lambda r: r["index"])

    def write_table(self, rows: list[dict]) -> Path:
        """results.parquet, one row a case, columns in the rows' order."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        columns = list(dict.fromkeys(k for r in rows for k in r))
        data = {c: [r.get(c) for r in rows] for c in columns}
        for c, values in data.items():   # a numeric column keeps NaN for a failed case
            if all(v is None or isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
                data[c] = [math.nan if v is None else v for v in values]
        path = self.out / "results.parquet"
        pq.write_table(pa.table(data), path)
        return path
