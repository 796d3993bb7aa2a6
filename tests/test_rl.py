"""The learning stack: terrain, envs, rewards, the policy LeafSystem, training and resume."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

gym = pytest.importorskip("gymnasium")
torch = pytest.importorskip("torch")

from conftest import SMALL_TILE  # noqa: E402

from tqbot_drake.rl import env_id  # noqa: E402
from tqbot_drake.rl import rewards as R  # noqa: E402
from tqbot_drake.rl.env import TqbotEnv  # noqa: E402
from tqbot_drake.rl.tasks import (  # noqa: E402
    TASK_NAMES,
    ConfigError,
    load_config,
    make_task,
)
from tqbot_drake.scenario import load_scenario  # noqa: E402
from tqbot_drake.terrain import block_heights  # noqa: E402

FAST = ("env: {episode_s: 1.0, start_range: 0.5, terrain_redraw_episodes: 2}\n"
        "ppo: {num_steps_per_env: 4}")


@pytest.fixture(scope="module")
def config():
    return load_config(data=FAST)


@pytest.fixture(scope="module")
def offset_env(small_scenario, config):
    return TqbotEnv("feedback-offset", small_scenario, config, terrain_seed=7)


def test_terrain_heights_in_range_seeded_and_distinct(small_scenario):
    terrain = small_scenario.terrain
    a, b = block_heights(terrain, 1), block_heights(terrain, 1)
    c = block_heights(terrain, (1, 2))
    assert a.shape == (12, 12)
    assert np.all(np.abs(a) <= terrain.height_range) and np.ptp(a) > terrain.height_range
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_redrawn_blocks_are_where_the_contact_sees_them():
    """`RoughTerrain.set_heights` must move what the plant's contact uses, not only what the
    inspector reports: after a redraw, the scene graph's signed distance from points above
    three blocks is their new top's, and the world pose equals the inspector's (Drake 1.51.1
    moves neither an anchored geometry's contact nor its world pose when ChangeShape is given
    a new pose: the blocks keep their pose, their height sets their top)."""
    from tqbot_drake.station import find_rough_terrain, make_station
    scenario = load_scenario(data="terrain: {kind: rough, tile_size: 3.0, blocks_per_side: 12}")
    station = make_station(scenario)
    context = station.CreateDefaultContext()
    rough = find_rough_terrain(station, scenario)
    scene_graph = station.GetSubsystemByName("scene_graph")
    query_port = station.GetOutputPort("plant.geometry_query")
    new = -block_heights(scenario.terrain, 0)  # every block moves (mirrored heights)
    rough.set_heights(scene_graph, context, new)
    query = query_port.Eval(context)
    inspector = query.inspector()
    for i, j in ((0, 0), (5, 7), (11, 3)):
        g = rough.geometry_ids[i * 12 + j]
        np.testing.assert_allclose(query.GetPoseInWorld(g).translation(),
                                   inspector.GetPoseInFrame(g).translation(), atol=1e-12)
        c = -1.5 + 0.125 + 0.25 * np.array([i, j])
        above = [d for d in query.ComputeSignedDistanceToPoint([c[0], c[1], 0.2])
                 if d.id_G == g]
        assert above and above[0].distance == pytest.approx(0.2 - new[i, j], abs=1e-9)
        assert rough.height_at(np.array([c]))[0] == new[i, j]


def test_the_start_lift_sees_blocks_wider_than_its_window():
    """A tile of 4 × 4 blocks of 3 m has no block centre within 0.75 m of the tile's centre:
    the start lift reads the blocks there (it read the flat ground 5 cm below, and the robot
    started 4.5 cm inside them); the default tile's lift is unchanged."""
    from tqbot_drake.terrain import START_CLEARANCE, max_height_near, start_lift
    big = load_scenario(data="terrain: {kind: rough, blocks_per_side: 4}")
    flat_tile = np.zeros((4, 4))
    assert start_lift(big, (0.0, 0.0), flat_tile) == pytest.approx(START_CLEARANCE)
    assert max_height_near(big.terrain, flat_tile + 0.02, (0.1, -0.2), 0.75) == 0.02
    assert max_height_near(big.terrain, flat_tile, (20.0, 0.0), 0.75) == -0.05  # off the tile
    default = load_scenario(data="terrain: {kind: rough}")
    heights = block_heights(default.terrain, 0)
    c = np.arange(48) * 0.25 - 6 + 0.125
    near = np.abs(c) <= 0.75
    assert max_height_near(default.terrain, heights, (0.0, 0.0), 0.75) == heights[
        np.ix_(near, near)].max()


