"""A study's plots (PNG) and summary (Markdown): a scatter per pair of axes coloured by the first
metric (a line over the values of a single axis), a histogram per metric for a random or Latin
hypercube design (Monte Carlo), and summary.md with the counts by status, each metric's range,
the best case and every failure; for a population study, failures.md (every case that fails its
criterion, by cause)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .study_file import Study


def _finite(rows, key):
    return np.array([r[key] if isinstance(r.get(key), (int, float)) else math.nan for r in rows], dtype=float)


def _save(fig, path: Path, made: list) -> None:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    made.append(path)


def plots(study: Study, rows: list[dict], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    ok = [r for r in rows if r["status"] == "ok"]
    metric = study.metrics[0]
    fields = [a.field for a in study.axes]
    numeric = [f for f in fields if all(isinstance(r.get(f), (int, float)) for r in rows)]
    if len(numeric) == 1 and ok:
        f = numeric[0]
        order = np.argsort(_finite(ok, f))
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(_finite(ok, f)[order], _finite(ok, metric)[order], "o-")
        ax.set_xlabel(f)
        ax.set_ylabel(metric)
        ax.set_title(f"{study.name}: {metric} over {f}")
        _save(fig, out / f"fig_{metric}_over_{f}.png", made)
    for i, fx in enumerate(numeric):
        for fy in numeric[i + 1:]:
            fig, ax = plt.subplots(figsize=(6, 4.5))
            if ok:
                c = _finite(ok, metric)
                positive = np.all(c[np.isfinite(c)] > 0) and np.isfinite(c).any()
                sc = ax.scatter(_finite(ok, fx), _finite(ok, fy), c=np.log10(c) if positive else c, cmap="viridis")
                fig.colorbar(sc, ax=ax, label=f"log10 {metric}" if positive else metric)
            bad = [r for r in rows if r["status"] != "ok"]
            if bad:
                ax.scatter(_finite(bad, fx), _finite(bad, fy), marker="x", color="red", label="failed")
                ax.legend()
            ax.set_xlabel(fx)
            ax.set_ylabel(fy)
            ax.set_title(f"{study.name}: {metric}")
            _save(fig, out / f"fig_{metric}_{fx}_{fy}.png", made)
    if study.design != "grid" and ok:
        for m in study.metrics:
            v = _finite(ok, m)
            v = v[np.isfinite(v)]
            if not v.size:
                continue
            fig, ax = plt.subplots(figsize=(6, 4))
            ax.hist(v, bins=max(5, min(40, v.size // 3)))
            ax.set_xlabel(m)
            ax.set_ylabel("cases")
            ax.set_title(f"{study.name}: {m} over {v.size} cases")
            _save(fig, out / f"fig_hist_{m}.png", made)
    return made


def failures(study: Study, rows: list[dict]) -> str | None:
    """failures.md of a population study: every case that fails its task's criterion, by cause
    (population_report.failure_list); None for other studies."""
    if study.population is None:
        return None
    from .population_report import failure_list

    return (f"# Study {study.name}: every failure, by cause\n\nThe criteria and the causes: "
            f"soft_arm_study/population_report.py (criteria_of, cause_of); the counts: summary.md.\n\n"
            f"{failure_list(rows)}\n")


def summary(study: Study, rows: list[dict], figures: list[Path], table: Path) -> str:
    by_status = {s: sum(1 for r in rows if r["status"] == s) for s in dict.fromkeys(r["status"] for r in rows)}
    bases = ", ".join(f"`{p.name}`" for p in ([p for _, p in study.bases] or [study.base]))
    lines = [f"# Study {study.name}", "", study.description or "", "",
             f"Base scenario {bases}, design `{study.design}`, mode `{study.mode}`, "
             f"{len(rows)} cases: " + ", ".join(f"{n} {s}" for s, n in by_status.items()) + ".",
             f"Table: `{table.name}` (one row a case). Wall time per case: median "
             f"{np.median([r['wall_time'] for r in rows]):.1f} s." if rows else "", "",
             "| metric | min | median | max | cases |", "|---|---|---|---|---|"]
    ok = [r for r in rows if r["status"] == "ok"]
    for m in study.metrics:
        v = _finite(ok, m)
        v = v[np.isfinite(v)]
        if v.size:
            lines.append(f"| {m} | {v.min():.4g} | {np.median(v):.4g} | {v.max():.4g} | {v.size} |")
        else:
            lines.append(f"| {m} | - | - | - | 0 |")
    if study.criteria:
        lines.append("")
    for m, bound in study.criteria.items():
        v = _finite(ok, m)
        meets = int(np.count_nonzero(v <= bound))
        lines.append(f"{m} <= {bound:g}: {meets} of {len(rows)} cases ({100.0 * meets / max(len(rows), 1):.1f} %; "
                     f"a failed case does not meet it).")
    if study.population is not None:
        from .population_report import tables

        lines += ["", "## Criteria (definitions: soft_arm_study/population_report.py, docs/population.md)", "",
                  tables(rows), "", "Every case that fails its criterion, with its cause and figures: `failures.md`."]
    elif ok and study.axes:
        m = study.metrics[0]
        best = min(ok, key=lambda r: r[m] if math.isfinite(r[m]) else math.inf)
        lines += ["", f"Smallest {m}: {best[m]:.4g} at " + ", ".join(f"{a.field} = {best[a.field]}"
                                                                      for a in study.axes) + "."]
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        lines += ["", "| case | status | values | error |", "|---|---|---|---|"]
        named = [k for k in ("arm", "base", "task", "variant", "variant_2") if k in rows[0]]
        named += [a.field for a in study.axes]
        for r in failed[:50]:
            values = ", ".join(f"{k} = {r.get(k)}" for k in named)
            lines.append(f"| {r['case']} | {r['status']} | {values} | {str(r['error'])[:200]} |")
    lines += ["", *[f"![{p.stem}]({p.name})" for p in figures], ""]
    return "\n".join(lines)
