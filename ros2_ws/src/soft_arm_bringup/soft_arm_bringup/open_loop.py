"""Headless open-loop runner: run a scenario's simulator in process (no ROS, no controller) with
its prescribed actuation (soft_arm_sim.prescribed) and write the trajectory.

    run_scenario SCENARIO.yaml [--out DIR] [--set section.key=value ...]

Writes DIR/trajectory.npz with t (T,), s (N,), s_theta (N-1,), p (T,N,2), v (T,N,2),
theta (T,N-1), omega (T,N-1), energy (T,), m_c (T,N-1), plus the scenario as YAML text.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from soft_arm_common.errors import ParameterError
from soft_arm_sim.prescribed import moment_fn
from soft_arm_sim.stepper import BlowUpError, Simulator

from .scenario import load_scenario, parse_overrides


class Trajectory:
    """Preallocated (T, ...) arrays for a run of n_steps control periods."""

    def __init__(self, n_steps: int, n_nodes: int):
        t = n_steps + 1
        self.t = np.zeros(t)
        self.p = np.zeros((t, n_nodes, 2))
        self.v = np.zeros((t, n_nodes, 2))
        self.theta = np.zeros((t, n_nodes - 1))
        self.omega = np.zeros((t, n_nodes - 1))
        self.m_c = np.zeros((t, n_nodes - 1))
        self.energy = np.zeros(t)
        self.count = 0
        self.error = None  # set when the run stopped early (numerical blow-up)

    def record(self, state, energy, m_c):
        k = self.count
        self.t[k], self.energy[k] = state.t, energy
        self.p[k], self.v[k], self.theta[k], self.omega[k] = state.p, state.v, state.theta, state.omega
        if m_c is not None:
            self.m_c[k] = m_c
        self.count += 1

    def save(self, path: Path, grid, scenario_text: str):
        k = self.count
        np.savez_compressed(path, t=self.t[:k], s=grid.s_nodes, s_theta=grid.s_elements, p=self.p[:k],
                            v=self.v[:k], theta=self.theta[:k], omega=self.omega[:k], m_c=self.m_c[:k],
                            energy=self.energy[:k], scenario=np.array(scenario_text))


def run(scenario, progress=print) -> tuple[Trajectory, Simulator]:
    cfg = scenario.sim
    sim = Simulator.from_scenario(scenario)
    if sim.slew is not None:
        raise ParameterError(f"sim.actuator_slew = {cfg.actuator_slew!r}: an open-loop run (actuation:) prescribes "
                             "m_c, not chamber pressures, and the valves' slew limit acts on pressures; set it to 0")
    n_steps = round(cfg.duration / cfg.control_period)
    traj = Trajectory(n_steps, cfg.rod.n_nodes)
    fn = moment_fn(scenario.actuation)
    hinges = sim.rod.grid.s_hinges
    m_c = None if fn is None else np.broadcast_to(fn(hinges, 0.0), hinges.shape).astype(float)
    traj.record(sim.state, sim.energy(m_c)["total"], m_c)
    wall0, next_log = time.perf_counter(), 1.0
    for k in range(n_steps):
        if fn is not None:
            m_c = np.broadcast_to(fn(hinges, k * cfg.control_period), hinges.shape).astype(float)
        try:
            sim.step(m_c)
        except BlowUpError as e:
            traj.error = str(e)  # keep everything up to the last good state
            break
        traj.record(sim.state, sim.energy(m_c)["total"], m_c)
        if progress and sim.state.t >= next_log:
            wall = time.perf_counter() - wall0
            progress(f"[run_scenario] t = {sim.state.t:7.2f} / {cfg.duration:g} s sim, "
                     f"real-time factor {sim.state.t / wall:6.1f}")
            next_log += max(1.0, cfg.duration / 10)
    return traj, sim


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="run_scenario", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--out", type=Path, help="output directory (default: the scenario's output.dir)")
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="override a scenario field")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, parse_overrides(args.set))
    except ParameterError as e:
        print(f"run_scenario: {e}", file=sys.stderr)
        return 2
    out = args.out or sc.output_dir
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    traj, sim = run(sc)
    wall = time.perf_counter() - t0
    path = out / sc.trajectory_file
    traj.save(path, sim.rod.grid, yaml.safe_dump(sc.sections))
    if traj.error:
        print(f"run_scenario: stopped early: {traj.error}; the trajectory up to then is in {path}", file=sys.stderr)
        return 3
    print(f"[run_scenario] {sc.name}: {traj.count - 1} steps, {traj.t[traj.count - 1]:.3f} s sim in {wall:.2f} s "
              f"wall (real-time factor {traj.t[traj.count - 1] / wall:.1f}), {sim.substeps} {sim.integrator} "
              f"substeps/step; wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
