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


def test_foot_and_trunk_contacts_are_the_robot_world_pairs(scenario):
    """`FastTqbotEnv._contacts` (a compiled pass over MuJoCo's contacts) against the rule
    written out over ``data.contact``: a foot touches where one of its geoms penetrates a
    world geom, the trunk where a trunk geom does; robot–robot pairs never count. Checked
    at every step of random-action walks on the rough tile, resets included."""
    config = load_config(data="env: {episode_s: 4.0}")
    env = make_env("feedback-offset", scenario, config)
    env.reset(seed=3)
    d, r = env.data, env.robot
    world = set(np.flatnonzero(env.model.geom_bodyid == 0).tolist())
    feet = [set(np.asarray(g).ravel().tolist()) for g in np.split(
        np.asarray(r.foot_geoms), 4)]
    trunk = set(np.asarray(r.trunk_geoms).tolist())
    steps_with_a_foot_down = 0
    rng = np.random.default_rng(0)
    for _ in range(200):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, env.task.num_actions))
        env._collide()
        got_feet, got_trunk = env._contacts()
        want_feet, want_trunk = np.zeros(4, bool), False
        for c in range(d.ncon):
            a, b = (int(g) for g in d.contact.geom[c])
            if d.contact.dist[c] >= 0.0 or (a in world) == (b in world):
                continue
            robot_geom = b if a in world else a
            for k in range(4):
                want_feet[k] |= robot_geom in feet[k]
            want_trunk |= robot_geom in trunk
        np.testing.assert_array_equal(got_feet, want_feet)
        assert got_trunk == want_trunk
        steps_with_a_foot_down += int(got_feet.any())
        if terminated or truncated:
            env.reset()
    assert steps_with_a_foot_down > 50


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


def test_drakes_fast_loop_env_with_an_actor_repeats_the_diagram_env():
    """An actor inside the env (the deployed path: it observes the plant at each policy
    event, so the fast loop advances Drake's station to that event before it runs, and puts
    the ticks after it on the command source): `DrakeFastTqbotEnv` against `TqbotEnv` with
    the same actor in its `PolicySystem`, 40 steps on the rough tile with the observation
    extras, a reset included, give equal observations, rewards and latched actions."""
    from tqbot_drake.rl.policy import actor_observation_size
    config = load_config(data=CONFIG)
    task = make_task("feedback-full", config)
    W = 0.05 * np.random.default_rng(3).standard_normal(
        (task.num_actions, actor_observation_size(task)))

    def actor(observation):
        return np.tanh(W @ observation)
    runs = {}
    for loop in ("fast", "diagram"):
        scenario = load_scenario(data=SMALL_TILE + f"\nphysics: {{loop: {loop}}}")
        env = make_env("feedback-full", scenario, config, terrain_seed=2, actor=actor)
        assert (type(env).__name__ == "DrakeFastTqbotEnv") == (loop == "fast")
        obs, _ = env.reset(seed=5)
        trace, rewards, actions = [obs["policy"]], [], []
        for k in range(40):
            obs, reward, terminated, truncated, info = env.step(None)
            trace.append(obs["policy"])
            rewards.append(reward)
            actions.append(info["action"])
            if terminated or truncated or k == 24:
                obs, _ = env.reset()
                trace.append(obs["policy"])
        runs[loop] = (np.array(trace), np.array(rewards), np.array(actions))
    for fast, diagram in zip(runs["fast"], runs["diagram"]):
        np.testing.assert_array_equal(fast, diagram)
    assert np.abs(runs["fast"][2]).max() > 0.01  # the actor acted
    # One advance over ten policy periods stops at each of their events for the actor.
    scenario = load_scenario(data=SMALL_TILE + "\nphysics: {loop: fast}")
    stepped, spanned = (make_env("feedback-full", scenario, config, terrain_seed=2,
                                 actor=actor) for _ in range(2))
    stepped.reset(seed=5), spanned.reset(seed=5)
    for _ in range(10):
        stepped.step(None)
    spanned.walker.advance(10 * spanned.dt, spanned._actor_observation)
    np.testing.assert_array_equal(spanned.walker.state(), stepped.walker.state())
    np.testing.assert_array_equal(spanned.walker.held, stepped.walker.held)


@pytest.mark.parametrize("case", ["latch", "a1 latency", "actor"])
def test_the_compiled_advance_repeats_the_python_one_to_the_last_digit(scenario, case):
    """`FastWalker.advance`'s compiled path (the groups of a 20 ms policy step in one call,
    MuJoCo's C functions by address) against its one-Python-call-per-group path, on the rough
    tile, episode ends and redraws included: random actions through the policy latch (the
    built-in PD; the A1 model with 2 ticks of latency), or an actor inside the env (its policy
    groups in Python between compiled stretches): the same observations, rewards and ends to
    the last digit (what it gains: `tqbot bench`)."""
    import copy
    s = copy.deepcopy(scenario)
    if case == "a1 latency":
        s.actuators.driver, s.actuators.latency_ticks = "a1", 2
    config = load_config(data=CONFIG)
    task = make_task("feedback-full", config)
    actor = None
    if case == "actor":
        from tqbot_drake.rl.policy import actor_observation_size
        W = 0.05 * np.random.default_rng(3).standard_normal(
            (task.num_actions, actor_observation_size(task)))

        def actor(observation):
            return np.tanh(W @ observation)
    fused, python = (make_env("feedback-full", s, config, actor=actor) for _ in range(2))
    python.walker.fused = False
    assert fused.walker._fusable() and not python.walker._fusable()  # the two paths, not one
    rng = np.random.default_rng(11)
    fused.reset(seed=5), python.reset(seed=5)
    ends = 0
    for _ in range(150):
        action = None if actor else 0.3 * rng.standard_normal(fused.task.num_actions)
        a, b = fused.step(action), python.step(action)
        for key in a[0]:
            np.testing.assert_array_equal(a[0][key], b[0][key])
        assert a[1:4] == b[1:4]
        if a[2] or a[3]:
            ends += 1
            fused.reset(), python.reset()
    np.testing.assert_array_equal(fused.data.qpos, python.data.qpos)
    np.testing.assert_array_equal(fused.walker.held, python.walker.held)
    assert ends >= 2  # 1 s episodes: the resets ran on both paths


def test_the_compiled_advance_names_a_bad_action_and_a_bad_posture(scenario):
    """The compiled path checks what the Python path checks: a non-finite learned action is
    refused before any step, naming its size; a non-finite feedback driving the spine statics
    stops at the group where the desired posture went bad, naming its time."""
    from tqbot_drake.controller import gait_schedule
    from tqbot_drake.fast_loop import FastPolicyLatch, FastWalker
    config = load_config(data=CONFIG)
    env = make_env("feedback-full", scenario, config)
    env.reset(seed=1)
    env.walker.policy.learned = np.full(env.task.num_actions, np.nan)
    with pytest.raises(ValueError, match=f"{env.task.num_actions} finite values"):
        env.walker.advance(env.walker.time + 0.02)
    walker = FastWalker(scenario, gait_schedule("trot"))
    walker.reset(walker.robot.standing_state())
    walker.feedback = np.zeros(75)
    walker.advance(0.01)
    walker.feedback[0] = np.nan  # the spine roll offset
    with pytest.raises(ValueError, match="spine posture at t = 0.0100 s is not finite"):
        walker.advance(0.05)
    assert isinstance(env.walker.policy, FastPolicyLatch)