def test_compiled_height_and_observation_kernels_match_their_formulas():
    """`RoughTerrain.height_at` and `actor_observation` are compiled calls: held to the
    numpy formulas they replace, on random points (on and off the tile, on block edges) and
    random measurements."""
    from tqbot_drake.metrics import roll_pitch_yaw
    from tqbot_drake.rl.policy import HIP_OSCILLATORS, actor_observation
    from tqbot_drake.terrain import RoughTerrain
    rng = np.random.default_rng(4)
    terrain = load_scenario(data="terrain: {kind: rough, tile_size: 3.0, "
                            "blocks_per_side: 12}").terrain
    rough = RoughTerrain.__new__(RoughTerrain)
    rough.terrain, rough.heights = terrain, block_heights(terrain, 3)
    xy = np.concatenate([rng.uniform(-2.0, 2.0, (500, 2)),
                         np.array([[-1.5, 0.0], [1.5, 0.0], [0.25, -0.25], [1.4999, -1.5]])])
    n = terrain.blocks_per_side
    index = np.floor(xy * n / terrain.tile_size + n / 2).astype(int)
    inside = np.all((index >= 0) & (index < n), axis=-1)
    index = np.clip(index, 0, n - 1)
    expected = np.where(inside, rough.heights[index[:, 0], index[:, 1]], -terrain.height_range)
    np.testing.assert_array_equal(rough.height_at(xy), expected)
    assert rough.height_at(xy[:6].reshape(2, 3, 2)).shape == (2, 3)
    assert np.isnan(rough.height_at(np.array([[np.nan, 0.0]]))[0])
    measured, attitude = rng.normal(size=48), rng.normal(size=4)
    omega, phases, q_ref = rng.normal(size=3), rng.uniform(0, 6.3, 16), rng.normal(size=16)
    action, command, extras = rng.normal(size=15), np.array([0.2]), [np.ones(4), np.zeros(4)]
    hips = phases[HIP_OSCILLATORS]
    reference = np.concatenate([measured[:16] - q_ref, measured[16:32],
                                roll_pitch_yaw(attitude)[:2], omega, np.cos(hips),
                                np.sin(hips), action, command, *extras])
    np.testing.assert_allclose(actor_observation(measured, attitude, omega, phases, action,
                                                 command, q_ref, extras), reference,
                               atol=1e-13)
    assert actor_observation(measured, attitude, omega, phases, action, np.zeros(0),
                             q_ref).size == 16 + 16 + 2 + 3 + 8 + 15


