import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from tqbot_drake import metrics
from tqbot_drake.actuators import default_gains
from tqbot_drake.cli import main
from tqbot_drake.controller import leg_command_map, make_controller, roll_pitch_yaw
from tqbot_drake.leg_kinematics import ControllerJointMap
from tqbot_drake.scenario import load_scenario
from tqbot_drake.walking import gait_schedule, run_walk

WALK_S = 5.0


def test_stability_value_hand_case():
    roll = np.array([0.0, 0.1, -0.1, 0.0])
    pitch = np.array([0.0, 0.0, 0.05, 0.05])
    # |Δα| = 0.1, 0.2, 0.1; |Δβ| = 0, 0.05, 0 → mean 0.45/3 = 0.15; max|α| 0.1, max|β| 0.05.
    assert metrics.stability_value(roll, pitch) == pytest.approx(0.15 + 0.1 + 0.05)
    with pytest.raises(ValueError):
        metrics.stability_value([0.0], [0.0])


def test_distance_displacement_speed_radius_and_falls_hand_cases():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    assert metrics.travel_distance(square) == pytest.approx(4.0)
    np.testing.assert_allclose(metrics.net_displacement(square), [0, 0], atol=1e-15)
    line = np.array([[0, 0], [1, 1]], dtype=float)
    np.testing.assert_allclose(metrics.net_displacement(line, heading=math.pi / 4),
                               [math.sqrt(2), 0], atol=1e-12)
    assert metrics.mean_forward_speed([[0, 0], [2, 0]], 4.0) == pytest.approx(0.5)
    angles = np.linspace(0, 1.5 * math.pi, 50)
    circle = np.column_stack([3 + 2.5 * np.cos(angles), -1 + 2.5 * np.sin(angles)])
    assert metrics.turning_radius(circle) == pytest.approx(2.5, rel=1e-9)
    assert metrics.turning_radius(np.column_stack([np.arange(10.0), np.zeros(10)])) == math.inf
    assert metrics.detect_fall([0, 0.1], [0, 0.1]) is None
    assert metrics.detect_fall([0, 0.6], [0, 0.0]) == "tilt"
    assert metrics.detect_fall([0, 0], [0, 0], [False, True]) == "body_contact"
    # One instant's check (the envs' per step) agrees with the series', NaN included.
    for roll, pitch, body in [(0.1, 0.1, False), (0.6, 0.0, False), (0.0, 0.0, True),
                              (0.4, -0.4, False), (math.nan, 0.0, False), (3.2, 0.0, True),
                              (metrics.FALL_TILT, 0.0, False)]:
        assert metrics.detect_fall_now(roll, pitch, body) == metrics.detect_fall(
            [roll], [pitch], [body]), (roll, pitch, body)


def test_roll_pitch_yaw_of_quaternions():
    from pydrake.math import RollPitchYaw
    rpy = np.array([0.2, -0.3, 1.1])
    q = RollPitchYaw(rpy).ToQuaternion().wxyz()
    np.testing.assert_allclose(roll_pitch_yaw(q), rpy, atol=1e-12)


def test_leg_command_map_zero_setpoints_is_the_standing_pose(scenario):
    A, b = leg_command_map(scenario)
    standing = ControllerJointMap.from_scenario(scenario).standing_q.reshape(12)
    np.testing.assert_allclose(b[:12], standing)
    kp, kd = default_gains(scenario)
    np.testing.assert_allclose(b[24:36], kp[:12])
    theta = np.zeros(15)
    theta[3 + 4 * 1 + 0] = 0.1  # LF hip (+: foot forward) → model hip −0.1 (CONTROLLER_SIGN)
    q = (A @ theta + b)[:12]
    assert q[1] - standing[1] == pytest.approx(-0.1)


@pytest.mark.parametrize("model", ["cables", "joints"])
def test_controller_ports(scenario, model):
    s = load_scenario(data=f"robot: {{spine: {{model: {model}}}}}")
    controller = make_controller(s, gait_schedule("trot"))
    assert controller.GetInputPort("feedback").size() == 45
    assert controller.GetOutputPort("tqbot.command").size() == 80
    assert controller.HasOutputPort("spine.joint_command") == (model == "joints")


def _walk(gait, **kwargs):
    return run_walk(load_scenario(), gait, WALK_S, **kwargs)


def _stays_up(result):
    assert not result.fell, result.fall_reason
    assert np.max(metrics.tilt(result.base_roll_pitch_yaw[:, 0],
                               result.base_roll_pitch_yaw[:, 1])) < 0.5


