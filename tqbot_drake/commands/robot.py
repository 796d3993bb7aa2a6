"""`tqbot bridge`, `control`, `replay-log`, `lcm-demo`: the robot over LCM.

`tqbot bridge` runs on the robot's computer, which has no pydrake: this module imports nothing
of Drake at its top, and the bridge's own modules none at all.
"""

import time

from tqbot_drake.commands.common import (
    Outcome,
    aligned,
    nonnegative_int,
    positive_float,
    scenario,
    scenario_path,
)
from tqbot_drake.hardware.bridge import run_bridge
from tqbot_drake.hardware.demo import run_demo
from tqbot_drake.hardware.replay import replay_log

BRIDGE_SHOWN = ("wall_s", "statuses", "commands_applied", "commands_clamped", "rejected_total",
                "watchdog_trips", "overruns", "mode", "latency_ms_p50", "latency_ms_p99",
                "log", "error")


def cmd_bridge(args):

    log = args.log or f"out/bridge/bridge_{time.strftime('%Y%m%d_%H%M%S')}.lcmlog"
    summary = run_bridge(args.driver, scenario_path(args), args.lcm_url, args.duration, log,
                         args.summary, realtime_priority=args.rt_priority)
    summary["log"] = log
    return Outcome(summary, 1) if summary["error"] else summary


def cmd_control(args):
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.hardware.control import run_control
    s = scenario(args)
    if args.lcm_url:
        s.hardware.lcm_url = args.lcm_url
    summary = run_control(s, args.gait, args.policy, args.speed_command, args.duration,
                          first_status_timeout=args.wait, rearm=args.rearm,
                          allow_outside=args.allow_untrained_command,
                          realtime_priority=args.rt_priority)
    return Outcome(summary, 1) if summary["bridge_stopped"] else summary


def _control_text(result, args) -> str:
    """The summary's lines; a bridge that stopped taking commands is said last, on one line."""
    stopped = result.get("bridge_stopped")
    shown = {k: v for k, v in result.items() if k != "bridge_stopped"}
    text = aligned(shown, 18, ".6g")
    return text + (f"\ntqbot control: {stopped}" if stopped else "")


def cmd_replay_log(args) -> dict:
    return replay_log(args.file, args.out, scenario_path(args), args.html)


def cmd_lcm_demo(args) -> dict:
    return run_demo(args.duration, args.out, scenario_path(args), load=args.load)


def _realtime_option(p) -> None:
    p.add_argument("--rt-priority", type=nonnegative_int, default=None,
                   help="SCHED_FIFO priority (1-99; 0: none; default the scenario's "
                   "hardware.realtime_priority; the controller runs one below it)")


def register(add) -> None:
    """Adds this module's commands (``add(name, function, help, text=...)`` → subparser)."""
    p = add("bridge", cmd_bridge, "the on-robot process: LCM ⇄ the motors, with the safety "
            "supervisor (runs without pydrake but for --driver sim)",
            text=lambda r, a: aligned({k: r[k] for k in BRIDGE_SHOWN if k in r}, 18))
    p.add_argument("--driver", choices=("sim", "a1"), required=True,
                   help="sim: the simulated robot in real time; a1: the A1 motors' serial buses")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="[s] stop after this long (default: until SIGINT/SIGTERM)")
    p.add_argument("--lcm-url", help="LCM bus (default: the scenario's hardware.lcm_url)")
    p.add_argument("--log", help="LCM event log of the run (default out/bridge/bridge_<time>"
                   ".lcmlog)")
    p.add_argument("--summary", help="write the run's summary JSON here")
    _realtime_option(p)
    p.add_argument("--json", action="store_true")
    p = add("control", cmd_control, "the walking controller against the robot over LCM, "
            "one command per status", text=_control_text)
    p.add_argument("--gait", default="trot")
    p.add_argument("--policy", help="a trained policy in the loop (its gait)")
    p.add_argument("--command", type=float, default=None, dest="speed_command",
                   help="[m/s] a spine policy's speed command")
    p.add_argument("--allow-untrained-command", action="store_true",
                   help="run a --command outside the policy's trained range")
    p.add_argument("--duration", type=positive_float, default=None,
                   help="[s] of robot time (default: until the bridge stops answering)")
    p.add_argument("--lcm-url", help="LCM bus (default: the scenario's hardware.lcm_url)")
    p.add_argument("--wait", type=positive_float, default=10.0,
                   help="[s] to wait for the first status")
    p.add_argument("--rearm", action="store_true",
                   help="re-arm a bridge found in damping, passive or e-stop")
    _realtime_option(p)
    p.add_argument("--json", action="store_true")
    p = add("replay-log", cmd_replay_log, "plot a bridge's LCM event log (commands vs measured, "
            "IMU, modes) and optionally replay it in Meshcat", text=lambda r, a: aligned(r, 20))
    p.add_argument("file", help="an LCM event log (the bridge's, or lcm-logger's)")
    p.add_argument("--out", default="out/replay_log", help="directory for the plots")
    p.add_argument("--html", help="save a Meshcat replay of the measured joints here")
    p.add_argument("--json", action="store_true")
    p = add("lcm-demo", cmd_lcm_demo, "tqbot bridge --driver sim and tqbot control as two "
            "processes in a private network namespace, walking the trot",
            text=lambda r, a: aligned(r, 24))
    p.add_argument("--duration", type=positive_float, default=5.0, help="[s] of walking")
    p.add_argument("--load", type=nonnegative_int, default=0,
                   help="CPU hogs (busy loops) running beside the demo: a busy machine")
    p.add_argument("--out", default="out/lcm_demo")
    p.add_argument("--json", action="store_true")


__all__ = ["register"]