def test_tasks_and_config_errors():
    assert len(TASK_NAMES) == 9
    assert make_task("feedback-all").num_actions == 45
    assert make_task("feedback-swing").num_actions == 24
    assert make_task("feedback-full").num_actions == 69
    assert make_task("feedback-amplitude").num_actions == 15
    spine = make_task("spine-pace")
    assert spine.num_actions == 9 and spine.num_commands == 1
    M = spine.feedback_map(load_config())
    assert M.shape == (75, 9) and set(np.nonzero(M)[0]) == {0, 1, 2, 15, 16, 17, 30, 31, 32}
    with pytest.raises(ConfigError, match="unknown task"):
        make_task("feedback-nothing")
    with pytest.raises(ConfigError, match="env.rewards.feedback.bogus is not a reward term"):
        load_config(data="env: {rewards: {feedback: {bogus: 1.0}}}")
    # A reward set in a file layers over the default's term by term: raising the fall cost
    # keeps the forward reward (it replaced the whole set once: fine-tunes trained on the fall
    # cost alone); a weight of 0 drops a term.
    default = load_config()["env"]["rewards"]["feedback"]
    raised = load_config(data="env: {rewards: {feedback: {termination: -150.0, "
                              "yaw_rate: 0.0}}}")["env"]["rewards"]["feedback"]
    assert raised == dict(default, termination=-150.0, yaw_rate=0.0)
    assert raised["forward_velocity"] == default["forward_velocity"] == 1.0
    with pytest.raises(ConfigError, match="env.rewards.feedback must map reward terms"):
        load_config(data="env: {rewards: {feedback: 1.0}}")
    with pytest.raises(ConfigError, match="env.polcy_rate_hz is not a learning"):
        load_config(data="env: {polcy_rate_hz: 50}")
    std = "ppo: {actor: {distribution_cfg: {std_range: %s}}}"
    assert load_config(data=std % "[0.05, 0.3]")["ppo"]["actor"]["distribution_cfg"][
        "std_range"] == [0.05, 0.3]
    for bad in ("[0.3, 0.1]", "[0, 0.3]", "[0.1]", "0.3"):
        with pytest.raises(ConfigError, match="distribution_cfg.std_range"):
            load_config(data=std % bad)


def test_flat_top_config_shapes_the_tasks_gait_and_is_checked():
    from tqbot_drake.cpg import KNEES
    from tqbot_drake.rl.tasks import upgrade_config
    plain = make_task("feedback-offset", load_config())
    assert plain.flat_top == () and np.all(plain.gait_schedule()[0][1].flat_top == 0)
    config = load_config(data="env: {flat_top: {knee: 3.0, hip: {LF: 1.5}}}")
    gait = make_task("feedback-full", config).gait_schedule()[0][1]
    assert gait.flat_top[KNEES].tolist() == [3.0] * 4 and gait.flat_top[8] == 1.5
    assert np.count_nonzero(gait.flat_top) == 5
    spine = make_task("spine-walk", config).gait_schedule()[0][1]  # spine still, knees shaped
    assert spine.flat_top[KNEES].tolist() == [3.0] * 4 and np.all(spine.offset[1:4] == 0)
    for bad, words in (("{knee: -2}", "≥ 0"), ("{elbow: 1}", "flat_top.elbow"),
                       ("{knee: {XX: 1}}", "not a leg")):
        with pytest.raises(ConfigError, match="env.flat_top"):
            load_config(data=f"env: {{flat_top: {bad}}}")
        with pytest.raises(ConfigError, match=words):
            load_config(data=f"env: {{flat_top: {bad}}}")
    old = load_config()
    del old["env"]["flat_top"]  # a configuration saved before the key (a shipped policy's)
    assert upgrade_config(old)["env"]["flat_top"] == {}


def test_reward_terms_against_hand_cases():
    d = R.StepData(base_velocity=np.array([0.3, 0.1, -0.2]),
                   base_angular_velocity=np.array([1.0, -2.0, 0.5]),
                   joint_velocity=np.full(12, 1.0), previous_joint_velocity=np.zeros(12),
                   action=np.array([0.5, -0.5]), previous_action=np.array([0.0, 0.5]),
                   first_contact=np.array([True, False, True, False]),
                   air_time=np.array([0.5, 9.0, 0.2, 9.0]), body_contact=True, fell=True,
                   command=0.2, dt=0.02, tracking_sigma_sq=0.01, air_time_target=0.3)
    assert R.forward_velocity(d) == pytest.approx(0.3)
    assert R.velocity_tracking(d) == pytest.approx(np.exp(-1.0))
    assert R.yaw_rate(d) == pytest.approx(0.25)
    assert R.roll_pitch_rate(d) == pytest.approx(5.0)
    assert R.vertical_velocity(d) == pytest.approx(0.04)
    assert R.joint_acceleration(d) == pytest.approx(12 * 50.0 ** 2)
    assert R.feet_air_time(d) == pytest.approx(0.2 - 0.1)
    assert R.action_rate(d) == pytest.approx(0.25 + 1.0)
    assert R.body_collision(d) == 1.0
    assert R.termination(d) == 1.0


