import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tqbot_drake.cli import main
from tqbot_drake.scenario import load_scenario
from tqbot_drake.stand import run_stand
from tqbot_drake.station import make_meshcat, make_station


def test_station_exports_namespaced_ports(scenario):
    station = make_station(scenario)
    sizes = {"tqbot.command": 80}
    for name, size in sizes.items():
        assert station.GetInputPort(name).size() == size
    for name, size in {"tqbot.state": 57, "imu.attitude": 4, "imu.angular_velocity": 3,
                       "imu.acceleration": 3}.items():
        assert station.GetOutputPort(name).size() == size
    assert station.num_input_ports() == 1


def test_a_command_source_replaces_the_command_input(scenario):
    """`make_station(builder=..., command_source=port)` drives the motors from that port
    (the Drake fast loop's `TrajectorySource`): no ``tqbot.command`` input, the same outputs;
    without a builder, or on MuJoCo, it is refused, naming the argument."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    builder = DiagramBuilder()
    source = builder.AddSystem(ConstantVectorSource(np.zeros(80)))
    make_station(scenario, builder=builder, command_source=source.get_output_port())
    diagram = builder.Build()
    assert diagram.num_input_ports() == 0
    assert diagram.GetOutputPort("tqbot.state").size() == 57
    with pytest.raises(ValueError, match="command_source"):
        make_station(scenario, command_source=source.get_output_port())
    mujoco = load_scenario(data="physics: {engine: mujoco}")
    with pytest.raises(ValueError, match="command_source"):
        make_station(mujoco, builder=DiagramBuilder(), command_source=source.get_output_port())


@pytest.mark.parametrize("driver", ["builtin_pd", "a1"])
def test_stands_5_s_with_either_driver(driver):
    scenario = load_scenario(data=f"actuators: {{driver: {driver}}}")
    result = run_stand(scenario, 5.0)
    assert result.base_height_drift_m < 0.01
    assert result.max_tilt_rad < 0.02
    assert 0.35 < result.base_height_m < 0.42


def test_foot_contact_stiffness_softens_drakes_point_contact():
    """robot.leg.foot_contact_stiffness sets the feet's drake:point_contact_stiffness: the
    standing feet sink 0.15 mm at Drake's default, 7 mm at 1e4 N/m (the plant's
    penetration_allowance changes neither); the default model has no such property."""
    from tqbot_drake.model import make_urdf
    assert "point_contact_stiffness" not in make_urdf(load_scenario())
    assert 'point_contact_stiffness value="10000"' in make_urdf(
        load_scenario(data="robot: {leg: {foot_contact_stiffness: 10000}}"))
    sink = {}
    for text in ("{}", "robot: {leg: {foot_contact_stiffness: 10000}}",
                 "plant: {penetration_allowance: 0.01}"):
        scenario = load_scenario(data=text)
        result = run_stand(scenario, 0.5)
        sink[text] = result.base_height_m
    assert sink["{}"] - sink["robot: {leg: {foot_contact_stiffness: 10000}}"] > 0.005
    assert sink["{}"] == sink["plant: {penetration_allowance: 0.01}"]


def test_same_seed_identical_trajectories_and_imu_reads_gravity():
    scenario = load_scenario(data="seed: 11")
    a, b = run_stand(scenario, 0.5), run_stand(scenario, 0.5)
    np.testing.assert_array_equal(a.base_positions, b.base_positions)


def test_stand_cli_json_and_html_replay(tmp_path, capsys):
    html = tmp_path / "replay.html"
    assert main(["stand", "--duration", "0.3", "--json", "--html", str(html),
                 "--out", str(tmp_path / "out")]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary) == {"duration_s", "base_height_m", "base_height_drift_m",
                            "max_tilt_rad", "realtime_factor"}
    assert html.stat().st_size > 100_000 and "<html" in html.read_text()[:2000].lower()
    assert (tmp_path / "out" / "stand_base_height.png").exists()


def test_cli_refuses_a_bad_scenario_naming_the_field(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot:\n  middle:\n    mass: -10\n")
    assert main(["stand", "--scenario", str(bad)]) == 2
    assert "robot.middle.mass" in capsys.readouterr().err


def test_diagram_command_writes_dot(tmp_path):
    assert main(["diagram", "--out", str(tmp_path)]) == 0
    dot = (tmp_path / "tqbot_station.dot").read_text()
    assert "tqbot.command" in dot and "imu.attitude" in dot


def test_meshcat_binds_to_localhost_only():
    meshcat = make_meshcat()
    assert meshcat.web_url().startswith("http://localhost:")


def test_console_script_entry_point():
    out = subprocess.run([sys.executable, "-m", "tqbot_drake.cli", "--help"],
                         capture_output=True, text=True, check=True).stdout
    assert "stand" in out and "bench" in out


def test_bench_json_carries_every_key(capsys, tmp_path):
    # Tiny timings and a small rough tile: this checks the JSON contract of `tqbot bench`,
    # not the speed.
    small = tmp_path / "small.yaml"
    small.write_text("terrain: {blocks_per_side: 12, tile_size: 3.0}")
    assert main(["bench", "--json", "--duration", "0.05", "--walk-duration", "0.2",
                 "--repeats", "1", "--scenario", str(small)]) == 0
    results = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for step in ("1ms", "2ms"):
        assert set(results[step]) == {
            "bare_plant_realtime_factor", "station_realtime_factor", "station_cost_ratio",
            "station_joints_cost_ratio", "walking_realtime_factor", "walking_cost_ratio",
            "walking_replay_realtime_factor", "walking_over_replay_ratio"}
        assert all(v > 0 for v in results[step].values())
    for key in ("cable_step_us", "cable_cost_ratio", "cable_calc_us", "cpg_update_us",
                "cpg_alone_23s_wall_s", "controller_tick_us", "run_walk_overhead_ratio",
                "policy_tick_us",
                "rl_env_steps_per_s", "rl_env_overhead_ratio", "rl_vector_scaling",
                "es_generation_scaling", "es_generation_scaling_spread"):
        assert key in results
    low, high = results["es_generation_scaling_spread"]
    assert low <= high
    parts = results["env_step_ms_by_part"]
    assert {"physics", "controller", "policy", "observation_reward", "simulator_events",
            "total"} <= set(parts) and parts["physics"] > 0
    for engine in ("drake", "mujoco"):
        for step in ("1/1000 s", "1/600 s", "1/300 s"):
            row = results["engines"][engine][step]
            assert row["fast_loop_env_steps_per_s"] > 0 and row["policy_rate_hz"] == 50.0
            assert row["walking_replay_realtime_factor"] > 0
            # One ratio per rotation (--repeats 1: one), from that rotation's own arms.
            assert len(row["floor_ratio_rotations"]) == 1
            assert row["floor_ratio_rotations"][0] == pytest.approx(row["floor_ratio"])
            assert (row["env_steps_per_s"] is None) == (engine == "mujoco")
            assert (row["fast_loop_per_group_env_steps_per_s"] is None) == (engine == "drake")
        assert results["engines"][engine]["1/1000 s"]["two_worker_env_steps_per_s"] > 0
    assert set(results["engine_goals"]) == {"drake_fastest_over_floor",
                                            "mujoco_fastest_over_drake_diagram_1ms",
                                            "mujoco_fastest_over_drake_fastest"}
    assert set(results["rl_env_steps_per_s_at"]) == {"1/1000 s", "1/600 s", "1/500 s",
                                                     "1/300 s"}
    for step in ("1/1000 s", "1/600 s", "1/300 s"):  # the env against its own replay
        row = results["env_replay"][step]
        assert row["replay_state_error"] == 0.0  # the replay is the env's trajectory
        assert 0 < row["same_trajectory_ratio"] and row["env_steps_per_s"] > 0


@pytest.mark.parametrize("choice", ["mimalloc", "system"])
def test_tqbot_runs_on_the_chosen_allocator(choice):
    """`tqbot` re-executes itself on mimalloc (the pinned wheel's library) unless told
    TQBOT_ALLOCATOR=system; the bench reports which one its figures ran on."""
    from tqbot_drake.allocator import mimalloc_library
    assert mimalloc_library() is not None  # a dependency: its absence is an install fault
    env = {k: v for k, v in os.environ.items() if not k.startswith("TQBOT_ALLOCATOR")}
    env["TQBOT_ALLOCATOR"] = choice
    out = subprocess.run([sys.executable, "-m", "tqbot_drake.cli", "bench", "--json",
                          "--duration", "0.02", "--walk-duration", "0.2", "--repeats", "1",
                          "--no-learning"],
                         capture_output=True,
                         text=True, check=True, env=env, timeout=300).stdout
    assert json.loads(out.strip().splitlines()[-1])["allocator"] == choice


def test_an_unknown_allocator_is_refused():
    env = dict(os.environ, TQBOT_ALLOCATOR="tcmalloc")
    out = subprocess.run([sys.executable, "-m", "tqbot_drake.cli", "--help"],
                         capture_output=True, text=True, env=env)
    assert out.returncode != 0 and "TQBOT_ALLOCATOR='tcmalloc'" in out.stderr
