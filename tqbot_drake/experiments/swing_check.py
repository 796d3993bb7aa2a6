"""How high each swing foot lifts on flat ground (`tqbot swing-check`): per leg, for stored
priors and leg PD gains.

On the blocks the trot steps in place because a swing foot catches on the next block's face
(`tqbot stall-analysis`). This study asks the question under it on flat ground, where the
answer is not mixed with the tile: does each foot leave the ground in its swing, and if not,
why. Each cell walks the gait on flat ground through the fast loop (either engine: the walk
is the walking Diagram's to the last digit on Drake) with a constant feedback — none, or a
stored prior (`tqbot_drake.rl.tasks.load_prior`, the 45 or 75 values a feedback-all/-full
task holds) — and leg gains ``(kp, kd)`` (``actuators.leg_kp/leg_kd``: the PD gains the
controller sends in every motor command, an assumption of ours at 150 / 4.5 N·m(·s)/rad).
After ``settle`` seconds it samples, at 100 Hz:

* **clearance** — each foot sphere's lowest point above the ground (z = 0), in the samples
  where the CPG has that leg in swing (stance weight below ½): its 50th and 90th
  percentiles per leg;
* **hip drop** — how far the leg's hip (its shoulder joint) sinks during its own swing:
  its mean height in stance minus the 10th percentile of its height in swing, the body's
  sag onto the swinging leg;
* **commanded lift** — the foot's height above the ground had each leg joint been at its
  commanded angle (the body and spine where they are): 90th percentile in swing, so a foot
  that stays down because of its trajectory and one that stays down because the body sinks
  onto it are told apart; and its median in stance (below zero: the stance leg gives under
  load, the PD's error);

and the walk's net forward and lateral displacement [m] and whether it fell. Kinematics are
evaluated on a Drake plant of the same model (the walker's state in Drake's layout), so the
two engines are measured by the same code. Cells are resumable (``cells/*.json``).
"""

import copy
import json
from pathlib import Path

import numpy as np

from tqbot_drake import metrics
from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import run_study
from tqbot_drake.errors import UserError

LEGS = ("LF", "LR", "RF", "RR")  # `tqbot_drake.leg_kinematics.LEG_NAMES` (that one loads pydrake)
SAMPLE_RATE_HZ = 100.0
DEFAULT_GAINS = ((150.0, 4.5), (250.0, 7.5), (350.0, 10.5))


def _cell_key(cell) -> str:
    shaped = "".join(f"_ft{joint}{value:g}" if not isinstance(value, dict) else
                     "".join(f"_ft{joint}{leg}{k:g}" for leg, k in sorted(value.items()))
                     for joint, value in sorted((cell.get("flat_top") or {}).items()))
    return (f"{cell['engine']}_{cell['arm']}_kp{cell['kp']:g}_kd{cell['kd']:g}_"
            f"{Path(cell['gait']).stem}{shaped}_{cell['duration']:g}s")


def swing_cells(arms, gains=DEFAULT_GAINS, gait: str = "trot", duration: float = 20.0,
                settle: float = 3.0, engines=("drake",), scenario_yaml: str | None = None,
                flat_top: dict | None = None):
    """The cells: every (engine, arm, gains). ``arms`` maps a name to a stored prior's name
    (or None: no feedback); ``flat_top`` ({joint: k}, `Gait.with_flat_top`) shapes the gait's
    waveforms in every cell."""
    if not 0.0 <= settle < duration:
        raise UserError(f"swing-check: settle {settle} s must lie in [0, duration {duration} s)")
    cells = []
    for engine in engines:
        for arm, prior in arms.items():
            for kp, kd in gains:
                if not (np.isfinite(kp) and np.isfinite(kd) and kp > 0 and kd >= 0):
                    raise UserError(f"swing-check: gains kp {kp}, kd {kd}: kp > 0 and kd ≥ 0")
                cell = dict(engine=engine, arm=arm, prior=prior, kp=float(kp), kd=float(kd),
                            gait=gait, duration=float(duration), settle=float(settle),
                            scenario=scenario_yaml, flat_top=flat_top or {})
                cell["key"] = _cell_key(cell)
                cells.append(cell)
    return cells


def _feedback(prior) -> np.ndarray:
    # Deferred: pydrake (the tasks' module loads the CPG's; not on the robot's computer).
    from tqbot_drake.cpg import FEEDBACK_SIZE, SWING_FEEDBACK_SIZE
    from tqbot_drake.rl.tasks import full_feedback, load_prior
    if prior is None:
        return np.zeros(FEEDBACK_SIZE + SWING_FEEDBACK_SIZE)
    return full_feedback(load_prior(prior)["feedback_rad"])


