"""Shared benchmark plumbing: timing with repeats, machine description, result files."""
from __future__ import annotations

import datetime
import json
import os
import platform
import statistics
import time
from pathlib import Path

CONFIG = Path(__file__).resolve().parents[1] / "ros2_ws/src/soft_arm_bringup/config"
RESULTS_JSON = Path(__file__).with_name("results.json")
RESULTS_MD = Path(__file__).with_name("results.md")
DOCS_MD = Path(__file__).resolve().parents[1] / "docs/benchmarks.md"
DOCS_INTRO = """# Benchmarks

Generated from [bench/results.md](../bench/results.md) by the benchmark itself (bench/common.py);
a test checks that the two agree. `make bench` (PyElastica goes into a venv of its own,
`.venv-bench`, via `make bench-env`) writes `bench/results.json`, `bench/results.md` and this page;
`make bench ARGS="--only sim,graph"` runs a subset. All sections take about 40 minutes, most of it
the least-squares baseline inside the closed loop. The figures are from the machine and date
given, each a median over repeated runs with its min-max spread; these virtual machines drift by
+-15 % between hours, so compare rows of one run. The closed-loop comparison ran beside the soak
test, so its wall and solve-time columns are inflated (its errors are deterministic and exact), and
its sweep rows' timing columns predate the compiled sweep.

"""


def benchmarks_doc(results_md: str) -> str:
    """docs/benchmarks.md: the introduction, then bench/results.md as it is."""
    return DOCS_INTRO + results_md


def machine() -> dict:
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "date": datetime.date.today().isoformat()}


def repeat(fn, repeats: int) -> dict:
    """Run fn() `repeats` times; fn returns a number (e.g. a rate). Median and spread."""
    values = [fn() for _ in range(repeats)]
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": repeats}


def timed(fn, *args) -> float:
    t0 = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t0


def save(section: str, rows: list[dict], columns: list[tuple[str, str]], notes: str = "",
         replaces: tuple[str, ...] = ()) -> None:
    """Merge one section into results.json (dropping the sections it `replaces`, e.g. an old
    title) and rewrite results.md from all sections."""
    data = json.loads(RESULTS_JSON.read_text()) if RESULTS_JSON.exists() else {"sections": {}}
    for old in replaces:
        data["sections"].pop(old, None)
    data["machine"] = machine()
    data["sections"][section] = {"rows": rows, "columns": columns, "notes": notes}
    RESULTS_JSON.write_text(json.dumps(data, indent=2) + "\n")
    m = data["machine"]
    out = [f"Machine: {m['cpu']}, {m['cores']} cores, Python {m['python']}, {m['date']}.", ""]
    for name, sec in data["sections"].items():
        out += [f"### {name}", ""]
        if sec["notes"]:
            out += [sec["notes"], ""]
        out.append("| " + " | ".join(title for _, title in sec["columns"]) + " |")
        out.append("|" + "---|" * len(sec["columns"]))
        for row in sec["rows"]:
            out.append("| " + " | ".join(_fmt(row.get(key)) for key, _ in sec["columns"]) + " |")
        out.append("")
    RESULTS_MD.write_text("\n".join(out))
    DOCS_MD.write_text(benchmarks_doc(RESULTS_MD.read_text()))


def _fmt(v) -> str:
    if isinstance(v, dict) and "median" in v:
        return f"{_num(v['median'])} ({_num(v['min'])}-{_num(v['max'])})"
    return _num(v) if isinstance(v, float) else str(v)


def _num(x: float) -> str:
    if x == 0 or 1e-3 <= abs(x) < 1e5:
        return f"{x:.4g}"
    return f"{x:.3e}"
