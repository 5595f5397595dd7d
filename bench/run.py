"""Run the benchmarks: python -m bench.run [--only sim] [--repeats 5]  (make bench)."""
from __future__ import annotations

import argparse

from . import (
    allocation,
    controller,
    estimation,
    graph,
    physical,
    profile,
    sim_core,
    speed,
    stability,
    stiff,
    studies,
    vs_pyelastica,
)

SECTIONS = {"sim": sim_core.run, "controller": controller.run, "inprocess": controller.run_inprocess,
            "closed_loop": controller.run_closed_loop_comparison,
            "allocation": allocation.run, "graph": graph.run, "pyelastica": vs_pyelastica.run,
            "physical": physical.run, "stability": stability.run, "sources": graph.run_sources,
            "studies": studies.run, "estimation": estimation.run, "speed": speed.run,
            "profile": profile.run, "stiff": stiff.run}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench")
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma list of {sorted(SECTIONS)}")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    for name in args.only.split(","):
        if name not in SECTIONS:
            ap.error(f"--only: unknown section {name!r}; known: {sorted(SECTIONS)}")
        print(f"[bench] {name}")
        SECTIONS[name](repeats=args.repeats)
    print("[bench] wrote bench/results.json and bench/results.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