@pytest.mark.parametrize("gait,spine", [("trot", "cables"), ("trot", "joints"),
                                        ("walk", "cables"), ("bound", "cables"),
                                        ("pace", "cables")])
def test_forward_gaits_move_forward(gait, spine):
    result = _walk(gait, spine_model=spine)
    _stays_up(result)
    assert result.net_displacement_m[0] > 0.15
    assert abs(result.net_displacement_m[1]) < 0.5 * result.net_displacement_m[0]


def test_backward_trot_moves_backward():
    result = _walk("backward_trot")
    _stays_up(result)
    assert result.net_displacement_m[0] < -0.15
    assert abs(result.net_displacement_m[1]) < 0.5 * abs(result.net_displacement_m[0])


@pytest.mark.parametrize("gait,side", [("sideways_left", 1.0), ("sideways_right", -1.0)])
def test_sideways_gaits_move_sideways(gait, side):
    result = _walk(gait)
    _stays_up(result)
    forward, left = result.net_displacement_m
    assert side * left > 0.1
    assert abs(left) > abs(forward)


def test_trot_in_place_stays_near_its_start():
    result = _walk("trot_in_place")
    _stays_up(result)
    assert np.linalg.norm(result.base_positions[-1, :2] - result.base_positions[0, :2]) < 0.3


def test_turning_curves_toward_the_commanded_side():
    headings = {}
    for gait in ("turning_left", "turning_right"):
        result = _walk(gait)
        _stays_up(result)
        yaw = np.unwrap(result.base_roll_pitch_yaw[:, 2])
        headings[gait] = yaw[-1] - yaw[0]
    assert headings["turning_left"] > headings["turning_right"] + 0.15


def test_same_seed_gives_an_identical_run():
    a, b = (run_walk(load_scenario(data="seed: 5"), "trot", 1.0) for _ in range(2))
    np.testing.assert_array_equal(a.base_positions, b.base_positions)
    np.testing.assert_array_equal(a.setpoints, b.setpoints)


def test_walk_cli_json_keys(capsys):
    assert main(["walk", "--gait", "trot", "--duration", "0.5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(summary) >= {"gait", "duration_s", "stability_value", "travel_distance_m",
                            "net_displacement_m", "mean_speed_mps", "fell", "realtime_factor"}
    assert len(summary["net_displacement_m"]) == 2


@pytest.mark.parametrize("backend", ["local", "ray"])
def test_sweep_resumes_after_being_killed(tmp_path, backend, request):
    if backend == "ray":
        pytest.importorskip("ray")
        request.getfixturevalue("ray_exclusive")
    args = [sys.executable, "-m", "tqbot_drake.cli", "sweep-roll-yaw", "--amplitudes", "5",
            "--study-amplitudes", "--phases", "2", "--repeats", "0", "--workers", "1",
            "--duration", "0.4", "--out", str(tmp_path), "--json", "--backend", backend]
    # Its own process group, so that the kill takes the worker processes with it (as a
    # killed job's would go).
    process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                               start_new_session=True)
    cells = tmp_path / "cells"
    deadline = time.time() + 240
    while time.time() < deadline and not (cells.exists() and list(cells.glob("*.json"))):
        time.sleep(0.2)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    finished = {p.name: p.stat().st_mtime_ns for p in cells.glob("*.json")}
    assert 1 <= len(finished) < 4
    result = json.loads(subprocess.run(args, capture_output=True, text=True, check=True,
                                       timeout=600).stdout.strip().splitlines()[-1])
    assert result["cells"] == 4
    assert result["reused"] == len(finished)
    assert result["computed"] == 4 - len(finished)
    for name, mtime in finished.items():
        assert (cells / name).stat().st_mtime_ns == mtime  # not recomputed
    rows = (tmp_path / "roll_yaw_sweep.csv").read_text().strip().splitlines()
    assert len(rows) == 5 and rows[0].startswith("key,")


def test_turning_reports_a_radius_per_offset(tmp_path, command_text):
    from tqbot_drake.experiments.turning import run_turning
    result = run_turning(load_scenario(), [-0.3, 0.3], duration=2.0, out=tmp_path)
    assert "radius" in command_text("turning", result)
    assert [r["yaw_offset_rad"] for r in result["runs"]] == [-0.3, 0.3]
    left, right = result["runs"]
    # Negative offsets turn left (counter-clockwise): measured +0.01 vs −0.10 rad in 2 s.
    assert left["heading_change_rad"] > right["heading_change_rad"] + 0.05
    assert all(np.isfinite(r["turning_radius_m"]) for r in result["runs"])
    assert (tmp_path / "turning_tracks.png").exists()