def test_only_positive_rewards_clip_before_the_termination_term():
    d = R.StepData(base_velocity=np.array([0.1, 0.0, 0.0]), base_angular_velocity=np.zeros(3),
                   joint_velocity=np.zeros(12), previous_joint_velocity=np.zeros(12),
                   action=np.zeros(2), previous_action=np.zeros(2),
                   first_contact=np.zeros(4, bool), air_time=np.zeros(4), body_contact=True,
                   fell=True, command=0.0, dt=0.02, tracking_sigma_sq=0.01,
                   air_time_target=0.3)
    weights = dict(forward_velocity=1.0, body_collision=-1.0, termination=-50.0)
    clipped, values = R.step_reward(weights, d, only_positive=True)
    assert values == pytest.approx(dict(forward_velocity=0.002, body_collision=-0.02,
                                        termination=-1.0))
    assert clipped == pytest.approx(0.0 - 1.0)  # 0.002 − 0.02 < 0 is clipped, then −1
    raw, _ = R.step_reward(weights, d, only_positive=False)
    assert raw == pytest.approx(0.002 - 0.02 - 1.0)


def test_every_task_registered_and_passes_check_env(small_scenario, config):
    from gymnasium.utils.env_checker import check_env
    for task in TASK_NAMES:
        assert env_id(task) in gym.registry
    for task in ("feedback-all", "spine-bound"):
        env = gym.make(env_id(task), scenario=small_scenario, config=config).unwrapped
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("task", ["feedback-offset", "feedback-amplitude", "spine-walk",
                                  "spine-trot", "spine-pace"])
def test_variants_pass_check_env(task, small_scenario, config):
    from gymnasium.utils.env_checker import check_env
    check_env(TqbotEnv(task, small_scenario, config), skip_render_check=True)


