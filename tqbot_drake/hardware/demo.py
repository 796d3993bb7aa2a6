"""``tqbot lcm-demo``: the bridge (sim driver) and the controller as two processes over UDP
multicast in a private network namespace, walking the trot.

The namespace has only a loopback interface with multicast on and a route for 224.0.0.0/4, so
nothing leaves it. As root it is ``unshare -n`` (a network namespace: the processes keep the
right to real-time scheduling, which both ask for); otherwise ``unshare -rn`` (a user and
network namespace, no root needed, where Linux refuses SCHED_FIFO: both warn and run without).
``load`` CPU hogs (busy loops, ``nice`` 0, started before and stopped after the demo) make it
the busy machine the bridge's hold window is for. Inside,
the demo starts ``tqbot bridge --driver sim`` and ``tqbot control``, watches the statuses, kills
the controller (SIGKILL) once the robot has walked ``duration`` seconds, lets the bridge run on
so its watchdog acts, then stops it and reads its summary and log. Then it walks the same trot
(same scenario, the sim driver's ``a1`` actuator model) in one process for the same time.

Reported (``--json`` keys): ``distance_m`` (the middle segment's travel until the kill),
``in_process_distance_m``, ``commands_per_s`` (applied by the bridge, first to last),
``latency_ms_p50`` / ``latency_ms_p99`` (status published → its command received, in the
bridge), ``rejected`` (messages the bridge refused), ``watchdog_damping_periods`` (control
periods from the kill to the bridge's switch to damping; the motors get the damping command at
the next tick: ``watchdog_damping_command_periods``), ``watchdog_after_last_command_periods``
(from the last command the bridge accepted to the switch: by design the hold window, the
bridge waking at that deadline; more by however late it wakes), ``late_commands`` (applied
more than ``late_after_periods`` after the previous one), ``max_command_gap_ms``,
``command_gap_periods`` (the gaps' histogram), ``overruns`` and ``max_tick_late_periods`` (how
late the bridge's worst period started: a bridge simulating the robot on a busy host is
itself late, and its watchdog acts at its first tick after the deadline),
``watchdog_trips_before_kill``, ``namespace``
and ``realtime`` (what the bridge was granted), ``start_lag_periods`` (how far the controller's
clock was ahead of the robot's physics when the first command was applied: the periods from
the status that command answers to the tick that applied it), and the paths of the log and
summaries.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import lcm
import numpy as np

from tqbot_drake import metrics
from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.errors import UserError
from tqbot_drake.wire.config import load_hardware_config
from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_status_t

DEMO_URL = "udpm://239.255.76.67:7671?ttl=0"
NETNS_SETUP = ("ip link set lo up && ip link set lo multicast on && "
               "ip route add 224.0.0.0/4 dev lo && exec \"$@\"")


def netns_prefix() -> list[str]:
    """The command prefix running what follows in a fresh loopback-only network namespace:
    ``unshare -n`` as root (real-time scheduling stays allowed), else ``unshare -rn``."""
    return ["unshare", netns_kind(), "sh", "-c", NETNS_SETUP, "sh"]


def netns_kind() -> str:
    """``-n`` as root, ``-rn`` (a user namespace too) otherwise."""
    return "-n" if os.geteuid() == 0 else "-rn"


def start_cpu_hogs(count: int, seconds: float) -> list:
    """``count`` busy-loop processes that end by themselves after ``seconds`` (and with this
    one: each polls its parent)."""
    code = ("import os, time\n"
            f"end = time.monotonic() + {float(seconds)!r}\n"
            "parent = os.getppid()\n"
            "while time.monotonic() < end and os.getppid() == parent:\n"
            "    sum(range(10000))\n")
    return [subprocess.Popen([sys.executable, "-c", code]) for _ in range(int(count))]


def stop(processes) -> None:
    for p in processes:
        if p.poll() is None:
            p.kill()
        p.wait()


def netns_available() -> str | None:
    """None when private network namespaces work here, else why not."""
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "unshare or ip (util-linux, iproute2) not installed"
    try:
        result = subprocess.run([*netns_prefix(), "true"], capture_output=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"unshare failed: {e}"
    if result.returncode != 0:
        return f"unshare {netns_kind()} refused: {result.stderr.decode().strip()}"
    return None


def _tqbot(*args) -> list[str]:
    return [sys.executable, "-m", "tqbot_drake.cli", *args]


def run_inner(duration: float, out: Path, scenario_file=None, url: str = DEMO_URL) -> dict:
    """Inside the namespace: the two processes, the kill, the watchdog."""

    hw = load_hardware_config(scenario_file)
    period = 1.0 / hw.control_rate_hz
    out.mkdir(parents=True, exist_ok=True)
    scenario_args = ["--scenario", str(scenario_file)] if scenario_file else []
    log_path, summary_path = out / "bridge.lcmlog", out / "bridge_summary.json"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    control_log = open(out / "control.log", "w")
    bridge_log = open(out / "bridge.log", "w")
    control = subprocess.Popen(_tqbot("control", "--lcm-url", url, "--gait", "trot",
                                      *scenario_args), stdout=control_log,
                               stderr=subprocess.STDOUT, env=env)
    bridge = subprocess.Popen(_tqbot("bridge", "--driver", "sim", "--lcm-url", url,
                                     "--log", str(log_path), "--summary", str(summary_path),
                                     *scenario_args), stdout=bridge_log,
                              stderr=subprocess.STDOUT, env=env)
    lc = lcm.LCM(url)
    latest = {}

    def on_status(channel, data):
        msg = tqbot_status_t.decode(data)
        latest["utime"] = msg.utime
        if msg.mode == tqbot_status_t.MODE_RUN and "run_utime" not in latest:
            latest["run_utime"] = msg.utime  # the robot walks from here

    lc.subscribe(hw.status_channel, on_status)
    kill_time = kill_utime = None
    deadline = time.monotonic() + 60.0 + 5.0 * duration
    try:
        while time.monotonic() < deadline:
            lc.handle_timeout(100)
            if bridge.poll() is not None or control.poll() is not None:
                raise UserError(f"a demo process ended early (bridge rc {bridge.poll()}, "
                                f"control rc {control.poll()}); see {out}/*.log")
            # `duration` of walking, however long the controller took to start (beside busy
            # loops it came up 2.2 s after the bridge, once more than a 2 s demo's duration).
            if "run_utime" in latest and (latest["utime"] - latest["run_utime"]) * 1e-6 \
                    >= duration:
                kill_time, kill_utime = time.monotonic(), latest["utime"]
                control.send_signal(signal.SIGKILL)
                break
        else:
            raise UserError(f"the robot did not reach {duration} s within the demo's time")
        control.wait(timeout=10)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:  # the watchdog, and a little damping after it
            lc.handle_timeout(50)
        bridge.send_signal(signal.SIGTERM)
        bridge.wait(timeout=30)
    finally:
        for p in (control, bridge):
            if p.poll() is None:
                p.kill()
                p.wait()
        control_log.close()
        bridge_log.close()
    summary = json.loads(summary_path.read_text())
    damping = [c["monotonic_s"] for c in summary["mode_changes"] if c["mode"] == "damping"]
    # The tick that first sent the motors damping.
    sent = [c["monotonic_s"] for c in summary["motor_mode_changes"] if c["mode"] == "damping"]
    damping_status = sent[0] if sent else None
    driver = summary["driver"]
    times, positions = np.array(driver["times_s"]), np.array(driver["positions_m"])
    walked = positions[times <= kill_utime * 1e-6 + 1e-9]
    trips_before_kill = sum(1 for c in summary["mode_changes"]
                            if c["mode"] == "damping" and c["monotonic_s"] < kill_time)
    first, last = summary["first_command_monotonic_s"], summary["last_command_monotonic_s"]
    # The controller's clock starts at the status its first command answers; the physics
    # at the tick that applied that command.
    answered = summary["first_command_utime_s"]
    start_lag = None if answered is None else round((driver["held_s"] - answered) / period, 3)
    return dict(duration_s=kill_utime * 1e-6, held_s=driver["held_s"],
                walked_s=kill_utime * 1e-6 - driver["held_s"], start_lag_periods=start_lag,
                distance_m=float(metrics.travel_distance(walked)),
                commands_per_s=(summary["commands_applied"] - 1) / (last - first),
                latency_ms_p50=summary["latency_ms_p50"], latency_ms_p99=summary["latency_ms_p99"],
                rejected=summary["rejected_total"], overruns=summary["overruns"],
                max_tick_late_periods=summary["max_tick_late_ms"] * 1e-3 / period,
                watchdog_damping_periods=(damping[0] - kill_time) / period if damping else None,
                watchdog_damping_command_periods=(damping_status - kill_time) / period
                if damping_status else None,
                watchdog_after_last_command_periods=(damping[0] - last) / period
                if damping else None,
                watchdog_trips=summary["watchdog_trips"],
                watchdog_trips_before_kill=trips_before_kill,
                late_commands=summary["late_commands"],
                max_command_gap_ms=summary["max_command_gap_ms"],
                command_gap_periods=summary["command_gap_periods"],
                rejected_mode=summary["rejected_mode"],
                realtime=summary["realtime"], namespace=f"unshare {netns_kind()}",
                control_realtime="warning: running without real-time" not in
                (out / "control.log").read_text(),
                log=str(log_path), bridge_summary=str(summary_path))


def run_demo(duration: float = 5.0, out="out/lcm_demo", scenario_file=None,
             in_process: bool = True, load: int = 0) -> dict:
    """`tqbot lcm-demo`: re-runs itself inside a private namespace (beside ``load`` CPU hogs),
    then the one-process reference; returns the report."""
    if not duration > 0:
        raise UserError(f"--duration must be positive, got {duration}")
    if load < 0:
        raise UserError(f"--load must not be negative, got {load}")
    why = netns_available()
    if why is not None:
        raise UserError(f"the demo needs a private network namespace: {why}")
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile("r", suffix=".json", dir=out, delete=False) as f:
        report_path = Path(f.name)
    args = ["--duration", str(duration), "--out", str(out), "--report", str(report_path)]
    if scenario_file:
        args += ["--scenario", str(scenario_file)]
    hogs = start_cpu_hogs(load, 90.0 + 10.0 * duration)
    try:
        result = subprocess.run([*netns_prefix(), sys.executable, "-m",
                                 "tqbot_drake.hardware.demo", *args], capture_output=True,
                                text=True)
    finally:
        stop(hogs)
    if result.returncode != 0:
        raise UserError(f"the demo failed inside its namespace: {result.stderr.strip()[-2000:]}")
    report = json.loads(report_path.read_text())
    report_path.unlink()
    report["load"] = int(load)
    if in_process:
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.scenario import load_scenario
        from tqbot_drake.walking import run_walk
        scenario = load_scenario(scenario_file) if scenario_file else load_scenario()
        scenario.actuators.driver = "a1"  # the sim driver's motors
        walk = run_walk(scenario, "trot", report["walked_s"])  # the same simulated time
        report["in_process_distance_m"] = walk.travel_distance_m
        report["distance_ratio"] = report["distance_m"] / walk.travel_distance_m
    write_text_atomic(out / "lcm_demo.json", json.dumps(report, indent=2) + "\n")
    return report


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="the demo's part inside the namespace")
    parser.add_argument("--duration", type=float, required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--report", required=True)
    parser.add_argument("--scenario")
    args = parser.parse_args(argv)
    report = run_inner(args.duration, Path(args.out), args.scenario)
    Path(args.report).write_text(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
