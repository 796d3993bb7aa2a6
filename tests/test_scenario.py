import pytest

from tqbot_drake.scenario import ScenarioError, default_scenario, load_scenario


def test_defaults_are_valid_and_carry_the_thesis_figures():
    s = default_scenario()
    assert s.rates.control_rate_hz == 300.0
    assert s.actuators.effort_limit == 33.5 and s.actuators.gear_ratio == 9.1
    assert s.plant.time_step == s.rates.plant_time_step
    # Overall length 0.94 m = two 52 mm end segments + two gaps + the derived middle.
    assert s.robot.middle_length() == pytest.approx(0.94 - 2 * 0.052 - 2 * 0.15)


def test_yaml_layers_over_defaults():
    s = load_scenario(data="robot: {spine: {configuration: 1}}\nseed: 7")
    assert s.robot.spine.configuration == 1 and s.seed == 7
    assert s.robot.middle_length() == pytest.approx(0.94 - 2 * 0.052 - 2 * 0.10)
    assert s.robot.leg.thigh_length == 0.25


def test_scenario_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("rates:\n  plant_time_step: 0.002\n")
    s = load_scenario(path)
    assert s.rates.plant_time_step == 0.002 and s.plant.time_step == 0.002


@pytest.mark.parametrize("text, field", [
    ("robot: {legg: {}}", "robot.legg"),
    ("robot: {leg: {thigh_mass: heavy}}", "robot.leg.thigh_mass"),
    ("robot: {front: {mass: -6}}", "robot.front.mass"),
    ("robot: {leg: {calf_length: 0}}", "robot.leg.calf_length"),
    ("robot: {spine: {configuration: 3}}", "robot.spine.configuration"),
    ("actuators: {driver: magic}", "actuators.driver"),
    ("imu: {gyro_noise_density: .nan}", "imu.gyro_noise_density"),
    ("seed: 1.5", "seed"),
    ("plant: {time_step: 0.002}", "plant.time_step"),
    ("plant: {discrete_contact_approximation: tamsi}", "tamsi"),
    ("robot: {body_length: 0.3}", "robot.body_length"),
])
def test_bad_values_are_refused_naming_the_field(text, field):
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        load_scenario(data=text)


def test_malformed_yaml_is_refused():
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(data="robot: {leg: [")


def test_named_presets():
    from tqbot_drake.scenario import load_scenario, preset_names
    assert "fast" in preset_names()
    fast = load_scenario("fast")
    assert fast.rates.plant_time_step == fast.plant.time_step == 0.002
    assert load_scenario().rates.plant_time_step == 0.001


def test_a_block_window_smaller_than_the_robot_is_refused():
    with pytest.raises(ScenarioError, match=r"physics.mujoco.block_window = 6 .*body_length"):
        load_scenario(data="physics: {mujoco: {block_window: 6}}")
    assert load_scenario(data="physics: {mujoco: {block_window: 0}}").physics.mujoco \
        .block_window == 0
