"""Offline analysis of soft_arm bags (no ROS runtime: rosbags only): metrics, the paper's
figures, a summary table, two runs compared, a bag's contents. Library functions: they raise
BagError subclasses; cli.py turns them into one-line messages."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import yaml
from soft_arm_control import metrics as run_metrics

from .. import plots
from .errors import BagContentError
from .read import BagData, read_bag


def metrics(d: BagData) -> dict:
    out = {"bag": str(d.path), "counts": d.counts, "steps": len(d.t), "t_final": float(d.t[-1])}
    w = d.weights
    if d.p_star is not None:
        out.update(run_metrics.tracking(w, d.p, d.p_star, d.v, d.v_star, d.t))
        moving = run_metrics.motion(w, d.p, d.p_star, d.t)   # a moving target's tracking
        if moving["motion_amplitude"]:
            out.update(moving)
    if d.theta_star is not None:
        n = len(d.theta_star)
        ds = float(d.s[-1]) / (len(d.s) - 1)
        th_err = np.sqrt(np.sum(ds * (d.theta[:n] - d.theta_star) ** 2, axis=1))
        out.update(theta_err_final=float(th_err[-1]),
                   **run_metrics.outer_loop(d.residual_rel, d.solve_time, d.outer_status))
    if d.pressures is not None:
        out.update(run_metrics.allocation(d.pressures, d.saturated, d.alloc_residual_rel))
    if d.est_p is not None:
        out.update(run_metrics.estimation(d.p, d.est_p, d.theta, d.est_theta))
    out["events"] = [{"t": ts * 1e-9, "level": lvl, "source": src, "code": code, "text": text}
                     for ts, lvl, src, code, text in d.events]
    if d.set_aside:
        out["set_aside"] = [{"topic": t, "stamp_ns": s, "reason": r} for t, s, r in d.set_aside]
    return out


def series(d: BagData):
    """(t, ||p~||_L2, ||p~_t||_L2) for Fig. error."""
    return d.t, run_metrics.l2(d.weights, d.p - d.p_star), run_metrics.l2(d.weights, d.v - d.v_star)


def _states(bag: Path) -> BagData:
    d = read_bag(bag)
    if d.t is None:
        raise BagContentError(f"{bag} holds no /soft_arm/state messages")
    return d


def analyze(bag: Path, out: Path) -> dict:
    """metrics.json and the figures of one run in `out`; returns the metrics."""
    d = _states(bag)
    out.mkdir(parents=True, exist_ok=True)
    m = metrics(d)
    figs = {}
    if d.p_star is not None:
        figs["tracking"] = str(plots.tracking(out / "fig_tracking.png", d.t, d.p, d.p_star))
        figs["error"] = str(plots.errors(out / "fig_error.png", {"": series(d)}))
    if d.m_c is not None:
        n = len(d.m_c)
        figs["controls"] = str(plots.controls(out / "fig_controls.png", d.t[:n], d.s_m, d.m_c, d.residual_rel[:n],
                                              d.solve_time[:n], d.pressures))
    if d.est_p is not None:
        figs["estimation"] = str(plots.estimation(out / "fig_estimation.png", d.t, d.p, d.est_p, d.mocap_t, d.mocap_p))
    m["figures"] = figs
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    return m


def summary_table(m: dict) -> str:
    rows = [("steps recorded", m["steps"]), ("sim time [s]", f"{m['t_final']:.3f}")]
    if "p_err_0" in m:
        rows += [("||p~||_L2 at t = 0", f"{m['p_err_0']:.4e}"), ("||p~||_L2 at the end", f"{m['p_err_final']:.4e}")]
        if m["p_err_0"]:
            rows.append(("end / start", f"{100 * m['p_err_ratio']:.3g} %"))
        rows += [("peak ||p~_t||_L2", f"{m['v_err_peak']:.4e}"), ("final ||p~_t||_L2", f"{m['v_err_final']:.4e}")]
    if m.get("motion_amplitude"):   # a moving target: ||p~||(0) may be 0, and the motion is the scale
        rows += [("RMS ||p~|| after 2 s / the motion's amplitude", f"{100 * m['p_err_rms_rel']:.3g} %"),
                 ("the motion's amplitude max ||p* - mean p*||_L2", f"{m['motion_amplitude']:.4e}")]
    if "p_err_ratio_10s" in m and m.get("p_err_0"):
        rows += [("||p~|| at 10 s / at 0", f"{100 * m['p_err_ratio_10s']:.3g} %"),
                 ("max ||p~|| over the last 10 s / at 0", f"{100 * m['p_err_ratio_max_last_10s']:.3g} %")]
    if "residual_median" in m:
        rows += [("outer residual (median)", f"{m['residual_median']:.2e}"),
                 ("outer solve time median / p99 [ms]",
                  f"{1e3 * m['solve_time_median']:.3f} / {1e3 * m['solve_time_p99']:.3f}"),
                 ("final ||theta~||_L2", f"{m['theta_err_final']:.3e}"),
                 ("outer steps not OK (NOT_CONVERGED or HELD)", f"{m['outer_not_ok']} of {m['steps']}")]
    if "pressure_max" in m:
        rows += [("pressures min / max [kPa]", f"{m['pressure_min'] / 1e3:.1f} / {m['pressure_max'] / 1e3:.1f}"),
                 ("saturated chamber-steps", f"{100 * m['saturated_share']:.1f} %")]
    if "estimation_p_rms_mm" in m:
        rows += [("estimation: RMS of p [mm] / of theta [mrad]",
                  f"{m['estimation_p_rms_mm']:.3f} / {m['estimation_theta_rms_mrad']:.3f}"),
                 ("estimation: tip error median / p95 [mm]",
                  f"{m['estimation_tip_median_mm']:.3f} / {m['estimation_tip_p95_mm']:.3f}")]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def run_labels(a: Path, b: Path) -> tuple[str, str]:
    """Names that tell two bags apart: the bag folders' names, or, when those are the same (both
    runs/<run>/bag), the run folders' names; the paths when even those agree."""
    for la, lb in ((a.name, b.name), (a.parent.name, b.parent.name), (str(a), str(b))):
        if la != lb:
            return la, lb
    return f"{a} (a)", f"{b} (b)"


