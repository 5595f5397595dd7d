"""Step 17's table (docs/physical_control.md) from studies/results/step17_envelope/results.parquet,
the rows of studies/step17_envelope.yaml, with the columns of step17_envelope_damped and
step17_envelope_filter (the law the population judged) and step17_envelope_design (design:
step17) and step17_envelope_adapt (the physical law's default design, adaptive: step17 with the
scales estimated online) beside them where those studies have run:
one row a change to silicone_hanging, one column a law.
A still target: ||p~||(10 s) / ||p~||(0) and the max over 30-40 s; a moving one: the RMS of ||p~||
after 2 s over the motion's amplitude (and after 10 s, as the issue's sweep rows give it).

    scripts/with_env.sh study studies/step17_envelope.yaml --out studies/results/step17_envelope
    scripts/with_env.sh study studies/step17_envelope_damped.yaml --out studies/results/step17_envelope_damped
    scripts/with_env.sh study studies/step17_envelope_filter.yaml --out studies/results/step17_envelope_filter
    scripts/with_env.sh study studies/step17_envelope_design.yaml --out studies/results/step17_envelope_design
    scripts/with_env.sh study studies/step17_envelope_adapt.yaml --out studies/results/step17_envelope_adapt
    python -m studies.step17_envelope     # writes table.md beside the first results.parquet
"""
from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "studies/results/step17_envelope"
DAMPED = ROOT / "studies/results/step17_envelope_damped"
FILTER = ROOT / "studies/results/step17_envelope_filter"
DESIGN = ROOT / "studies/results/step17_envelope_design"
ADAPT = ROOT / "studies/results/step17_envelope_adapt"
VENTED = ROOT / "studies/results/step17_envelope_vented"
COLUMNS = (DAMPED, FILTER, DESIGN, ADAPT, VENTED)   # the studies whose columns follow step17_envelope's, in this order
# a column's title where its variant's name (part of its cases' ids) says less than it now is
TITLES = {"the default design": "design: step17 (the default until adaptive)",
          "the design, adapt 2 s": "design: adaptive (step17 with adapt 2 s; the default until adaptive_at_p_min)",
          "the design, adapt 2 s, at_p_min": "the default design (adaptive_at_p_min: adaptive with at_p_min)"}


def cell(r: dict) -> str:
    """One case's figure, as the table gives it."""
    if r["status"] != "ok":
        return f"{r['status']}: {r['error'][:60]}"
    if r["motion_amplitude"]:
        text = f"RMS {100 * r['p_err_rms_rel']:.3g} %"
        if r["t_final"] > 10:
            text += f" (after 10 s {100 * r['p_err_rms_after_10s'] / r['motion_amplitude']:.3g} %)"
        return text
    return f"{100 * r['p_err_ratio_10s']:.3g} % at 10 s, max 30-40 s {100 * r['p_err_ratio_max_last_10s']:.3g} %"


def table(rows: list[dict], *more: list[dict]) -> str:
    """The Markdown table of a study's rows, with the columns of more studies' rows after its own."""
    rows = [r for part in (rows, *more) for r in sorted(part, key=lambda r: r["index"])]
    laws = list(dict.fromkeys(r["variant"] for r in rows))
    changes = list(dict.fromkeys(r["variant_2"] for r in rows))
    by = {(r["variant"], r["variant_2"]): r for r in rows}
    titles = [TITLES.get(law, law) for law in laws]
    lines = ["| change to silicone_hanging | " + " | ".join(titles) + " |", "|---|" + "---|" * len(laws)]
    lines += [f"| {c} | " + " | ".join(cell(by[law, c]) if (law, c) in by else "-" for law in laws) + " |"
              for c in changes]
    return "\n".join(lines)


def main() -> int:
    parts = [pq.read_table(d / "results.parquet").to_pylist() for d in (RESULTS, *COLUMNS)
             if (d / "results.parquet").exists()]
    text = table(*parts)
    (RESULTS / "table.md").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