@pytest.mark.parametrize("configuration", [1, 2])
def test_joint_spine_targets_follow_the_cable_spines_rear_posture(configuration):
    from tqbot_drake.controller import SPINE_ROLL_SIGN, spine_joint_map
    from tqbot_drake.spine_statics import rear_posture
    S = spine_joint_map(configuration)
    for axis in range(3):
        setpoints = np.zeros(15)
        setpoints[axis] = 0.2
        front = setpoints[:3] * np.array([SPINE_ROLL_SIGN, 1.0, 1.0])  # (roll, pitch, yaw)
        rear = rear_posture(front, configuration)
        targets = S @ setpoints  # front (pitch, roll, yaw), rear (pitch, roll, yaw), rates
        np.testing.assert_allclose(targets[0:3], front[[1, 0, 2]], atol=1e-12)
        np.testing.assert_allclose(targets[3:6], rear[[1, 0, 2]], atol=1e-12)
        np.testing.assert_array_equal(targets[6:], 0.0)


def _sweep_folder(path, rows):
    (path / "cells").mkdir(parents=True)
    for row in rows:
        (path / "cells" / f"{row['key']}.json").write_text(json.dumps(row))
    return path


def test_sweep_agreement_cell_by_cell(tmp_path, capsys):
    from tqbot_drake.experiments.roll_yaw_sweep import load_cells, sweep_agreement, sweep_cells
    cells = sweep_cells(study_amplitudes=(0.0, 4.0), grid_amplitudes=(), repeats=2)
    rng = np.random.default_rng(0)
    reference = [dict(c, travel_distance_m=float(d), stability_value=0.2, fell=False,
                      wall_s=6.0) for c, d in zip(cells, rng.uniform(2.0, 4.0, len(cells)))]
    same = sweep_agreement(*(load_cells(_sweep_folder(tmp_path / n, reference))
                             for n in ("a", "b")))
    assert same["cells"] == 34 and same["fall_agreement"] == 1.0
    assert same["distance_rel_error_p90"] == 0.0
    assert same["distance_correlation"] == pytest.approx(1.0)
    assert list(same["best_cell_agreement"]) == ["study_4deg"]  # 0°: phases move nothing
    assert same["best_cell_agreement"]["study_4deg"]["same"]
    # Coarser: 10 % farther everywhere, one more fall (the reference's best 4° cell).
    best = same["best_cell_agreement"]["study_4deg"]["reference"]
    coarse = [dict(r, travel_distance_m=1.1 * r["travel_distance_m"], fell=r["key"] == best,
                   wall_s=3.0) for r in reference]
    result = sweep_agreement(load_cells(tmp_path / "a"),
                             load_cells(_sweep_folder(tmp_path / "c", coarse)))
    assert result["falls"] == 1 and result["reference_falls"] == 0
    assert result["fall_agreement"] == pytest.approx(33 / 34)
    assert result["standing_in_both"] == 33
    assert result["distance_rel_error_median"] == pytest.approx(0.1)
    assert result["distance_correlation"] == pytest.approx(1.0)
    assert not result["best_cell_agreement"]["study_4deg"]["same"]
    assert result["mean_wall_s"] == 3.0 and result["reference_mean_wall_s"] == 6.0
    with pytest.raises(ValueError, match="share 0 cell"):
        sweep_agreement(load_cells(tmp_path / "a"), {})
    assert main(["compare-sweeps", str(tmp_path / "a"), str(tmp_path / "c"), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["sweeps"][str(tmp_path / "c")]["falls"] == 1


def test_walk_starts_where_asked():
    """`start_xy` moves the whole walk: 1 mm away the first sample is 1 mm away."""
    a = run_walk(load_scenario(), "trot", 0.3)
    b = run_walk(load_scenario(), "trot", 0.3, start_xy=(0.001, -0.002))
    np.testing.assert_allclose(b.base_positions[0, :2] - a.base_positions[0, :2],
                               [0.001, -0.002], atol=1e-9)
    assert abs(b.travel_distance_m - a.travel_distance_m) < 0.01
    with pytest.raises(ValueError, match="start_xy"):
        run_walk(load_scenario(), "trot", 0.3, start_xy=(float("nan"), 0.0))