def compare(a: Path, b: Path, out: Path) -> str:
    """Two runs side by side: a figure, compare.json and a table."""
    da, db = _states(a), _states(b)
    out.mkdir(parents=True, exist_ok=True)
    ma, mb = metrics(da), metrics(db)
    la, lb = run_labels(a, b)
    plots.errors(out / "fig_error_compare.png", {la: series(da), lb: series(db)}, title=f"Fig. error: {la} vs {lb}")
    keys = [k for k in ("p_err_0", "p_err_final", "v_err_peak", "v_err_final", "residual_median",
                        "solve_time_median", "saturated_share", "alloc_residual_median") if k in ma or k in mb]
    width = max(16, len(la), len(lb))
    lines = [f"  {'metric':<22} {la:>{width}} {lb:>{width}}"]
    for k in keys:
        fa, fb = ma.get(k), mb.get(k)
        lines.append(f"  {k:<22} {'-' if fa is None else f'{fa:.4e}':>{width}} "
                     f"{'-' if fb is None else f'{fb:.4e}':>{width}}")
    (out / "compare.json").write_text(json.dumps({"a": {"label": la, **ma}, "b": {"label": lb, **mb}}, indent=2)
                                      + "\n")
    return "\n".join(lines)


def info(bag: Path) -> str:
    d = read_bag(bag)
    lines = [f"bag: {bag}"]
    for topic, n in sorted(d.counts.items()):
        lines.append(f"  {topic:<28} {d.topics[topic]:<40} {n:>7} msgs")
    if d.t is not None:
        lines.append(f"  duration {d.t[-1] - d.t[0]:.3f} s sim, {len(d.t)} states")
    if d.set_aside:
        lines.append(f"  set aside: {len(d.set_aside)} message(s) that fail the checks, e.g. {d.set_aside[0][2]}")
    return "\n".join(lines)


# Fields that hold wall-clock time: they differ between any two runs of the same scenario.
WALL_TIME_FIELDS = {"soft_arm_msgs/msg/OuterLoopCommand": ("solve_time",),
                    "soft_arm_msgs/msg/Actuation": ("compute_time",)}