def _episode(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    trace = [obs["policy"].copy(), obs["privileged"].copy()]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        trace += [obs["policy"].copy(), np.array([r, term, trunc])]
        if term or trunc:
            break
    return trace, env.tile_key


def test_seeded_reset_reproduces_the_episode_bit_for_bit(offset_env):
    actions = np.random.default_rng(0).uniform(-1, 1, (20, 15))
    first, tile_a = _episode(offset_env, 11, actions)
    _episode(offset_env, 12, actions)  # something else in between
    again, tile_b = _episode(offset_env, 11, actions)
    assert tile_a == tile_b
    assert len(first) == len(again)
    assert all(np.array_equal(x, y) for x, y in zip(first, again))


def test_terrain_differs_per_seed_and_is_redrawn(offset_env):
    offset_env.reset(seed=1)
    heights_1, key_1 = offset_env.terrain.heights.copy(), offset_env.tile_key
    offset_env.reset(seed=2)
    key_2 = offset_env.tile_key
    assert key_2 != key_1
    assert not np.allclose(offset_env.terrain.heights, heights_1)
    # Unseeded resets redraw every env.terrain_redraw_episodes (2) episodes, counting the
    # seeded one.
    keys = []
    for _ in range(4):
        offset_env.reset()
        keys.append(offset_env.tile_key)
    assert key_2 == keys[0] != keys[1] == keys[2] != keys[3]
    start = offset_env._episode["start"]
    assert np.all(np.abs(start) <= 0.5 + 1e-12)


def test_termination_and_truncation_are_kept_apart(small_scenario):
    config = load_config(data="env: {episode_s: 0.2}")
    env = TqbotEnv("spine-trot", small_scenario, config)
    env.reset(seed=0)
    for k in range(10):
        _, _, terminated, truncated, info = env.step(np.zeros(9))
        assert not terminated
        assert truncated == (k == 9)
    assert info["episode"]["fell"] is False and set(info["episode"]["terms"]) == set(
        config["env"]["rewards"]["spine"])
    # A robot lying on its back: terminated by the fall rule, not truncated.
    from pydrake.math import RigidTransform, RollPitchYaw
    env.reset(seed=0)
    env.plant.SetFreeBodyPose(env.plant_context, env._middle,
                              RigidTransform(RollPitchYaw(2.5, 0, 0), [0, 0, 0.3]))
    _, _, terminated, truncated, info = env.step(np.zeros(9))
    assert terminated and not truncated and info["episode"]["fall_reason"] == "tilt"


def test_bad_actions_are_refused(offset_env):
    offset_env.reset(seed=0)
    with pytest.raises(ValueError, match="not finite at entries \\[3\\]"):
        a = np.zeros(15)
        a[3] = np.nan
        offset_env.step(a)
    with pytest.raises(ValueError, match="has 9 entries, the task takes 15"):
        offset_env.step(np.zeros(9))


def test_the_actor_sees_only_measured_quantities(offset_env):
    """The actor observation is a function of the station's measured port, the IMU, the CPG
    phases and the previous action: the base's linear velocity is not in it."""
    obs, _ = offset_env.reset(seed=3)
    ps = offset_env.policy_system
    assert {ps.get_input_port(i).get_name() for i in range(ps.num_input_ports())} == {
        "measured_joint_state", "imu.attitude", "imu.angular_velocity", "phases", "action"}
    assert obs["policy"].shape == (16 + 16 + 2 + 3 + 8 + 15,)
    # The critic's privileged group holds the base velocity (its first three entries).
    for _ in range(10):
        obs, *_ = offset_env.step(np.zeros(15))
    pose = offset_env.plant.EvalBodySpatialVelocityInWorld(offset_env.plant_context,
                                                           offset_env._middle)
    assert np.linalg.norm(obs["privileged"][:3]) == pytest.approx(
        np.linalg.norm(pose.translational()), rel=1e-5)


@pytest.fixture(scope="module")
def trained(tmp_path_factory, small_scenario):
    """Two PPO iterations on two envs in two worker processes, then two more resumed."""
    from tqbot_drake.rl.training import train
    out = tmp_path_factory.mktemp("train") / "run"
    config = load_config(data=FAST)
    first = train("feedback-offset", out, envs=2, workers=2, iterations=2, config=config,
                  scenario_yaml=SMALL_TILE, progress=False)
    state_after_2 = torch.load(out / "model_latest.pt", weights_only=False)
    second = train("feedback-offset", out, iterations=2, resume=True, progress=False)
    return out, first, second, state_after_2


def test_train_then_resume_continues_the_same_run(trained):
    out, first, second, after_2 = trained
    assert first["last_iteration"] == 1 and second["last_iteration"] == 3
    assert second["env_steps"] == 2 * first["env_steps"] == 2 * 2 * 2 * 4
    history = json.loads((out / "history.json").read_text())
    assert [h["iteration"] for h in history] == [0, 1, 2, 3]
    final = torch.load(out / "model_latest.pt", weights_only=False)
    assert final["iter"] == 3 and after_2["iter"] == 1
    # The optimizer state came along: Adam's step count kept growing past the first run's.
    steps = lambda ckpt: max(float(s["step"]) for s in  # noqa: E731
                             ckpt["optimizer_state_dict"]["state"].values())
    assert steps(final) == 2 * steps(after_2)
    assert (out / "config.yaml").exists() and list(out.glob("events.out.tfevents*"))


def test_init_from_fine_tunes_a_run_under_a_new_configuration(trained, tmp_path):
    """--init-from: a new run (another reward, another seed) starts from the source's actor
    and critic — its observation normaliser keeps counting from the source's samples — with
    a fresh optimiser at iteration 0, and records where it came from."""
    from tqbot_drake.rl.training import train
    source_dir = trained[0]
    source = torch.load(source_dir / "model_latest.pt", weights_only=False)
    config = load_config(data=FAST)
    config["env"]["rewards"]["feedback"]["termination"] = -150.0
    out = tmp_path / "fine"
    summary = train("feedback-offset", out, envs=2, workers=1, iterations=1, config=config,
                    scenario_yaml=SMALL_TILE, progress=False, seed=1, init_from=source_dir)
    tuned = torch.load(out / "model_latest.pt", weights_only=False)
    assert tuned["iter"] == 0 and summary["env_steps"] == 2 * 4
    for part in ("actor_state_dict", "critic_state_dict"):
        count = "obs_normalizer.count"
        assert int(tuned[part][count]) == int(source[part][count]) + summary["env_steps"]
        drift = max(float((tuned[part][k] - source[part][k]).abs().max())
                    for k in source[part] if not k.startswith("obs_normalizer"))
        assert drift < 0.05  # one update away from the source (another seed's init is not)
    steps = max(float(s["step"]) for s in tuned["optimizer_state_dict"]["state"].values())
    assert steps == max(float(s["step"]) for s in
                        source["optimizer_state_dict"]["state"].values()) / 4  # 1 of 4 its.
    record = yaml.safe_load((out / "config.yaml").read_text())["init_from"]
    assert record["iteration"] == 3 and record["env_steps"] == source["infos"][
        "history_tail"]["env_steps"]
    assert record["checkpoint"].endswith("model_latest.pt")
    with pytest.raises(ConfigError, match="trains feedback-offset, not spine-trot"):
        train("spine-trot", tmp_path / "other", envs=2, iterations=1, progress=False,
              init_from=source_dir)
    with pytest.raises(ConfigError, match="--init-from starts a new run"):
        train("feedback-offset", out, iterations=1, resume=True, init_from=source_dir,
              progress=False)
    with pytest.raises(FileNotFoundError, match="no PPO checkpoint"):
        train("feedback-offset", tmp_path / "x", iterations=1, init_from=tmp_path / "none",
              progress=False)


def test_policy_leafsystem_equals_forward_pass_and_the_env(trained, small_scenario):
    """The deployed LeafSystem's action = a direct forward pass of the checkpoint's actor on the
    same observation, and the same actions as the training env fed with that actor."""
    from rsl_rl.models import MLPModel
    from tensordict import TensorDict

    from tqbot_drake.rl.envgroup import make_models_cfg
    from tqbot_drake.rl.policy import TorchActor
    out = trained[0]
    checkpoint = torch.load(out / "model_latest.pt", weights_only=False)
    info = checkpoint["infos"]
    cfg = make_models_cfg(info["config"])
    obs0 = TensorDict({k: torch.zeros(1, n) for k, n in info["observation_sizes"].items()},
                      batch_size=[1])
    model = MLPModel(obs0, cfg["obs_groups"], "actor", 15,
                     **{k: v for k, v in cfg["actor"].items() if k != "class_name"})
    model.load_state_dict(checkpoint["actor_state_dict"])
    model.eval()

    deployed = TqbotEnv("feedback-offset", small_scenario, info["config"], terrain_seed=5,
                        actor=TorchActor(out))  # the exported policy.pt, torch alone
    trainer = TqbotEnv("feedback-offset", small_scenario, info["config"], terrain_seed=5)
    obs_d, _ = deployed.reset(seed=4)
    obs_t, _ = trainer.reset(seed=4)
    for _ in range(15):
        with torch.inference_mode():
            td = TensorDict({k: torch.from_numpy(v)[None] for k, v in obs_d.items()},
                            batch_size=[1])
            direct = np.clip(model(td)[0].numpy().astype(float), -1, 1)
        obs_d, _, term_d, _, info_d = deployed.step(None)
        obs_t, _, term_t, _, info_t = trainer.step(direct)
        np.testing.assert_allclose(info_d["action"], direct, atol=1e-6)
        np.testing.assert_allclose(obs_d["policy"], obs_t["policy"], atol=1e-4)
        if term_d:
            break


def test_walking_diagram_with_policy_and_cli_errors(trained, small_scenario):
    from tqbot_drake.cli import main
    from tqbot_drake.rl.policy import load_policy_system
    from tqbot_drake.rl.walk import walk_policy
    from tqbot_drake.walking import make_walking_diagram
    out = trained[0]
    policy = load_policy_system(out, small_scenario)
    diagram, parts = make_walking_diagram(small_scenario, policy.gait_schedule(),
                                          feedback=policy)
    assert parts["feedback"].task.name == "feedback-offset"
    assert "policy_feedback-offset" in diagram.GetGraphvizString(max_depth=1)
    result = walk_policy(small_scenario, out, duration=1.0)
    assert result.duration_s == pytest.approx(1.0) or result.fell
    assert main(["walk", "--policy", str(out / "nothing.pt"), "--duration", "1"]) == 2
    assert main(["train", "--task", "feedback-offset", "--out", str(out), "--iterations",
                 "1"]) == 2  # the run exists: refused without --resume


def test_evaluate_json_keys(trained, tmp_path, small_scenario):
    from tqbot_drake.rl.evaluate import evaluate
    result = evaluate(trained[0], episodes=2, seed=1, scenario=small_scenario, out=tmp_path,
                      duration=0.4)
    for arm in ("policy", "baseline"):
        assert set(result[arm]) >= {"episodes", "mean_distance_m", "std_distance_m",
                                    "mean_forward_m", "mean_stability_value", "falls",
                                    "mean_reward"}
        assert result[arm]["episodes"] == 2
    assert len(result["episodes"]) == 2
    # Both arms saw the same terrain and start for each episode.
    for e in result["episodes"]:
        assert e["policy"]["tile"] == e["baseline"]["tile"]
        assert e["policy"]["heading"] == e["baseline"]["heading"]
    assert {p.name for p in tmp_path.iterdir()} >= {"evaluation.json", "reward_terms.png",
                                                    "joint_trajectories.png",
                                                    "learning_curve.png"}


def test_killed_training_resumes(tmp_path):
    """SIGKILL a training mid-run; --resume continues from the last finished iteration."""
    out = tmp_path / "run"
    config = tmp_path / "fast.yaml"
    config.write_text(FAST)
    scenario = tmp_path / "tile.yaml"
    scenario.write_text(SMALL_TILE)
    command = [sys.executable, "-m", "tqbot_drake.cli", "train", "--task", "spine-trot",
               "--envs", "2", "--workers", "1", "--iterations", "200", "--out", str(out),
               "--config", str(config), "--scenario", str(scenario), "--json"]
    process = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.time() + 240
    while time.time() < deadline:
        history = out / "history.json"
        if history.exists() and len(json.loads(history.read_text())) >= 2:
            break
        time.sleep(0.5)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    done = json.loads((out / "history.json").read_text())
    assert len(done) >= 2
    from tqbot_drake.rl.training import train
    summary = train("spine-trot", out, iterations=1, resume=True, progress=False)
    history = json.loads((out / "history.json").read_text())
    assert [h["iteration"] for h in history] == list(range(len(history)))
    assert summary["last_iteration"] == history[-1]["iteration"] >= len(done) - 1


def test_ray_backend_trains_two_iterations(tmp_path, ray_exclusive):
    ray = pytest.importorskip("ray")
    from tqbot_drake.rl.training import train
    try:
        summary = train("spine-walk", tmp_path / "ray", envs=2, workers=2, iterations=2,
                        config=load_config(data=FAST), backend="ray", progress=False)
    finally:
        ray.shutdown()
    assert summary["last_iteration"] == 1 and summary["env_steps"] == 2 * 2 * 4
    assert (Path(summary["checkpoint"])).exists()


def test_domain_randomisation_draws_per_episode(config):
    scenario = load_scenario(data=SMALL_TILE + "\nrandomization: {enabled: true}")
    env = TqbotEnv("feedback-offset", scenario, config, terrain_seed=3, build_seed=1)
    r = scenario.randomization
    draws = []
    for seed in (1, 2):
        env.reset(seed=seed)
        for _ in range(3):
            env.step(np.zeros(15))
        e = env._episode
        assert r.friction_min <= e["friction"] <= r.friction_max
        assert 0 <= e["payload_kg"] <= r.payload_max
        assert r.motor_strength_min <= e["motor_strength"] <= r.motor_strength_max
        assert env._middle.get_mass(env.plant_context) == pytest.approx(
            env._nominal_mass + e["payload_kg"])
        draws.append((e["friction"], e["payload_kg"], e["motor_strength"]))
    assert draws[0][:2] != draws[1][:2] and draws[0][2] == draws[1][2]  # strength: per env
    assert 0 <= env.scenario.actuators.latency_ticks <= r.latency_ticks_max
    assert env.scenario.actuators.leg_kp == pytest.approx(150.0 * env.motor_strength)
    off = TqbotEnv("feedback-offset", load_scenario(data=SMALL_TILE), config)
    off.reset(seed=1)
    assert "friction" not in off._episode


SHIPPED = sorted((Path(__file__).resolve().parent.parent / "policies").glob("*/policy.pt"))


@pytest.mark.parametrize("checkpoint", SHIPPED, ids=[p.parent.name for p in SHIPPED])
def test_shipped_policy_walks_2_s_in_the_walking_diagram(checkpoint, small_scenario):
    from tqbot_drake.rl.walk import walk_policy
    result = walk_policy(small_scenario, checkpoint.parent, duration=2.0, stop_on_fall=False)
    assert result.duration_s == pytest.approx(2.0)
    assert np.all(np.isfinite(result.base_positions))


@pytest.mark.parametrize("terrain", ["flat", "rough"])
@pytest.mark.parametrize("spine", ["cables", "joints"])
def test_every_shipped_policy_runs_on_both_grounds_and_both_spines(terrain, spine,
                                                                  small_scenario):
    """Each shipped checkpoint in the walking diagram (the FeedbackPolicy / SpinePolicy
    LeafSystem in the loop), on flat and rough ground, with either spine model: 0.5 s each."""
    import copy

    from tqbot_drake.rl.walk import walk_policy
    if not SHIPPED:
        pytest.skip("no shipped policies")
    scenario = copy.deepcopy(small_scenario)
    scenario.terrain.kind = terrain
    for checkpoint in SHIPPED:
        result = walk_policy(scenario, checkpoint.parent, duration=0.5, spine_model=spine,
                             stop_on_fall=False)
        assert result.duration_s == pytest.approx(0.5), checkpoint.parent.name
        assert np.all(np.isfinite(result.base_positions)), checkpoint.parent.name


def test_a_runs_config_yaml_repeats_that_run(trained, tmp_path):
    """`tqbot train --config RUN/config.yaml` takes that run's configuration and seed."""
    import yaml

    from tqbot_drake.cli import main
    out = trained[0]
    again = tmp_path / "again"
    scenario = tmp_path / "small.yaml"
    scenario.write_text(SMALL_TILE)
    assert main(["train", "--task", "feedback-offset", "--config", str(out / "config.yaml"),
                 "--envs", "2", "--workers", "1", "--iterations", "1", "--out", str(again),
                 "--scenario", str(scenario), "--json"]) == 0
    original, repeated = (yaml.safe_load((d / "config.yaml").read_text()) for d in (out, again))
    assert repeated["config"] == original["config"] and repeated["seed"] == original["seed"]
    checkpoint = torch.load(again / "model_latest.pt", weights_only=False)
    assert checkpoint["infos"]["config"] == original["config"]
    assert main(["train", "--task", "spine-walk", "--config", str(out / "config.yaml"),
                 "--out", str(tmp_path / "wrong")]) == 2
