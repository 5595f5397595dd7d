"""Process launcher for the node graph (the pip environment has no `ros2 launch`).

Starts every node as its own process from install/<pkg>/lib/<pkg>/<exe> with
`--ros-args --params-file`, watches them, forwards SIGINT/SIGTERM, and stops the graph when the
simulator finishes its run or any node dies. Node logs go to <out>/logs/<node>.log; the
simulator's progress lines are echoed.
"""
from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from ament_index_python.packages import get_package_prefix
from soft_arm_common import names
from soft_arm_common.heartbeat import PERIOD as BEAT_PERIOD
from soft_arm_common.heartbeat import finished, newest_stamp, read_beat
from soft_arm_common.report import REPORT_DIR, read_report

from .graph import BY_NAME, CONTAINER, LOOP_CHAIN, NODES, dump, parameters

STALL_TIMEOUT = 120.0   # [s] launch_graph's default: wall time without progress before a run is called stalled
SHUTDOWN = 30.0         # [s] at least, for the simulator to exit once its run is over (its last messages let out)


def executable(package: str, name: str) -> Path:
    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"{path} is not an executable: run scripts/setup.sh (colcon build) first")
    return path


def die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the launcher dies, even by SIGKILL (Linux
    PR_SET_PDEATHSIG; kept across exec). Our nodes stop cleanly on SIGTERM: the recorder closes
    its bag, and no node is left talking to the next run on the same domain."""
    import ctypes

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(1, signal.SIGTERM, 0, 0, 0) != 0:   # PR_SET_PDEATHSIG = 1
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_PDEATHSIG) failed")
    if os.getppid() == 1:   # the launcher died before prctl took effect
        os.kill(os.getpid(), signal.SIGTERM)


@dataclass
class Proc:
    name: str
    popen: subprocess.Popen
    log: object = None


@dataclass
class Launcher:
    scenario: object
    out_dir: Path
    nodes: tuple = tuple(n.name for n in NODES)   # start order (graph.NODES)
    extra_state_subscribers: int = 0
    extra_params: dict = field(default_factory=dict)
    env: dict | None = None
    echo: bool = True
    composed: bool = False   # every node in one process (container.py), not one process a node
    procs: list = field(default_factory=list)
    stop_signal: int | None = None  # set by forward_signals(); wait() then returns

    @property
    def bag_path(self) -> Path:
        return self.out_dir / "bag"

    @property
    def recording(self) -> bool:
        return names.RECORDER in self.nodes

    def log_of(self, name: str) -> Path:
        """The log a node writes: logs/<node>.log, or the container's when composed."""
        return self.out_dir / "logs" / f"{CONTAINER if self.composed else name}.log"

    def params_file(self) -> Path:
        """The graph's parameter file (graph.parameters) in the run directory."""
        path = self.out_dir / "graph_params.yaml"
        optional = tuple(t for name in self.nodes if BY_NAME[name] not in NODES for t in BY_NAME[name].subscribes)
        params = parameters(self.scenario, self.extra_state_subscribers, self.recording, bag=self.bag_path,
                            params_file=path, extra_subscribers=optional)
        for name in self.nodes:   # optional nodes (graph.LIVE_NODE): their sections' defaults
            node = BY_NAME[name]
            if node.fqn not in params:
                values = {k: v for sec in node.sections for k, v in sec.to_ros({}).items()}
                params[node.fqn] = {"ros__parameters": values}
        for node, values in self.extra_params.items():
            params[BY_NAME[node].fqn]["ros__parameters"].update(values)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        path.write_text(dump(params))
        return path

    def start(self) -> None:
        pfile = self.params_file()
        logs = self.out_dir / "logs"
        logs.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ if self.env is None else self.env)
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        env["PYTHONUNBUFFERED"] = "1"
        env[REPORT_DIR] = str(logs)   # every node writes logs/<node>.json when it stops (report.py)
        env["RCUTILS_LOGGING_BUFFERED_STREAM"] = "0"
        ns = ["-r", f"__ns:={names.NAMESPACE}", "--params-file", str(pfile)]
        if self.composed:
            runs = [(CONTAINER, [str(executable("soft_arm_bringup", "graph_container")), "--nodes",
                                 ",".join(self.nodes), "--ros-args", *ns])]
        else:
            runs = [(name, [str(executable(BY_NAME[name].package, BY_NAME[name].executable)), "--ros-args", *ns])
                    for name in self.nodes]
        for name, cmd in runs:
            log = open(logs / f"{name}.log", "w")  # noqa: SIM115 (closed in stop())
            # Each node leads its own process group, so a terminal's Ctrl-C reaches only us and
            # we stop the nodes in order.
            p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                 preexec_fn=die_with_parent)
            self.procs.append(Proc(name, p, log))

    def alive(self) -> dict:
        return {p.name: p.popen.poll() is None for p in self.procs}

    def wait(self, timeout: float | None = None, main: str = names.SIM, stall: float | None = None) -> str:
        """Wait until `main` exits (the run is over), a node dies, a forwarded signal arrives, the
        run stalls or the timeout. Returns the reason: "finished", "<node> exited with code N",
        "signal N", "stalled: <what stopped>" (no progress for `stall` s of wall time: the
        simulator's newest state stamp did not grow, heartbeat.py) or "timeout" (`timeout` s of
        wall time in all). None: no such limit; a run that progresses is never stopped by `stall`."""
        start = time.monotonic()
        end = math.inf if timeout is None else start + timeout
        sim_log = self.log_of(main)
        main_proc = CONTAINER if self.composed else main
        echoed = 0
        newest, progressed, check = None, start, start + 1.0
        while (now := time.monotonic()) < end:
            if self.stop_signal is not None:
                return f"signal {self.stop_signal}"
            echoed = self._echo(sim_log, echoed)
            for p in self.procs:
                rc = p.popen.poll()
                if rc is not None:
                    self._echo(sim_log, echoed)
                    if p.name == main_proc and rc == 0:
                        return "finished"
                    name = p.name
                    if self.composed:   # the node that ended the run, as the container reported it
                        name = (read_report(self.out_dir / "logs", CONTAINER) or {}).get("ended_by") or CONTAINER
                    return f"{name} exited with code {rc}{self.why(name, rc)}"
            if stall is not None and now >= check:
                check = now + 1.0
                beat = read_beat(self.out_dir / "logs", main)
                s = (newest_stamp(beat, names.STATE), finished(beat))   # its run's end counts too
                if s != newest:
                    newest, progressed = s, now
                elif now - progressed >= (max(stall, SHUTDOWN) if s[1] else stall):
                    return f"stalled: {self.stalled(now - progressed, *s)}"
            time.sleep(0.05)
        return "timeout"

    def stalled(self, idle: float, sim_ns: int | None, done: bool = False) -> str:
        """What stopped a run that made no progress for `idle` s: the first node of the loop
        (graph.LOOP_CHAIN, in the order a step's answer takes) whose newest answer is behind the
        simulator's newest state (sim_ns), with whether it still spins (its heartbeat's age), or
        the simulator itself when every node answered."""
        logs, wall = self.out_dir / "logs", time.time()

        def age(beat):
            return math.inf if not beat else wall - beat["wall"]

        def spins(beat):
            a = age(beat)
            if a == math.inf:
                return "it has written no heartbeat (not started, or stuck from the start)"
            if a > 3 * BEAT_PERIOD + 1.0:
                return f"its heartbeat is {a:.0f} s old: it is stuck in a callback, or frozen"
            return f"it still spins (heartbeat {a:.1f} s old) but has not answered: its input did not reach it"
        head = f"no progress for {idle:.0f} s of wall time"
        sim_beat = read_beat(logs, names.SIM)
        if done:
            return f"{head}: {names.SIM} finished its run but did not exit (its heartbeat is {age(sim_beat):.0f} s old)"
        if sim_ns is None:
            return (f"{head}, and no state published: the simulator is still waiting for its start condition "
                    f"(graph.wait_for; {spins(sim_beat)}); see {self.log_of(names.SIM)}")
        head += f" at t = {sim_ns * 1e-9:.4f} s sim"
        for name, topic in LOOP_CHAIN:
            if name not in self.nodes:
                continue
            beat = read_beat(logs, name)
            s = newest_stamp(beat, topic)
            if s is None or s < sim_ns:
                got = f"no {topic}" if s is None else f"{topic} for t = {s * 1e-9:.4f} s at the newest"
                return f"{head}: {name} stopped (its last heartbeat shows {got}); {spins(beat)}"
        return f"{head}: {names.SIM} stopped, every node answered its state; {spins(sim_beat)}"

    def why(self, name: str, rc: int) -> str:
        """What a node that exited with rc said last: ': no space left on <out>' for ENOSPC (its log
        may be cut off on that disk), else its last error line, if any."""
        import errno

        if rc == errno.ENOSPC:
            return f": no space left on {self.out_dir}"
        try:
            lines = self.log_of(name).read_text(errors="replace").splitlines()
        except OSError:
            return ""
        if self.composed:   # the container's log: that node's lines (rclpy names the logger)
            own = ("invalid parameters", "graph_container")
            lines = [ln for ln in lines if f".{name}]" in ln or ln.startswith(own)]
        errors = [ln for ln in lines if "ERROR" in ln or ln.startswith(("invalid parameters", name))]
        return f": {errors[-1].split(']: ', 1)[-1].strip()}" if errors else ""

    def _echo(self, path: Path, offset: int) -> int:
        if not self.echo or not path.exists():
            return offset
        with open(path) as f:
            f.seek(offset)
            chunk = f.read()
        for line in chunk.splitlines():
            if "real-time factor" in line or "run complete" in line or "ERROR" in line:
                print(f"[{path.stem}] {line.split(']: ', 1)[-1]}", flush=True)
        return offset + len(chunk.encode())

    def stop(self, grace: float = 5.0) -> dict:
        """Stop the graph: the simulator and controllers first, the recorder last (so it closes a
        bag that holds everything they sent). SIGINT, then SIGTERM, then SIGKILL; returns exit
        codes. No orphan is left."""
        if self.composed:   # the container stops its recorder last itself, after it drained
            self._stop_group(self.procs, grace, patience=RECORDER_PATIENCE if self.recording else 0.0)
        else:
            order = [p for p in self.procs if p.name != names.RECORDER]
            self._stop_group(order, grace)
            time.sleep(0.3 if self.recording else 0.0)  # the last messages in flight reach the recorder
            self._stop_group([p for p in self.procs if p.name == names.RECORDER], grace, patience=RECORDER_PATIENCE)
        codes = {}
        for p in self.procs:
            codes[p.name] = p.popen.wait()
            if p.log:
                p.log.close()
        if self.composed:   # each node's code is the container's
            codes.update(dict.fromkeys(self.nodes, codes.get(CONTAINER)))
        return codes

    def _stop_group(self, procs, grace: float, patience: float = 0.0) -> None:
        """SIGINT, then SIGTERM, then SIGKILL. patience [s]: after SIGINT, a process that is still
        working (its CPU time grows) or is stopped (SIGSTOP: it works again once continued) is
        waited for up to this long in all before it gets SIGTERM (the recorder: it drains and
        closes the bag)."""
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            running = [p for p in procs if p.popen.poll() is None]
            if not running:
                break
            for p in running:
                try:
                    os.killpg(p.popen.pid, sig)
                except ProcessLookupError:
                    pass
            t0 = time.monotonic()
            end = t0 + wait
            while any(p.popen.poll() is None for p in running):
                now = time.monotonic()
                if now >= end:
                    if sig != signal.SIGINT or now - t0 >= patience or not any(
                            busy(p.popen.pid) for p in running if p.popen.poll() is None):
                        break
                    end = now + 1.0   # still busy, or stopped: another second
                    if patience and now - t0 + 1.0 >= patience:
                        print(f"[launcher] {', '.join(p.name for p in running)}: still not done {patience:.0f} s "
                              f"after SIGINT; stopping it harder", flush=True)
                time.sleep(0.05)


RECORDER_PATIENCE = 60.0   # [s] how long a recorder that is still busy after SIGINT is waited for


_CPU = {}


def busy(pid: int) -> bool:
    """Whether process pid used CPU since the last call (or is stopped: state T), from /proc."""
    try:
        fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
    except OSError:
        return False
    state, cpu = fields[0], int(fields[11]) + int(fields[12])   # state, utime + stime [ticks]
    grew = cpu != _CPU.get(pid)
    _CPU[pid] = cpu
    return state in ("T", "t") or grew


@contextlib.contextmanager
def forward_signals(launcher: Launcher):
    """Within the block, SIGINT/SIGTERM only set `launcher.stop_signal`; `wait()` then returns and
    the caller stops the graph. The handler does no work itself: stopping from inside it
    deadlocked when the signal interrupted Popen.poll(), whose non-reentrant waitpid lock the
    handler's Popen.wait() then waited for. The previous handlers are restored on exit."""
    def handler(signum, _frame):
        launcher.stop_signal = signum
        os.write(2, f"[launcher] signal {signum}: stopping the graph\n".encode())  # no buffered I/O here
    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield launcher
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)
