"""Step 17's tracking figure (item 4, must show): `silicone_tracking` (a reachable program of chamber
pressures up to 1 Hz) in process, with the physical law's default design, Step 17's (the scenario as
shipped) and Step 10's law
(the same arm, actuators and target; moment only, k_i = 0.5): the tip's target and arm over time,
and ||p~||_L2 against the motion's amplitude.

    python -m studies.step17_tracking [--out docs/figures/step17_tracking_1hz.png]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from soft_arm_bringup.closed_loop import run_closed_loop  # noqa: E402
from soft_arm_bringup.scenario import load_scenario  # noqa: E402
from soft_arm_control import metrics  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "ros2_ws/src/soft_arm_bringup/config/silicone_tracking.yaml"
STEP10 = {"controller.physical": {"k_i": 0.5, "ramp": 2.0, "design": "step10"}, "allocation.n_c_mode": "account"}
LAWS = (("the default design (silicone_tracking as shipped)", {}), ("Step 10 law (moment only, k_i = 0.5)", STEP10))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="step17_tracking", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs/figures/step17_tracking_1hz.png")
    args = ap.parse_args(argv)
    fig, (ax_tip, ax_err) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for i, (label, overrides) in enumerate(LAWS):
        log = run_closed_loop(load_scenario(SCENARIO, overrides))
        m = metrics.motion(log.weights, log.p, log.p_star, log.t)
        if i == 0:
            ax_tip.plot(log.t, 1e3 * log.p_star[:, -1, 0], "k-", lw=2, label="target p*(L, t)")
        ax_tip.plot(log.t, 1e3 * log.p[:, -1, 0], f"C{i}-", label=f"arm, {label}")
        ax_err.semilogy(log.t, log.p_err / m["motion_amplitude"], f"C{i}-",
                        label=f"{label}: RMS after 2 s {100 * m['p_err_rms_rel']:.3g} % of the amplitude")
        print(f"{label}: RMS ||p~|| after 2 s / amplitude = {100 * m['p_err_rms_rel']:.3g} % "
              f"(amplitude {m['motion_amplitude']:.4e} m^1.5)")
    ax_tip.set_ylabel("tip y [mm]")
    ax_tip.legend(fontsize=8)
    ax_tip.set_title("silicone_tracking: a program to 1 Hz, 30 ms lag, 10 ms dead time")
    ax_err.axhline(0.05, color="k", ls=":", lw=1, label="item 4's criterion at 1 Hz (5 %)")
    ax_err.set_ylim(1e-3, None)   # (from 0 at the start: the program fades in from rest)
    ax_err.set_ylabel("||p~||_L2 / motion amplitude")
    ax_err.set_xlabel("t [s]")
    ax_err.legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
