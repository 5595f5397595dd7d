"""The population study's tables (Markdown): the share of arms that hold each criterion, per
variant (control law), over all arms and broken down by orientation, vacuum, control rate,
damping decade and model mismatch. The criteria (Step 17's, on Step 16's metrics):

  settles     static target: ||p~||(10 s) / ||p~||(0) <= 1 %
  no_growth   static target: the largest ||p~|| over the last 10 s of the 30 s run is at most
              1.1 x ||p~||(10 s), or at most 0.1 % of ||p~||(0)
  in_bounds   static target: after 2 s, at most 1 % of the chamber-steps at p_max (the allocation
              never leaves [p_min, p_max]; a target beyond the chambers pins them at p_max)
  static      all three, and the run did not blow up
  dynamic_0.5 pressure program up to 0.5 Hz: RMS of ||p~|| after 2 s <= 10 % of the motion's
              amplitude (max_t ||p*(t) - mean_t p*||), the bound of Step 17 with a mismatched model
              (every arm's controller has its own E and rho error)
  dynamic_1   pressure program up to 1 Hz: the same ratio <= 15 %
A case that failed (blew up, raised, timed out) holds no criterion.

Beside the shares, the quartiles of the metrics the criteria threshold, per variant (over the
cases that ran to the end).
"""
from __future__ import annotations

import math

import numpy as np

SETTLE, GROWTH, GROWTH_FLOOR, PINNED = 0.01, 1.1, 0.001, 0.01
DYNAMIC = {"program_0.5": 0.10, "program_1": 0.15}


def _num(r: dict, key: str) -> float:
    v = r.get(key)
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and v is not None else math.nan


def criteria_of(row: dict) -> dict:
    """{criterion: bool} of one case's row (only its task's criteria)."""
    ok = row.get("status") == "ok"
    if row.get("task") == "static":
        r10, last = _num(row, "p_err_ratio_10s"), _num(row, "p_err_ratio_max_last_10s")
        out = {"settles": ok and r10 <= SETTLE,
               "no_growth": ok and (last <= GROWTH * r10 or last <= GROWTH_FLOOR),
               "in_bounds": ok and _num(row, "at_p_max_share") <= PINNED}
        out["static"] = all(out.values())
        return out
    bound = DYNAMIC.get(row.get("task"))
    if bound is None:
        return {}
    return {f"dynamic_{row['task'].split('_', 1)[1]}": ok and _num(row, "p_err_rms_rel") <= bound}


QUARTILES = (   # (column, task, metric, scale, unit): the quartiles table's columns
    ("static: ‖p~‖(10 s)/‖p~‖(0)", "static", "p_err_ratio_10s", 100.0, " %"),
    ("static: growth", "static", "growth", 1.0, ""),
    ("program 0.5 Hz: RMS/amplitude", "program_0.5", "p_err_rms_rel", 100.0, " %"),
    ("program 1 Hz: RMS/amplitude", "program_1", "p_err_rms_rel", 100.0, " %"),
)


def _figure(x: float) -> str:
    """3 significant digits, or a whole number from 1000 to 1e5 (1140, not 1.14e+03)."""
    return f"{x:.0f}" if 1000 <= abs(x) < 1e5 else f"{x:.3g}"


def quartiles(rows: list[dict]) -> str:
    """Markdown: per variant, the 25/50/75 % quartiles of each QUARTILES metric over its task's
    cases with status ok (NaN values left out); '-' where no case has one."""
    variants = list(dict.fromkeys(r.get("variant", "") for r in rows))
    lines = ["| variant | " + " | ".join(c for c, *_ in QUARTILES) + " |", "|---|" + "---|" * len(QUARTILES)]
    for v in variants:
        cells = []
        for _, task, metric, scale, unit in QUARTILES:
            xs = [_num(r, metric) for r in rows if r.get("variant", "") == v and r.get("task") == task
                  and r.get("status") == "ok"]
            xs = [x for x in xs if not math.isnan(x)]
            cells.append(" / ".join(_figure(scale * q) for q in np.percentile(xs, [25, 50, 75])) + unit
                         if xs else "-")
        lines.append(f"| {v} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


GROUPS = (
    ("all", lambda r: "all"),
    ("orientation", lambda r: r["orientation"]),
    ("vacuum", lambda r: "vacuum" if r["vacuum"] else "p_min = 0"),
    ("rate", lambda r: f"{r['rate']} Hz"),
    ("damping", lambda r: {-2: "c 0.05-0.1 1/s", -1: "c 0.1-1 1/s", 0: "c 1-2 1/s"}.get(r["damping_decade"],
                                                                                         str(r["damping_decade"]))),
    ("mismatch", lambda r: "E error within 10 %" if abs(r["model_e_error"]) <= 0.1 else "E error beyond 10 %"),
)


def tables(rows: list[dict]) -> str:
    """The Markdown tables of a population study's rows."""
    variants = list(dict.fromkeys(r.get("variant", "") for r in rows))
    held: dict = {}    # (criterion, variant, group, value) -> [holds, cases]
    arms = {r["arm"] for r in rows}
    for r in rows:
        for crit, holds in criteria_of(r).items():
            for _, key in GROUPS:
                cell = held.setdefault((crit, r.get("variant", ""), key(r)), [0, 0])
                cell[0] += bool(holds)
                cell[1] += 1
    crits = list(dict.fromkeys(c for c, _, _ in held))
    blew = {v: sum(1 for r in rows if r.get("variant", "") == v and r["status"] != "ok") for v in variants}

    def share(c, v, g):
        h, n = held.get((c, v, g), (0, 0))
        return f"{100.0 * h / n:.1f} % ({h}/{n})" if n else "-"

    lines = [f"{len(arms)} arms. The share of arms that hold each criterion (holds/arms):", "",
             "| criterion | " + " | ".join(variants) + " |", "|---|" + "---|" * len(variants)]
    lines += [f"| {c} | " + " | ".join(share(c, v, "all") for v in variants) + " |" for c in crits]
    lines.append("| failed runs (any task) | " + " | ".join(str(blew[v]) for v in variants) + " |")
    lines += ["", "Quartiles (25 / 50 / 75 %) over the cases that ran to the end:", "", quartiles(rows)]
    for c in [c for c in ("static", "dynamic_0.5", "dynamic_1") if c in crits]:
        lines += ["", f"**{c}** by group:", "", "| group | " + " | ".join(variants) + " |",
                  "|---|" + "---|" * len(variants)]
        for name, key in GROUPS[1:]:
            values = sorted({key(r) for r in rows})
            for g in values:
                lines.append(f"| {name}: {g} | " + " | ".join(share(c, v, g) for v in variants) + " |")
    return "\n".join(lines)
