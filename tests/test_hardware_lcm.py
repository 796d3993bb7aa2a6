"""The hardware interface with Drake: the hardware station's ports, the controller against the
bridge on one memq:// bus, the Drake-free bridge process, and the two-process tests over
udpm:// inside a private network namespace (skipped where namespaces are unavailable)."""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from tqbot_drake.hardware.demo import netns_available, netns_prefix

ROOT = Path(__file__).resolve().parent.parent
NO_NETNS = netns_available()


def _lcm():
    from pydrake.lcm import DrakeLcm
    return DrakeLcm("memq://")


def test_hardware_station_has_the_simulated_stations_robot_ports(scenario):
    from tqbot_drake.station import make_station
    hardware = make_station(scenario, hardware=True, lcm=_lcm())
    simulated = make_station(scenario, visual=False)

    def names(system, kind):
        ports = (system.get_input_port(i) for i in range(system.num_input_ports())) \
            if kind == "in" else (system.get_output_port(i)
                                  for i in range(system.num_output_ports()))
        return {p.get_name(): p.size() for p in ports}
    hw_out, sim_out = names(hardware, "out"), names(simulated, "out")
    assert names(hardware, "in") == {"tqbot.command": 80}
    for name in ("tqbot.measured_joint_state", "imu.attitude", "imu.angular_velocity",
                 "imu.acceleration", "tqbot.foot_contact"):
        assert hw_out[name] == sim_out[name]
    assert not any(n.startswith("plant.") or n == "tqbot.state" for n in hw_out)
    assert set(hw_out) - set(sim_out) == {"hardware.status_time", "hardware.bridge_mode"}


