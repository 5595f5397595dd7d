"""soft_arm_bag: the bag tools on the command line (rosbags only, no ROS runtime), one function
per verb. Errors are one line on stderr with exit code 2.

    soft_arm_bag info BAG                        topics, types, counts, duration
    soft_arm_bag analyze BAG [--out DIR]         metrics JSON, the paper's figures, a summary table
    soft_arm_bag compare BAG_A BAG_B [--out DIR] two runs side by side (e.g. ideal vs allocated)
    soft_arm_bag recover BAG [--out NEW_BAG]     rebuild a bag cut short by a hard kill
    soft_arm_bag diff BAG_A BAG_B                message for message (wall-clock fields left out)
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .errors import BagError


def info(args) -> int:
    from .analyze import info as info_text
    print(info_text(args.bag))
    return 0


def analyze(args) -> int:
    from .analyze import analyze as run
    from .analyze import summary_table
    out = args.out or args.bag.parent / "analysis"
    print(summary_table(run(args.bag, out)))
    print(f"  metrics and figures in {out}")
    return 0


def compare(args) -> int:
    from .analyze import compare as run
    print(run(args.bag_a, args.bag_b, args.out))
    return 0


def recover(args) -> int:
    from .recover import Damage
    from .recover import recover as run
    damage = Damage()
    out, counts = run(args.bag, args.out, damage)
    print(f"recovered {sum(counts.values())} messages into {out}: {counts}")
    if damage:
        print(f"soft_arm_bag recover: not recovered: {damage.text()}", file=sys.stderr)
    return 0


def diff(args) -> int:
    from .analyze import WALL_TIME_EVENTS
    from .analyze import diff as run
    r = run(args.bag_a, args.bag_b)
    for topic, t in r["topics"].items():
        repeats = f" (+ {t['repeats_a']} / {t['repeats_b']} repeated bit for bit)" if t["repeats_a"] or t[
            "repeats_b"] else ""
        wall = t["wall_clock_events"]
        if any(wall):
            repeats += f" (+ {wall[0]} / {wall[1]} start-up retries)"
        print(f"  {topic:<28} {t['a']:>7} / {t['b']:>7} msgs, {t['differing']} differing{repeats}")
    for key, which in r["metadata_differs"].items():
        if which:
            print(f"  metadata {key} differs: {', '.join(which)}")
    print(f"{'equal' if r['equal'] else 'DIFFERENT'} message for message (ignoring wall-clock fields "
          f"{sorted(f for v in r['ignored_fields'].values() for f in v)} and events {list(WALL_TIME_EVENTS)})")
    return 0 if r["equal"] else 1


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="soft_arm_bag", description="soft_arm bag tools (rosbags, no ROS runtime)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("info", help="topics, types, counts, duration")
    p.add_argument("bag", type=Path)
    p.set_defaults(verb=info)
    p = sub.add_parser("analyze", help="metrics JSON, figures, summary")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path)
    p.set_defaults(verb=analyze)
    p = sub.add_parser("compare", help="two runs side by side")
    p.add_argument("bag_a", type=Path)
    p.add_argument("bag_b", type=Path)
    p.add_argument("--out", type=Path, default=Path("runs/compare"))
    p.set_defaults(verb=compare)
    p = sub.add_parser("recover", help="rebuild a bag cut short by a hard kill")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path)
    p.set_defaults(verb=recover)
    p = sub.add_parser("diff", help="compare two bags message for message")
    p.add_argument("bag_a", type=Path)
    p.add_argument("bag_b", type=Path)
    p.set_defaults(verb=diff)
    return ap


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.verb(args)
    except BagError as e:
        print(f"soft_arm_bag {args.cmd}: {e}", file=sys.stderr)
        return 2
    except OSError as e:   # e.g. a read-only --out: the file and the reason, in one line
        where = f" {e.filename}" if e.filename else ""
        print(f"soft_arm_bag {args.cmd}: cannot write{where} ({e.strerror or e})", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
