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
cases that ran to the end), and every failure of a combined criterion (static, dynamic_*) by
cause (cause_of, the first that applies):

  failed run   the case blew up, raised or timed out
  pinned       more than 1 % of the chamber-steps after 2 s at p_max: the controller's model
               needs more than the chambers give (the target lies within 60 % of the true arm's
               bounds, so a mismatched model's pressures pin them)
  grows        static: the error over the last 10 s exceeds 1.1 x its 10 s value
  slow         static: above 1 % at 10 s and still falling: the error over the last 10 s is
               below 0.9 x its 10 s value (its decay rate, about ln(10 s value / that max) / 10 s,
               is given: the max over 20-30 s of a falling error is its 20 s value)
  floor        static: above 1 % at 10 s, and over the last 10 s within 0.9-1.1 x of it
  lags         dynamic: the RMS error over the motion's amplitude above its bound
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


FALLING = 0.9   # a static error whose late max is below this share of its 10 s value still falls
CAUSES = ("failed run", "pinned", "grows", "slow", "floor", "lags")


def cause_of(row: dict) -> tuple[str, str] | None:
    """(cause, its figures) of a case that fails its task's combined criterion (CAUSES, the first
    that applies: see the module's docstring); None when it holds it or its task has none."""
    crit = criteria_of(row)
    combined = [holds for c, holds in crit.items() if c == "static" or c.startswith("dynamic_")]
    if not combined or combined[0]:
        return None
    if row.get("status") != "ok":
        return "failed run", f"{row.get('status')}: {str(row.get('error', ''))[:120]}"
    pinned = _num(row, "at_p_max_share")
    if pinned > PINNED:
        return "pinned", f"{100 * pinned:.1f} % of the chamber-steps at p_max after 2 s"
    if row.get("task") != "static":
        return "lags", f"RMS ||p~|| {100 * _num(row, 'p_err_rms_rel'):.3g} % of the amplitude " \
                       f"(bound {100 * DYNAMIC[row['task']]:.0f} %)"
    r10, last = _num(row, "p_err_ratio_10s"), _num(row, "p_err_ratio_max_last_10s")
    figures = f"{100 * r10:.3g} % at 10 s, at most {100 * last:.3g} % over the last 10 s"
    if not crit["no_growth"]:
        return "grows", f"{figures} ({last / r10:.3g} x)" if r10 > 0 else figures
    if last < FALLING * r10:
        return "slow", f"{figures} (decay about {math.log(r10 / last) / 10.0:.3g} 1/s)" if last > 0 else figures
    return "floor", figures


def failures(rows: list[dict]) -> str:
    """Markdown: per combined criterion, the count of failing arms by cause (CAUSES) per variant."""
    variants = list(dict.fromkeys(r.get("variant", "") for r in rows))
    count: dict = {}   # (criterion, cause, variant) -> arms
    crits = []
    for r in rows:
        crit = [c for c in criteria_of(r) if c == "static" or c.startswith("dynamic_")]
        found = cause_of(r)
        for c in crit:
            crits += [c] if c not in crits else []
            if found is not None:
                key = (c, found[0], r.get("variant", ""))
                count[key] = count.get(key, 0) + 1
    lines = []
    for c in crits:
        lines += ["", f"**{c}**: the arms that fail it, by cause (population_report.cause_of):", "",
                  "| cause | " + " | ".join(variants) + " |", "|---|" + "---|" * len(variants)]
        lines += [f"| {k} | " + " | ".join(str(count.get((c, k, v), 0)) for v in variants) + " |"
                  for k in CAUSES if any((c, k, v) in count for v in variants)]
    return "\n".join(lines[1:])


def failure_list(rows: list[dict]) -> str:
    """Markdown: every case that fails its combined criterion, one row each (arm, task, variant,
    the arm's orientation, vacuum, damping, rate and model error, the cause and its figures),
    sorted by variant, task, cause and arm."""
    lines = ["| variant | task | arm | orientation | p_min | c [1/s] | rate [Hz] | E error | cause | figures |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    failed = [(r, f) for r in rows if (f := cause_of(r)) is not None]
    failed.sort(key=lambda rf: (rf[0].get("variant", ""), rf[0]["task"], CAUSES.index(rf[1][0]), rf[0]["arm"]))
    for r, (cause, figures) in failed:
        lines.append(f"| {r.get('variant', '')} | {r['task']} | {r['arm']} | {r['orientation']} | "
                     f"{r['p_min'] / 1e3:.0f} kPa | {r['viscous']:.3g} | {r['rate']} | "
                     f"{100 * r['model_e_error']:+.0f} % | {cause} | {figures} |")
    return "\n".join(lines)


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
    by_cause = failures(rows)
    if by_cause:
        lines += ["", by_cause]
    for c in [c for c in ("static", "dynamic_0.5", "dynamic_1") if c in crits]:
        lines += ["", f"**{c}** by group:", "", "| group | " + " | ".join(variants) + " |",
                  "|---|" + "---|" * len(variants)]
        for name, key in GROUPS[1:]:
            values = sorted({key(r) for r in rows})
            for g in values:
                lines.append(f"| {name}: {g} | " + " | ".join(share(c, v, g) for v in variants) + " |")
    return "\n".join(lines)