def test_controller_side_imports_nothing_of_the_simulated_station():
    code = ("import sys; import tqbot_drake.controller, tqbot_drake.rl.policy, "
            "tqbot_drake.hardware.control; print('tqbot_drake.station' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True).stdout.strip()
    assert out == "False"


def _sim_bridge_and_controller(scenario, policy=None, gait="trot"):
    """(lcm, bridge, controller, driver) on one memq bus, the bridge on the robot's clock."""
    from tqbot_drake.hardware.bridge import Bridge, DrakeLcmBus
    from tqbot_drake.hardware.control import ControlLoop
    from tqbot_drake.hardware.sim_driver import SimDriver
    lcm = _lcm()
    driver = SimDriver(scenario=scenario)
    bridge = Bridge(scenario.hardware, driver, DrakeLcmBus(lcm),
                    clock=lambda: driver.time_us() * 1e-6)
    return lcm, bridge, ControlLoop(scenario, gait, policy=policy, lcm=lcm), driver


def _lockstep(scenario, seconds, policy=None, gait="trot"):
    lcm, bridge, control, driver = _sim_bridge_and_controller(scenario, policy, gait)
    bridge.start()
    control.wait(1.0, "first status")
    control.arm()
    bridge.step()  # still holding: the controller's clock starts at a status after arming
    control.wait(1.0, "a status after arming")
    for _ in range(int(round(seconds * scenario.hardware.control_rate_hz))):
        control.answer()
        lcm.HandleSubscriptions(0)
        bridge.step()
        control.wait(1.0, "next status")
    return bridge, control, driver


def test_controller_walks_the_sim_bridge_on_one_memq_bus_as_in_one_process(scenario):
    """The trot through the hardware station, the LCM messages and the bridge's supervisor
    (lock-step on one memq:// bus) goes where the same trot goes in one diagram."""
    import copy

    from tqbot_drake.walking import run_walk
    bridge, control, driver = _lockstep(scenario, 2.0)
    summary = bridge.summary(0.0)
    assert summary["rejected_total"] == 0 and summary["watchdog_trips"] == 0
    assert summary["commands_applied"] == 600 and summary["mode"] == "run"
    a1 = copy.deepcopy(scenario)
    a1.actuators.driver = "a1"
    reference = run_walk(a1, "trot", 2.0)
    lcm_distance = driver.summary()["distance_m"]
    assert lcm_distance == pytest.approx(reference.travel_distance_m, rel=0.05)
    assert lcm_distance > 0.1


def test_controller_clock_starts_at_a_status_sent_after_it_armed(scenario):
    """A controller that comes up after the bridge has sent statuses answers none of those:
    its clock starts at the first status after arming, which the robot, held on its stand
    until then, starts moving at (no lead of the CPG over the physics)."""
    lcm, bridge, control, driver = _sim_bridge_and_controller(scenario)
    bridge.start()
    for _ in range(30):  # statuses sent while the controller was starting
        bridge.step()
    control.wait(1.0, "first status")
    control.arm()
    with pytest.raises(RuntimeError, match="call wait"):
        control.answer()
    bridge.step()
    control.wait(1.0, "a status after arming")
    assert control.answer() == 0.0
    assert control.t0 == driver.time_us() == round(31 / 300 * 1e6)  # 31 periods, in us
    lcm.HandleSubscriptions(0)
    bridge.step()
    assert bridge.supervisor.counters["commands_applied"] == 1
    assert driver.summary()["held_s"] == pytest.approx(31 / 300)


def _shipped_feedback_policies(reads_feet: bool) -> list:
    """The shipped feedback policies that do (or do not) observe the feet's contacts."""
    from tqbot_drake.rl.policy import load_policy_file
    found = []
    for path in sorted((ROOT / "policies").glob("feedback_*/policy.pt")):
        extras = load_policy_file(path.parent)[1]["config"]["env"].get("observation_extras") or []
        if ("foot_contact" in extras) == reads_feet:
            found.append(path.parent)
    return found


def test_a_shipped_policy_runs_against_the_bridge(scenario):
    """A shipped feedback policy that observes the feet's contacts drives the sim bridge: the
    statuses carry the feet (the standing robot's four down), the hardware station passes
    them to the policy."""
    policies = _shipped_feedback_policies(reads_feet=True)
    if not policies:
        pytest.skip("no shipped feedback policy reads the feet's contacts")
    lcm, bridge, control, driver = _sim_bridge_and_controller(scenario, str(policies[0]))
    assert control.reads_feet
    bridge.start()
    control.wait(1.0, "first status")
    assert control.latest.msg.feet_valid and all(control.latest.msg.foot_contact)
    control.arm()
    bridge.step()
    control.wait(1.0, "a status after arming")
    seen = []
    for _ in range(150):
        control.answer()
        lcm.HandleSubscriptions(0)
        bridge.step()
        control.wait(1.0, "next status")
        seen.append(list(control.latest.msg.foot_contact))
    assert bridge.supervisor.counters["commands_applied"] == 150
    assert control.parts["feedback"] is not None
    # A trot lifts feet: the statuses report some feet up, and never none valid.
    assert not np.all(seen) and np.any(seen)
    port = control.diagram.GetSubsystemByName("station").GetOutputPort("tqbot.foot_contact")
    np.testing.assert_array_equal(port.Eval(control.parts["station"].GetMyContextFromRoot(
        control.context)), np.asarray(control.latest.msg.foot_contact, float))


def _attitude_policy(folder) -> None:
    """A linear (ES) feedback-offset policy reading the IMU's roll and pitch alone, exported to
    ``folder`` (random weights: what it commands does not matter here)."""
    from tqbot_drake.rl.es import FeatureSpec, export_mean
    from tqbot_drake.rl.tasks import load_config, make_task
    config = load_config(data="env: {prior: trot_rough_all, prior_outside: hold}\n"
                         "es: {inputs: {feedback: [attitude]}}")
    task = make_task("feedback-offset", config)
    spec = FeatureSpec(task, config)
    theta = np.random.default_rng(0).normal(scale=0.01, size=spec.num_parameters)
    folder.mkdir(parents=True, exist_ok=True)
    export_mean(folder, task, config, spec, theta, 0, 0)


def test_a_policy_that_reads_the_feet_refuses_a_bridge_without_foot_sensors(scenario, tmp_path):
    """The A1 driver (emulated motors on ptys) has no foot sensors: its statuses say
    feet_valid false, and a controller with a foot-contact policy refuses to arm on them,
    naming why, instead of telling the policy every foot is in the air."""
    from tqbot_drake.errors import UserError
    from tqbot_drake.hardware.bridge import Bridge, DrakeLcmBus
    from tqbot_drake.hardware.control import ControlLoop
    from tqbot_drake.hardware.drivers import A1Driver
    from tqbot_drake.wire.a1_emulator import MotorEmulator
    from tqbot_drake.wire.config import HardwareConfig
    policies = _shipped_feedback_policies(reads_feet=True)
    if not policies:
        pytest.skip("no shipped feedback policy reads the feet's contacts")
    config = HardwareConfig()
    config.reply_timeout_s = 1.0
    emulators = []
    for chain in config.chains:
        emulators.append(MotorEmulator(chain.ids, config.gear_ratio))
        chain.port = emulators[-1].port
    try:
        lcm = _lcm()
        driver = A1Driver(config)
        assert not driver.has_feet
        bridge = Bridge(config, driver, DrakeLcmBus(lcm))
        control = ControlLoop(scenario, policy=str(policies[0]), lcm=lcm)
        bridge.start()
        control.wait(1.0, "first status")
        assert not control.latest.msg.feet_valid
        with pytest.raises(UserError, match="reads the feet's contacts.*feet_valid false"):
            control.arm()
        # No IMU either (imu_valid false): a policy that reads the attitude (and no feet)
        # is refused too, naming the IMU, instead of being told the body is level.
        assert not control.latest.msg.imu_valid
        tilt = tmp_path / "tilt"
        _attitude_policy(tilt)
        control = ControlLoop(scenario, policy=str(tilt), lcm=lcm)
        assert control.reads_imu and not control.reads_feet
        bridge.step()
        control.wait(1.0, "a status")
        with pytest.raises(UserError, match="reads the IMU's attitude.*imu_valid false"):
            control.arm()
        plain = ControlLoop(scenario, lcm=lcm)  # the trot alone reads no feet: it arms
        assert not plain.reads_feet and not plain.reads_imu
        bridge.step()
        plain.wait(1.0, "a status")
        plain.arm()
        bridge.step()
        plain.wait(1.0, "a status after arming")
        plain.answer()
        driver.close()
    finally:
        for e in emulators:
            e.close()


def test_two_controllers_against_one_bridge_only_the_first_drives(scenario):
    """Two `tqbot control` runs on one bus answer every status, in either order: the bridge
    follows the one that armed it and refuses every command of the other."""
    from tqbot_drake.hardware.control import ControlLoop
    lcm, bridge, first, driver = _sim_bridge_and_controller(scenario)
    second = ControlLoop(scenario, "bound", lcm=lcm)  # another gait: a mix would show
    assert first.controller_id != second.controller_id
    bridge.start()
    for control in (first, second):
        control.wait(1.0, "first status")
        control.arm()
    bridge.step()
    for control in (first, second):
        control.wait(1.0, "a status after arming")
    first.answer()  # the first controller takes the robot out of HOLD
    lcm.HandleSubscriptions(0)
    second.answer()
    lcm.HandleSubscriptions(0)
    bridge.step()
    periods = 150
    for k in range(periods):
        for control in ((first, second) if k % 2 else (second, first)):
            control.wait(1.0, "next status")
            control.answer()
            lcm.HandleSubscriptions(0)
        bridge.step()
    counters = bridge.supervisor.counters
    assert bridge.supervisor.controller_id == first.controller_id
    assert counters["commands_applied"] == periods + 1
    assert counters["rejected_controller"] == periods + 1  # every one of the second's
    assert counters["rejected_order"] == 0 and bridge.supervisor.mode == 1  # RUN


def test_controller_reads_what_arrived_before_judging_the_bridge_silent(scenario, monkeypatch):
    """A controller stopped inside its wait (here: its clock jumps 2 s at every reading, as
    after a SIGSTOP) finds the status that arrived meanwhile and answers it; before, it judged
    the bridge silent without reading the bus ("no status within 0.5 s") though the bridge had
    published every status."""
    import time as time_module

    from tqbot_drake.hardware import control as control_module
    bridge, control, _ = _lockstep(scenario, 0.1)
    control.answer()
    lcm = control.lcm
    lcm.HandleSubscriptions(0)
    bridge.step()  # the bridge's next status, queued on the bus
    clock = [time_module.monotonic()]

    def stalled():
        clock[0] += 2.0
        return clock[0]
    monkeypatch.setattr(control_module.time, "monotonic", stalled)
    control.wait(0.5, "the bridge stopped answering")
    monkeypatch.undo()
    control.answer()
    assert control.answered == 32


def test_controller_reports_a_bridge_its_own_stall_stopped(scenario, command_text):
    """The controller stops answering for 1.3 s while the bridge runs on: the bridge's watchdog
    damps, then goes passive. On resuming, the controller reads that from the statuses and
    ends the run saying so (mode, watchdog trip, --rearm) instead of answering a bridge that
    refuses every command or blaming it for silence."""
    from tqbot_drake.commands.common import Outcome
    from tqbot_drake.commands.robot import cmd_control  # noqa: F401 (the command's module)
    bridge, control, _ = _lockstep(scenario, 0.2)
    assert control.check_bridge() is None
    control.answer()
    for _ in range(390):  # 1.3 s of bridge periods without an answer
        control.lcm.HandleSubscriptions(0)
        bridge.step()
    control.wait(0.5, "the bridge stopped answering")
    said = control.check_bridge()
    assert said is not None and "passive mode" in said and "watchdog tripped 1 time" in said
    assert "tqbot control --rearm" in said
    summary = control.summary()
    assert summary["bridge_mode"] == "passive" and summary["bridge_stopped"] == said
    text = command_text("control", summary)
    assert text.splitlines()[-1] == f"tqbot control: {said}"
    assert isinstance(Outcome(summary, 1).code, int)


@pytest.mark.skipif(NO_NETNS is not None, reason=f"no private network namespace: {NO_NETNS}")
def test_control_after_a_two_second_stall_reports_the_bridge_not_silence(tmp_path,
                                                                         realtime_exclusive):
    """`tqbot bridge --driver sim` and `tqbot control` (text output) as two processes over
    udpm://; the controller is stopped (SIGSTOP) for 2 s mid-walk, then continued. The bridge
    damps and goes passive; the controller ends with exit 1 and one line saying so — no
    traceback, no "stopped answering". Before: a traceback printing the result (a dict value
    under a number format), or a silence the controller itself had caused."""
    url = "udpm://239.255.76.67:7673?ttl=0"
    script = textwrap.dedent(f"""
        import lcm, signal, subprocess, sys, time
        from tqbot_drake.wire.lcmtypes.tqbot_lcm import tqbot_status_t
        tqbot = [sys.executable, "-m", "tqbot_drake.cli"]
        bridge = subprocess.Popen(tqbot + ["bridge", "--driver", "sim", "--duration", "30",
                                  "--lcm-url", "{url}", "--log", "{tmp_path}/b.lcmlog"],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        control = subprocess.Popen(tqbot + ["control", "--lcm-url", "{url}", "--wait", "60"],
                                   stdout=open("{tmp_path}/control.out", "w"),
                                   stderr=subprocess.STDOUT)
        lc, seen = lcm.LCM("{url}"), {{}}
        def status(channel, data):
            msg = tqbot_status_t.decode(data)
            seen.setdefault("run", msg.utime if msg.mode == msg.MODE_RUN else None)
            if seen["run"] is None and msg.mode == msg.MODE_RUN:
                seen["run"] = msg.utime
            seen["utime"] = msg.utime
        lc.subscribe("TQBOT_STATUS", status)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and control.poll() is None:
            lc.handle_timeout(50)
            if seen.get("run") is not None and seen["utime"] - seen["run"] > 1.5e6:
                break
        control.send_signal(signal.SIGSTOP)
        time.sleep(2.0)
        control.send_signal(signal.SIGCONT)
        rc = control.wait(timeout=60)
        bridge.send_signal(signal.SIGTERM)
        bridge.wait(timeout=30)
        print(rc)
    """)
    result = subprocess.run([*netns_prefix(), sys.executable, "-c", script], cwd=ROOT,
                            capture_output=True, text=True, timeout=300,
                            env=dict(os.environ, PYTHONPATH=str(ROOT)))
    assert result.returncode == 0, result.stderr
    rc = int(result.stdout.strip().splitlines()[-1])
    out = (tmp_path / "control.out").read_text()
    assert "Traceback" not in out and "stopped answering" not in out, out
    assert rc == 1, out
    last = out.strip().splitlines()[-1]
    assert last.startswith("tqbot control: the bridge is in ") and "--rearm" in last, out
    assert "watchdog tripped" in last, out


def test_control_says_when_no_robot_answers(capsys):
    from tqbot_drake.cli import main
    rc = main(["control", "--lcm-url", "memq://", "--wait", "0.3"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "tqbot: error: no status on TQBOT_STATUS within 0.3 s" in err


def test_real_time_scheduling_is_the_loops_alone(capsys):
    """An in-process `tqbot control` that fails (no robot) leaves its caller's scheduling as it
    was; inside the loop (where granted: root), the loop runs SCHED_FIFO and a process it
    starts runs SCHED_OTHER. Before, a test's in-process controller left pytest at SCHED_FIFO
    49 for good, and with it every process the rest of its shard started."""
    from tqbot_drake.cli import main
    from tqbot_drake.hardware.realtime import current_scheduling, realtime_scheduling
    before = current_scheduling()
    assert main(["control", "--lcm-url", "memq://", "--wait", "0.2"]) == 2
    assert current_scheduling() == before
    child = [sys.executable, "-c", "import os; print(os.sched_getscheduler(0))"]
    with realtime_scheduling(10, "test") as granted:
        inside = current_scheduling()
        in_child = int(subprocess.run(child, capture_output=True, text=True).stdout)
    assert current_scheduling() == before
    if granted["granted"]:
        assert inside == dict(policy="SCHED_FIFO", priority=10)
        assert in_child == os.SCHED_OTHER
    else:
        assert inside == before and "refused" in granted["reason"]
        assert "without real-time scheduling" in capsys.readouterr().err


BLOCK_PYDRAKE = textwrap.dedent("""
    import builtins, sys
    _real = builtins.__import__
    def _guard(name, *args, **kwargs):
        if name == "pydrake" or name.startswith("pydrake."):
            raise ModuleNotFoundError(f"No module named {name!r} (blocked)", name=name)
        return _real(name, *args, **kwargs)
    builtins.__import__ = _guard
""")


def test_bridge_runs_without_pydrake_on_emulated_a1_motors(tmp_path):
    """`tqbot bridge --driver a1` with pydrake unimportable: it runs, holds (no controller),
    logs, and reports; its log replays."""
    from tqbot_drake.wire.a1_emulator import MotorEmulator
    from tqbot_drake.wire.config import HardwareConfig
    config = HardwareConfig()
    emulators = [MotorEmulator(c.ids, initial_q=[0.1] * len(c.ids)) for c in config.chains]
    chains = [dict(port=e.port, ids=c.ids, actuators=c.actuators)
              for e, c in zip(emulators, config.chains)]
    scenario_file = tmp_path / "robot.yaml"
    scenario_file.write_text(json.dumps(dict(hardware=dict(chains=chains,
                                                           reply_timeout_s=1.0))))
    log = tmp_path / "bridge.lcmlog"
    code = BLOCK_PYDRAKE + textwrap.dedent(f"""
        from tqbot_drake.cli import main
        rc = main(["bridge", "--driver", "a1", "--duration", "0.5", "--lcm-url", "memq://",
                   "--scenario", {str(scenario_file)!r}, "--log", {str(log)!r}, "--json"])
        print("PYDRAKE", any(m.startswith("pydrake") for m in sys.modules))
        sys.exit(rc)
    """)
    try:
        result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                cwd=ROOT, timeout=60)
    finally:
        for e in emulators:
            e.close()
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    summary = json.loads(lines[0])
    assert lines[-1] == "PYDRAKE False"
    assert "tilt e-stop is unavailable" in result.stderr
    assert summary["mode"] == "hold" and summary["error"] is None
    # Paced by the clock, never ahead of it (how many a slow or busy host manages is a
    # benchmark's business: a clean clone of a slower host got 30 in 0.5 s).
    assert 2 <= summary["statuses"] <= 0.5 * 300 + 2
    from tqbot_drake.hardware.replay import read_log
    data = read_log(log)
    assert len(data["status"]["t"]) == summary["statuses"]
    np.testing.assert_allclose(data["status"]["q"][-1], 0.1, atol=0.01)  # held its pose
    assert np.isnan(data["status"]["feet"]).all()  # the a1 driver reads no foot sensors


@pytest.mark.skipif(NO_NETNS is not None, reason=f"no private network namespace: {NO_NETNS}")
def test_lcm_demo_two_processes_beside_cpu_hogs_on_both_cores(tmp_path, command_text,
                                                              realtime_exclusive):
    """`tqbot lcm-demo --load 2`: bridge and controller as two processes over udpm:// in a
    private namespace, beside a busy loop on each core, walk the trot as one process does
    with no watchdog trip; the watchdog damps the killed controller within its hold window.
    Properties only: how many commands a second this host manages is `tqbot lcm-demo --json`'s
    figure (README), not an assertion."""
    from tqbot_drake.cli import main
    from tqbot_drake.wire.config import HardwareConfig
    out = tmp_path / "demo"
    rc = main(["lcm-demo", "--duration", "2", "--load", "2", "--out", str(out), "--json"])
    assert rc == 0
    report = json.loads((out / "lcm_demo.json").read_text())
    assert report["load"] == 2
    # The controller's clock starts at a status sent after it armed, so the CPG does not run
    # ahead of the robot held on its stand (a CI run before that: held 0.3 s, up to 90
    # periods ahead; the trot went 26 % farther than in one process). On a busy machine its
    # first answer may take a few periods (6 measured beside 6 busy processes; 13 with the
    # hogs, another test shard and a busy loop on 2 cores), far from that bug's 90.
    assert report["start_lag_periods"] <= 30
    # The robot's clock is the bridge's ticks and a late command is held, not fatal: the
    # trot goes where it goes in one process, and nothing trips before the kill.
    assert report["distance_m"] == pytest.approx(report["in_process_distance_m"], rel=0.15)
    timing = {k: report[k] for k in ("watchdog_trips_before_kill", "rejected", "realtime",
                                     "control_realtime", "max_command_gap_ms",
                                     "command_gap_periods", "overruns", "max_tick_late_periods")}
    assert report["watchdog_trips_before_kill"] == 0 and report["rejected"] == 0, timing
    # After the kill: damping one hold window after the last accepted command, at the
    # bridge's first tick after that deadline. The bridge simulates the robot, so on a busy
    # host its own periods start late (a clean-clone suite beside the hogs, SCHED_FIFO
    # granted: 180 periods a second, 337 overruns, damping 19.2 periods after the last
    # command against the 12-period window); that lateness is its report, not a bound the
    # test may assume.
    window = HardwareConfig().hold_window_s * HardwareConfig().control_rate_hz
    late = 1.0 + report["max_tick_late_periods"]
    assert window - 1e-6 <= report["watchdog_after_last_command_periods"] <= window + late
    assert report["watchdog_damping_periods"] > 0
    # The bridge's log replays into plots.
    from tqbot_drake.hardware.replay import replay_log
    summary = replay_log(report["log"], tmp_path / "plots")
    command_text("replay-log", summary, report["log"])
    assert {"run", "damping"} <= set(summary["modes_seen"])
    assert all(Path(p).is_file() for p in summary["plots"])
    # The sim driver's feet: every status carries them.
    assert summary["feet_valid_statuses"] == summary["statuses"]


@pytest.mark.skipif(NO_NETNS is not None, reason=f"no private network namespace: {NO_NETNS}")
def test_lcm_logger_records_and_logplayer_replays_into_replay_log(tmp_path,
                                                                 realtime_exclusive):
    """lcm-logger records a bridge run over udpm://; lcm-logplayer plays it back onto the bus,
    where a second lcm-logger records it; tqbot replay-log reads both alike."""
    import lcm
    # The lcm wheel's own executables (its bin/ wrappers run them as child processes, which
    # a signal to the wrapper would not stop).
    bin_dir = Path(lcm.__file__).resolve().parent.parent / "bin"
    url = "udpm://239.255.76.67:7672?ttl=0"
    first, second = tmp_path / "first.lcmlog", tmp_path / "second.lcmlog"
    script = textwrap.dedent(f"""
        set -e
        {bin_dir}/lcm-logger --lcm-url='{url}' -q {first} & L1=$!
        sleep 0.5
        {sys.executable} -m tqbot_drake.cli bridge --driver sim --duration 1 --lcm-url '{url}' \\
            --log {tmp_path}/bridge.lcmlog > /dev/null
        sleep 0.3; kill -TERM $L1; wait $L1 || true
        {bin_dir}/lcm-logger --lcm-url='{url}' -q {second} & L2=$!
        sleep 0.5
        {bin_dir}/lcm-logplayer --lcm-url='{url}' {first}
        sleep 0.5; kill -TERM $L2; wait $L2 || true
    """)
    subprocess.run([*netns_prefix(), "sh", "-c", script], check=True, timeout=120, cwd=ROOT,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    from tqbot_drake.hardware.replay import read_log, replay_log
    # What the bridge sent is its own log; how many statuses a second a busy host manages is
    # not this test's subject (it once counted ≥ 250 in the 1 s run and saw 232 beside a busy
    # loop and another busy process).
    sent, recorded, replayed = (read_log(p) for p in (tmp_path / "bridge.lcmlog", first,
                                                      second))
    n_sent, n = len(sent["status"]["t"]), len(recorded["status"]["t"])
    assert n_sent > 0
    # The logger recorded what the bridge sent: the same statuses (sequence, utime, q), in
    # order; UDP on loopback may drop a few under load, never reorder or alter them.
    assert n >= 0.95 * n_sent
    assert (np.diff(recorded["status"]["sequence"]) > 0).all()
    index = np.searchsorted(sent["status"]["sequence"], recorded["status"]["sequence"])
    np.testing.assert_array_equal(sent["status"]["sequence"][index],
                                  recorded["status"]["sequence"])
    np.testing.assert_array_equal(sent["status"]["t"][index], recorded["status"]["t"])
    np.testing.assert_array_equal(sent["status"]["q"][index], recorded["status"]["q"])
    # ... and the log plays back into the same records.
    assert len(replayed["status"]["t"]) >= 0.95 * n
    index = np.searchsorted(recorded["status"]["sequence"], replayed["status"]["sequence"])
    np.testing.assert_array_equal(recorded["status"]["sequence"][index],
                                  replayed["status"]["sequence"])
    np.testing.assert_array_equal(recorded["status"]["q"][index], replayed["status"]["q"])
    summary = replay_log(second, tmp_path / "plots")
    assert summary["final_mode"] == "hold"  # no controller ran: the bridge held the pose