# Events whose number depends on the wall clock (DDS discovery at start-up), not on the scenario:
# counted apart by diff, as repeats are.
WALL_TIME_EVENTS = ("start_retry",)
EVENT_TYPE = "soft_arm_msgs/msg/SimEvent"


def _fields(msg, skip=()) -> dict:
    out = {}
    for name in getattr(msg, "__dataclass_fields__", {}):
        if name in skip or name == "__msgtype__":
            continue
        v = getattr(msg, name)
        if hasattr(v, "__dataclass_fields__"):
            v = _fields(v)
        elif isinstance(v, list):
            v = [_fields(x) for x in v]
        elif isinstance(v, np.ndarray):
            v = v.tolist()
        out[name] = v
    return out


def _order(item):
    stamp, _, raw = item
    return stamp, raw


def _unique(items: list) -> tuple[list, int]:
    """(items without the bit-for-bit repeats of the one before, how many were left out); items
    sorted by _order."""
    out = [x for k, x in enumerate(items) if k == 0 or _order(x) != _order(items[k - 1])]
    return out, len(items) - len(out)


def diff(a: Path, b: Path, ignore: dict = WALL_TIME_FIELDS) -> dict:
    """Message-for-message comparison of two bags: per topic, the count in each and the messages
    whose timestamps or fields differ (fields in `ignore` left out: wall-clock times), and the
    metadata that differs (schemas, custom_data). Equal runs of one scenario give no differences."""
    from .errors import open_bag
    from .typestore import typestore_of

    sides, stores = [], []
    for path in (a, b):
        with open_bag(path) as reader:
            stores.append(typestore_of(reader.connections))
            msgs: dict[str, list] = {}
            for conn, stamp, raw in reader.messages():
                msgs.setdefault(conn.topic, []).append((stamp, conn.msgtype, bytes(raw)))
            meta = {"types": {c.topic: c.msgtype for c in reader.connections},
                    "schemas": {c.topic: c.msgdef.data for c in reader.connections},
                    "custom_data": dict(yaml.safe_load((Path(path) / "metadata.yaml").read_text())
                                        ["rosbag2_bagfile_information"].get("custom_data") or {})}
        sides.append((msgs, meta))
    (ma, meta_a), (mb, meta_b) = sides
    topics = {}
    for topic in sorted(set(ma) | set(mb)):
        # Messages of one stamp on one topic from two publishers (the rod and target markers) are
        # in arrival order, which DDS does not fix: compare them in (stamp, bytes) order. A message
        # repeated bit for bit at its stamp (state 0 offered again at start-up until the graph
        # answers, and the answers from the nodes' caches: lockstep.py) carries nothing new, and
        # how often it repeats depends on discovery: repeats are counted apart.
        side_msgs, wall_events = [], []
        for m, store in zip((ma, mb), stores, strict=True):
            kept = [x for x in m.get(topic, []) if x[1] != EVENT_TYPE
                    or store.deserialize_cdr(x[2], x[1]).code not in WALL_TIME_EVENTS]
            wall_events.append(len(m.get(topic, [])) - len(kept))
            side_msgs.append(kept)
        (xa, rep_a), (xb, rep_b) = (_unique(sorted(m, key=_order)) for m in side_msgs)
        differing, first = 0, None
        for (sa, ta, ra), (sb, tb, rb) in zip(xa, xb, strict=False):
            if sa == sb and ra == rb:
                continue
            skip = ignore.get(ta, ())
            if sa == sb and ta == tb and _fields(stores[0].deserialize_cdr(ra, ta), skip) == \
                    _fields(stores[1].deserialize_cdr(rb, tb), skip):
                continue
            differing += 1
            first = first or sa
        topics[topic] = {"a": len(xa), "b": len(xb), "differing": differing, "first_differing_stamp_ns": first,
                         "repeats_a": rep_a, "repeats_b": rep_b, "wall_clock_events": wall_events}
    metadata = {key: sorted(t for t in set(meta_a[key]) | set(meta_b[key]) if meta_a[key].get(t) != meta_b[key].get(t))
                for key in ("types", "schemas", "custom_data")}
    equal = all(t["a"] == t["b"] and t["differing"] == 0 for t in topics.values())
    return {"equal": equal, "topics": topics, "metadata_differs": metadata,
            "ignored_fields": {k: list(v) for k, v in ignore.items()}}
