"""The learning env on MuJoCo through the fast loop (`FastTqbotEnv`): the same spaces,
episodes and rules as the Drake env, deterministic, refusing what it must; and the swing
feedback and observation extras the new tasks use."""

import numpy as np
import pytest

pytest.importorskip("mujoco")
gym = pytest.importorskip("gymnasium")

from conftest import SMALL_TILE  # noqa: E402

from tqbot_drake.rl.env import TqbotEnv  # noqa: E402
from tqbot_drake.rl.fast_env import FastTqbotEnv, make_env  # noqa: E402
from tqbot_drake.rl.tasks import load_config, make_task  # noqa: E402
from tqbot_drake.scenario import load_scenario  # noqa: E402

CONFIG = ("env: {episode_s: 1.0, start_range: 0.5, terrain_redraw_episodes: 2, "
          "prior: trot_rough_all, prior_outside: hold, "
          "observation_extras: [stance_weight, foot_contact]}")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario(data=SMALL_TILE + "\nphysics: {engine: mujoco}")


def test_make_env_picks_the_engine(scenario):
    config = load_config(data="env: {episode_s: 0.1}")
    assert isinstance(make_env("feedback-offset", scenario, config), FastTqbotEnv)
    drake = load_scenario(data=SMALL_TILE)
    assert type(make_env("feedback-offset", drake, config)) is TqbotEnv


def test_check_env_and_spaces_as_the_drake_envs(scenario):
    from gymnasium.utils.env_checker import check_env
    config = load_config(data=CONFIG)
    fast = FastTqbotEnv("feedback-swing", scenario, config)
    check_env(fast, skip_render_check=True)
    drake = TqbotEnv("feedback-swing", load_scenario(data=SMALL_TILE), config)
    assert fast.observation_space == drake.observation_space
    assert fast.action_space == drake.action_space
    # 64 base entries + 24 previous actions + 4 stance weights + 4 foot contacts.
    assert fast.observation_space["policy"].shape == (32 + 2 + 3 + 8 + 24 + 8,)


def test_same_seed_same_episode_and_its_rules(scenario):
    config = load_config(data=CONFIG)
    env = FastTqbotEnv("feedback-offset", scenario, config, terrain_seed=4)
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=11)
        trace = [obs["policy"].copy()]
        for _ in range(50):
            obs, reward, terminated, truncated, info = env.step(np.full(15, 0.1))
            trace.append(obs["policy"].copy())
        runs.append((np.array(trace), info))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    info = runs[0][1]
    assert info["episode"]["steps"] == 50 and not info["episode"]["fell"]  # 1 s, truncated
    # The stance weights and foot contacts the actor sees: λ ∈ {0, 1}, feet down in stance.
    extras = runs[0][0][:, -8:]
    assert set(np.unique(extras[:, :4])) <= {0.0, 1.0}
    assert extras[:, 4:].mean() > 0.3
    with pytest.raises(ValueError, match="not finite"):
        env.step(np.full(15, np.nan))


def test_a_fall_terminates(scenario):
    config = load_config(data="env: {episode_s: 2.0}")
    env = FastTqbotEnv("spine-trot", load_scenario(data="physics: {engine: mujoco}"), config)
    env.reset(seed=0)
    d, robot = env.data, env.robot
    x = robot.drake_state(d.qpos, d.qvel)
    q0 = robot.base_q_drake
    x[q0:q0 + 4] = [np.cos(1.25), np.sin(1.25), 0.0, 0.0]  # rolled 2.5 rad
    x[q0 + 6] = 0.3
    robot.set_drake_state(d, x)
    _, _, terminated, truncated, info = env.step(np.zeros(9))
    assert terminated and not truncated and info["episode"]["fall_reason"] == "tilt"


def test_swing_actions_move_the_legs_in_swing_only(scenario):
    """feedback-swing's actions reach the controller's swing feedback: a swing knee amplitude
    action changes the knees' set-points while their legs swing, and sets no spine entry
    (that the swing feedback acts in swing only is the CPG kernel's test, tests/test_cpg.py)."""
    config = load_config(data=CONFIG)
    task = make_task("feedback-swing", config)
    env = FastTqbotEnv("feedback-swing", scenario, config)
    action = np.zeros(task.num_actions)
    knees = [i for i, (family, k) in enumerate(task.action_targets)
             if family == "swing_amplitude" and k >= 11]
    action[knees] = 1.0
    runs = {}
    for name, a in (("zero", np.zeros_like(action)), ("swing", action)):
        env.reset(seed=3)
        rows = []
        for _ in range(30):
            env.step(a)
            c = env.walker.controller
            lam = c.stance_weight(env.walker.time).copy()
            rows.append((c.setpoints(env.walker.time, env.walker.current_feedback()).copy(),
                         lam))
        runs[name] = rows
    moved_in_swing = sum(abs(s1[11 + leg] - s0[11 + leg]) > 1e-3  # the legs' knees
                         for (s0, _), (s1, lam) in zip(runs["zero"][1:], runs["swing"][1:])
                         for leg in range(4) if lam[leg] == 0.0)
    assert moved_in_swing > 0
    held = env._latch.feedback
    assert np.abs(held[45 + 15 + 11:45 + 15 + 15]).min() > 0.1  # the swing knee amplitudes
    assert not held[45:45 + 3].any() and not held[60:63].any()  # never the spine's


def test_drakes_fast_loop_env_repeats_the_diagram_env_step_for_step():
    """physics.loop: fast on Drake (the station Diagram alone, the controller's kernels and
    the policy latch called directly) against the walking Diagram with the PolicySystem: 60
    steps of random swing actions on the rough tile, with the observation extras and
    domain randomisation, give equal observations, rewards and summaries."""
    config = load_config(data=CONFIG)
    runs = {}
    for loop in ("fast", "diagram"):
        scenario = load_scenario(data=SMALL_TILE + f"\nphysics: {{loop: {loop}}}\n"
                                 "randomization: {enabled: true}")
        env = make_env("feedback-swing", scenario, config, terrain_seed=2, build_seed=4)
        assert (type(env).__name__ == "DrakeFastTqbotEnv") == (loop == "fast")
        obs, _ = env.reset(seed=5)
        rng = np.random.default_rng(1)
        trace, rewards = [obs["policy"]], []
        for _ in range(60):
            obs, reward, terminated, truncated, info = env.step(
                0.3 * rng.standard_normal(24))
            trace.append(obs["policy"])
            rewards.append(reward)
            if terminated or truncated:
                break
        runs[loop] = (np.array(trace), np.array(rewards), env.episode_summary())
    np.testing.assert_array_equal(runs["fast"][0], runs["diagram"][0])
    np.testing.assert_array_equal(runs["fast"][1], runs["diagram"][1])
    assert runs["fast"][2]["forward_m"] == runs["diagram"][2]["forward_m"]