class _Kinematics:
    """Feet, hips and commanded feet from a Drake-layout state, on one Drake plant: ``plant``
    (a Drake walker's own, with a context of its own here), or a station's built for it."""

    def __init__(self, scenario, plant=None):
        # Deferred: pydrake (not on the robot's computer).
        from tqbot_drake.model import LEG_JOINTS
        from tqbot_drake.station import get_plant, make_station
        if plant is None:
            s = copy.deepcopy(scenario)
            s.physics.engine = "drake"
            plant = get_plant(make_station(s))
        self.plant = plant
        self.context = self.plant.CreateDefaultContext()
        self.instance = self.plant.GetModelInstanceByName("tqbot")
        body = self.plant.GetBodyByName
        self.feet = [body(f"{leg}_foot").body_frame() for leg in LEGS]
        self.hips = [body(f"{leg}_hip_link").body_frame() for leg in LEGS]
        self.joints = [self.plant.GetJointByName(name) for name in LEG_JOINTS]
        self.radius = scenario.robot.leg.foot_radius

    def _heights(self, frames) -> np.ndarray:
        world = self.plant.world_frame()
        return np.array([self.plant.CalcPointsPositions(self.context, f, np.zeros(3),
                                                        world)[2, 0] for f in frames])

    def sample(self, state, commanded_legs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(foot clearance, hip height, commanded-foot clearance) per leg [m]."""
        nq = self.plant.num_positions(self.instance)
        self.plant.SetPositions(self.context, self.instance, state[:nq])
        feet = self._heights(self.feet) - self.radius
        hips = self._heights(self.hips)
        for joint, angle in zip(self.joints, commanded_legs):
            joint.set_angle(self.context, float(angle))
        commanded = self._heights(self.feet) - self.radius
        return feet, hips, commanded


def run_cell(cell) -> dict:
    """One cell's walk and measurements (module docstring); returns its row."""
    # Deferred: pydrake (not on the robot's computer).
    from tqbot_drake.controller import gait_schedule
    from tqbot_drake.fast_loop import DrakeFastWalker, make_fast_walker, reset_standing
    from tqbot_drake.scenario import load_scenario
    scenario = load_scenario(data=cell["scenario"]) if cell["scenario"] else load_scenario()
    scenario.physics.engine = cell["engine"]
    scenario.actuators.leg_kp, scenario.actuators.leg_kd = cell["kp"], cell["kd"]
    if scenario.terrain.kind != "flat":
        raise UserError("swing-check measures on flat ground (terrain.kind: flat)")
    schedule = gait_schedule(cell["gait"])
    if cell.get("flat_top"):
        schedule = [(0.0, schedule[0][1].with_flat_top(cell["flat_top"]))]
    walker = make_fast_walker(scenario, schedule)
    walker.feedback = _feedback(cell["prior"])
    kin = _Kinematics(scenario, walker.plant if isinstance(walker, DrakeFastWalker) else None)
    reset_standing(walker, scenario)
    q0 = walker.base_q
    start = walker.state().copy()
    period = 1.0 / SAMPLE_RATE_HZ
    samples, t, k, fell = [], 0.0, 0, False
    attitude, trunk = [], []
    while t < cell["duration"] - 1e-9:
        k += 1
        t = min(cell["duration"], k * period)
        walker.advance(t)
        x = walker.state()
        attitude.append(x[q0:q0 + 4].copy())
        trunk.append(walker.trunk_contact())
        if k % int(SAMPLE_RATE_HZ) == 0:  # the walking job's fall rule, checked each second
            rpy = metrics.roll_pitch_yaw(np.array(attitude))
            if metrics.detect_fall(rpy[:, 0], rpy[:, 1], trunk) is not None:
                fell = True
                break
        if t > cell["settle"]:
            feet, hips, commanded = kin.sample(x, walker.held[:12])
            swing = walker.controller.stance_weight(t) < 0.5
            samples.append((feet, hips, commanded, swing.copy()))
    end = walker.state()
    xyz0, xyz1 = start[q0 + 4:q0 + 7], end[q0 + 4:q0 + 7]
    yaw0 = float(metrics.roll_pitch_yaw(start[None, q0:q0 + 4])[0, 2])
    net = metrics.net_displacement(np.array([xyz0, xyz1]), yaw0)
    row = dict(cell, net_forward_m=float(net[0]), net_lateral_m=float(net[1]), fell=fell,
               simulated_s=float(t))
    if samples:
        feet = np.array([s[0] for s in samples])
        hips = np.array([s[1] for s in samples])
        commanded = np.array([s[2] for s in samples])
        swing = np.array([s[3] for s in samples])
        for leg, name in enumerate(LEGS):
            sw = swing[:, leg]
            if sw.any() and (~sw).any():
                row[f"{name}_clearance_p50_cm"] = float(np.percentile(feet[sw, leg], 50) * 100)
                row[f"{name}_clearance_p90_cm"] = float(np.percentile(feet[sw, leg], 90) * 100)
                row[f"{name}_commanded_p90_cm"] = float(
                    np.percentile(commanded[sw, leg], 90) * 100)
                row[f"{name}_stance_commanded_p50_cm"] = float(
                    np.percentile(commanded[~sw, leg], 50) * 100)
                row[f"{name}_hip_drop_cm"] = float(
                    (hips[~sw, leg].mean() - np.percentile(hips[sw, leg], 10)) * 100)
    return row


def run_swing_check(out="out/swing_check", arms=None, gains=DEFAULT_GAINS, gait="trot",
                    duration: float = 20.0, settle: float = 3.0, engines=("drake",),
                    workers: int = 2, scenario_yaml: str | None = None,
                    progress: bool = True, flat_top: dict | None = None) -> dict:
    """Runs every cell not already finished under ``out``; writes ``swing_check.json``;
    returns the report: the study's settings and ``rows`` (one per cell, `run_cell`'s)."""
    arms = {"no_feedback": None} if arms is None else arms
    cells = swing_cells(arms, gains, gait, duration, settle, engines, scenario_yaml, flat_top)
    rows, computed, reused = run_study(out, cells, run_cell, workers=workers,
                                       progress=progress, desc="swing check")
    report = dict(gait=gait, flat_top=flat_top or {}, duration_s=duration, settle_s=settle,
                  engines=list(engines),
                  arms=arms, gains=[list(g) for g in gains], computed=computed,
                  reused=reused, rows=rows)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out / "swing_check.json", json.dumps(report, indent=2) + "\n")
    report["json"] = str(out / "swing_check.json")
    return report


__all__ = ["run_swing_check", "swing_cells", "run_cell", "DEFAULT_GAINS", "LEGS"]
