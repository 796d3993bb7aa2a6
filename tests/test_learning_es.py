"""The sample-efficient half of the learning stack: priors, the ES learner, the exported policy
file, paired evaluation, the terrain curriculum and the learning configuration's checks."""

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("cma")

from tqbot_drake.rl.tasks import (  # noqa: E402
    ConfigError,
    full_feedback,
    load_config,
    make_task,
)
from tqbot_drake.terrain import block_heights  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
from conftest import SMALL_TILE  # noqa: E402

FAST_ES = ("env: {start_range: 0.5, prior: constant_offsets}\n"
           "es: {population: 3, episodes_per_candidate: 2, episode_s: 0.3}")


# -- priors ---------------------------------------------------------------------------------

def test_prior_is_resolved_into_the_config_and_mapped_to_each_tasks_actions():
    config = load_config(data="env: {prior: constant_offsets}")
    prior = json.loads((ROOT / "tqbot_drake/rl/priors/constant_offsets.json").read_text())
    assert config["env"]["prior_feedback"] == prior["feedback_rad"]
    offset = make_task("feedback-offset", config)
    scale = config["env"]["action_scale"]["offset"]
    np.testing.assert_allclose(offset.prior_action(config) * scale,
                               prior["feedback_rad"][:15], atol=1e-12)
    # feedback-all takes the same prior in its offset block (its F^r, F^v parts are zero).
    every = make_task("feedback-all", config).prior_action(config)
    np.testing.assert_allclose(every[:15], offset.prior_action(config))
    assert not np.any(every[15:])
    # A prior the scales cannot reach is refused, naming the prior.
    small = load_config(data="env: {prior: constant_offsets, action_scale: {offset: 0.01}}")
    if np.abs(prior["feedback_rad"][:15]).max() > 0.01:
        with pytest.raises(ConfigError, match="beyond the action space"):
            offset.prior_action(small)
    with pytest.raises(ConfigError, match="no prior file"):
        load_config(data="env: {prior: nothing_here}")
    assert make_task("feedback-offset").prior_action(load_config()).tolist() == [0.0] * 15
    # A prior that sets amplitudes and phases is refused by a task acting on offsets only
    # (not silently cut to its offsets), naming what it would lose; feedback-all takes it whole.
    rough = load_config(data="env: {prior: trot_rough_all}")
    with pytest.raises(ConfigError, match=r"does not act on \(amplitude\[7\]"):
        make_task("feedback-offset", rough).prior_action(rough)
    every = make_task("feedback-all", rough)
    np.testing.assert_allclose(every.feedback_map(rough) @ every.prior_action(rough),
                               full_feedback(rough["env"]["prior_feedback"]), atol=1e-12)
    assert not np.any(every.held_feedback(rough))
    # Held instead (env.prior_outside: hold): the offsets are the action, the amplitudes and
    # phases are held, and together they are the whole prior.
    held = load_config(data="env: {prior: trot_rough_all, prior_outside: hold}")
    offset = make_task("feedback-offset", held)
    action, rest = offset.prior_action(held), offset.held_feedback(held)
    np.testing.assert_allclose(offset.feedback_map(held) @ action + rest,
                               full_feedback(held["env"]["prior_feedback"]), atol=1e-12)
    assert not np.any(rest[:15]) and rest[15 + 7] == pytest.approx(-0.15)
    assert not np.any(offset.held_feedback(rough))  # refuse: nothing is held
    with pytest.raises(ConfigError, match="prior_outside must be refuse or hold"):
        load_config(data="env: {prior: trot_rough_all, prior_outside: keep}")


def test_the_prior_is_applied_inside_the_policy_system(small_scenario):
    """Learned part zero → the action is the prior (clipped), in training and deployment."""
    from tqbot_drake.rl.env import TqbotEnv
    config = load_config(data="env: {prior: constant_offsets, episode_s: 0.2}")
    env = TqbotEnv("feedback-offset", small_scenario, config, terrain_seed=3)
    env.reset(seed=1)
    _, _, _, _, info = env.step(np.zeros(15))
    expected = np.clip(env.task.prior_action(config), -1, 1)
    np.testing.assert_allclose(info["action"], expected)
    _, _, _, _, info = env.step(np.full(15, 0.1))
    np.testing.assert_allclose(info["action"], np.clip(expected + 0.1, -1, 1))


def test_a_held_prior_reaches_the_controller_with_the_learned_offsets(small_scenario):
    """env.prior_outside: hold — the feedback port carries the whole prior at a zero learned
    part, and a learned offset moves only the offsets."""
    from tqbot_drake.rl.env import TqbotEnv
    config = load_config(data="env: {prior: trot_rough_all, prior_outside: hold, "
                              "episode_s: 0.2}")
    env = TqbotEnv("feedback-offset", small_scenario, config, terrain_seed=3)
    env.reset(seed=1)
    system = env.policy_system
    port = system.GetOutputPort("feedback")
    context = system.GetMyContextFromRoot(env.simulator.get_context())
    env.step(np.zeros(15))
    np.testing.assert_allclose(port.Eval(context), config["env"]["prior_feedback"], atol=1e-12)
    env.step(np.full(15, 0.1))
    moved = port.Eval(context) - np.asarray(config["env"]["prior_feedback"])
    scale = config["env"]["action_scale"]["offset"]
    np.testing.assert_allclose(moved[15:], 0.0, atol=1e-12)
    assert np.all(np.abs(moved[:15]) <= 0.1 * scale + 1e-12) and np.any(moved[:15])


# -- the ES learner ---------------------------------------------------------------------------

def test_linear_actor_equals_its_exported_module_and_starts_at_zero():
    from tqbot_drake.rl.es import FeatureSpec, LinearActor
    from tqbot_drake.rl.policy import actor_observation_size
    config = load_config()
    task = make_task("feedback-offset", config)
    spec = FeatureSpec(task, config)
    assert spec.num_features == 2 + 3 + 2 and spec.num_parameters == 15 * 8
    actor = LinearActor(spec)
    x = np.random.default_rng(0).normal(size=actor_observation_size(task))
    assert not np.any(actor(x))  # θ = 0: the prior alone
    theta = np.random.default_rng(1).normal(size=spec.num_parameters)
    actor.set(theta)
    module = torch.jit.script(actor.torch_module())
    out = module(torch.tensor(x, dtype=torch.float32)[None])[0].numpy()
    np.testing.assert_allclose(out, actor(x), rtol=1e-5, atol=1e-5)
    # The features are the observation's attitude, rates and the LF hip's cos/sin, scaled.
    f = actor.features(x)
    np.testing.assert_allclose(f[:2], x[32:34] / 0.1)
    np.testing.assert_allclose(f[5:], x[[37, 41]])
    spine = FeatureSpec(make_task("spine-trot", config), config)
    assert spine.num_parameters == 9 * 2  # the command alone (and a bias)


def test_every_candidate_of_a_generation_runs_the_same_episodes():
    from tqbot_drake.rl.es import generation_episodes
    config = load_config(data="es: {episodes_per_candidate: 4}")
    spine = make_task("spine-trot", config)
    a = generation_episodes(spine, config, 0, 5)
    assert a == generation_episodes(spine, config, 0, 5)  # a pure function of (seed, gen)
    assert a != generation_episodes(spine, config, 0, 6)
    assert len({e["tile_seed"] for e in a}) == 1  # one tile per generation
    low, high = spine.command_range
    quarters = [(e["command"] - low) / (high - low) * 4 for e in a]
    assert [int(q) for q in quarters[1:3]] == [1, 2]  # stratified over the range,
    assert quarters[0] == 0 and quarters[-1] == pytest.approx(4)  # its ends included


def test_es_trains_resumes_and_exports_a_policy_the_leafsystem_loads(tmp_path, small_scenario):
    from tqbot_drake.rl.es import STATE_FILE, LinearActor, train_es
    from tqbot_drake.rl.policy import load_policy_system
    config = load_config(data=FAST_ES)
    out = tmp_path / "es"
    first = train_es("feedback-offset", out, workers=2, iterations=2, config=config,
                     scenario_yaml=SMALL_TILE, progress=False)
    assert first["last_iteration"] == 1 and first["parameters"] == 120
    history = json.loads((out / "history.json").read_text())
    assert [h["iteration"] for h in history] == [0, 1]
    assert all(h["env_steps"] > 0 and np.isfinite(h["mean_reward"]) for h in history)
    second = train_es("feedback-offset", out, iterations=1, resume=True, progress=False)
    assert second["last_iteration"] == 2 and second["env_steps"] > first["env_steps"]
    with pytest.raises(FileExistsError):
        train_es("feedback-offset", out, iterations=1, config=config, progress=False)
    # The exported mean is what the deployed LeafSystem runs: the same actions as numpy.
    state = pickle.loads((out / STATE_FILE).read_bytes())
    system = load_policy_system(out, small_scenario)
    assert system.metadata["learner"] == "es" and system.metadata["iteration"] == 2
    spec = __import__("tqbot_drake.rl.es", fromlist=["FeatureSpec"]).FeatureSpec(
        system.task, system.config)
    x = np.random.default_rng(2).normal(size=system.GetOutputPort("observation").size())
    np.testing.assert_allclose(system._actor(x), LinearActor(spec, state["optimizer"].mean)(x),
                               rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(system.prior, system.task.prior_action(config))


def test_es_generation_zero_is_the_prior(tmp_path, small_scenario):
    """The distribution's mean starts at θ = 0: generation 0's mean candidate is the prior
    itself, on the generation's episodes."""
    import yaml

    from tqbot_drake.rl.es import generation_episodes, run_candidate
    config = load_config(data=FAST_ES)
    cell = dict(index=0, task="feedback-offset", config=yaml.safe_dump(config, sort_keys=True),
                scenario=SMALL_TILE, terrain_seed=11, theta=[0.0] * 120,
                episodes=generation_episodes(make_task("feedback-offset", config), config, 0, 0),
                terrain_scale=None)
    a, b = run_candidate(cell), run_candidate(cell)
    assert a["episodes"] == b["episodes"]  # deterministic: the same episodes, the same result
    assert a["fitness"] == pytest.approx(np.mean(
        [e["forward_m"] - (1.0 if e["fell"] else 0.0) for e in a["episodes"]]))


REFLEX = ("env: {prior: trot_rough_all, prior_outside: hold, "
          "observation_extras: [stance_weight, foot_contact]}\n"
          "es: {inputs: {feedback: [foot_contact]}}")


def _commanded(task, config, spec, theta, observation):
    """The feedback (75, rad) a linear policy θ commands on an observation."""
    from tqbot_drake.rl.es import LinearActor
    action = np.clip(task.prior_action(config) + LinearActor(spec, theta)(observation), -1, 1)
    return task.feedback_map(config) @ action + task.held_feedback(config)


def test_a_warm_start_commands_the_donors_feedback_in_another_task(tmp_path):
    """--init-from for ES: a feedback-swing reflex (24 swing actions, the prior's 45 held)
    continued as feedback-full (the 45 acted on): generation 0's mean commands the same
    feedback as the donor on the same contacts; what cannot carry over is refused."""
    from tqbot_drake.rl.es import STATE_FILE, FeatureSpec, export_mean, train_es, warm_start
    from tqbot_drake.rl.policy import actor_observation_size
    donor_config = load_config(data=REFLEX)
    donor = make_task("feedback-swing", donor_config)
    donor_spec = FeatureSpec(donor, donor_config)
    theta_d = np.random.default_rng(3).normal(scale=0.3, size=donor_spec.num_parameters)
    export_mean(tmp_path, donor, donor_config, donor_spec, theta_d, 7, 1234)
    config = load_config(data=REFLEX.replace("prior_outside: hold, ", "")
                         .replace("[foot_contact]}}", "[attitude, foot_contact]}}"))
    task = make_task("feedback-full", config)
    spec = FeatureSpec(task, config)
    theta = warm_start(task, spec, config, tmp_path)
    assert theta.shape == (69 * (2 + 4 + 1),)
    rng = np.random.default_rng(4)
    for _ in range(5):
        o = rng.normal(size=actor_observation_size(task))
        o_d = rng.normal(size=actor_observation_size(donor))
        o_d[donor_spec.index] = o[spec.index[2:]]  # the same contacts (attitude unread there)
        np.testing.assert_allclose(_commanded(task, config, spec, theta, o),
                                   _commanded(donor, donor_config, donor_spec, theta_d, o_d),
                                   atol=1e-6)  # (the policy file holds float32)
    # The run starts there and says so; it is a new run, not a resume.
    out = tmp_path / "full"
    train_es("feedback-full", out, iterations=0, config=config, init_from=tmp_path,
             progress=False)
    state = pickle.loads((out / STATE_FILE).read_bytes())
    np.testing.assert_allclose(state["optimizer"].mean, theta)
    record = __import__("yaml").safe_load((out / "config.yaml").read_text())["init_from"]
    assert record == dict(checkpoint=str(tmp_path), task="feedback-swing", iteration=7,
                          env_steps=1234)
    with pytest.raises(ConfigError, match="--init-from starts a new run"):
        train_es("feedback-full", out, iterations=0, resume=True, init_from=tmp_path,
                 progress=False)
    # Refused, naming what: an input this policy does not read, feedback it cannot command.
    no_contact = load_config(data="env: {prior: trot_rough_all}")
    with pytest.raises(ConfigError, match=r"reads foot_contact\[0\]"):
        warm_start(make_task("feedback-full", no_contact), FeatureSpec(
            make_task("feedback-full", no_contact), no_contact), no_contact, tmp_path)
    swing_only = load_config(data=REFLEX.replace("prior: trot_rough_all, prior_outside: hold, ",
                                                 ""))
    target = make_task("feedback-swing", swing_only)
    with pytest.raises(ConfigError, match=r"does not act on \(offset\["):
        warm_start(target, FeatureSpec(target, swing_only), swing_only, tmp_path)
    with pytest.raises(ConfigError, match="a ppo policy, not a linear"):
        warm_start(task, spec, config, ROOT / "policies/tried/feedback_amplitude_ppo")  # PPO


def test_a_generation_split_into_candidate_episode_cells_scores_as_whole_candidates(
        small_scenario):
    """`generation_results` runs one cell per (candidate, episode) on the workers, so the
    cells balance; each candidate's fitness, steps and episodes are those of the candidate
    run whole, in the generation's episode order."""
    import yaml

    from tqbot_drake.rl.es import generation_episodes, generation_results, run_candidate
    config = load_config(data=FAST_ES)
    task = make_task("feedback-offset", config)
    episodes = generation_episodes(task, config, 0, 3)
    assert len(episodes) == 2
    common = dict(task=task.name, config=yaml.safe_dump(config, sort_keys=True),
                  scenario=SMALL_TILE, terrain_seed=11, terrain_scale=None)
    thetas = [np.zeros(120), np.random.default_rng(1).normal(0, 0.3, 120)]
    results = generation_results(thetas, episodes, common, workers=2)
    for i, theta in enumerate(thetas):
        whole = run_candidate(dict(common, index=i, theta=theta.tolist(), episodes=episodes))
        assert results[i]["episodes"] == whole["episodes"]
        assert results[i]["fitness"] == pytest.approx(whole["fitness"])
        assert results[i]["env_steps"] == whole["env_steps"]
    assert results[0]["episodes"] != results[1]["episodes"]  # the policies differ


# -- evaluation -------------------------------------------------------------------------------

def test_paired_difference_interval_covers_and_separates():
    from tqbot_drake.rl.evaluate import paired_difference
    rng = np.random.default_rng(0)
    base = [dict(forward_m=v) for v in rng.normal(0, 1, 60)]
    same = paired_difference(base, base, "forward_m")
    assert same["mean"] == 0 and same["ci95"] == [0.0, 0.0]
    better = [dict(forward_m=e["forward_m"] + 0.3 + 0.1 * rng.normal()) for e in base]
    d = paired_difference(better, base, "forward_m")
    assert d["ci95"][0] > 0.25 and d["ci95"][1] < 0.35 and d["ahead"] >= 55
    with pytest.raises(ValueError, match="differ in number"):
        paired_difference(better[:3], base, "forward_m")


def test_evaluate_against_the_constant_prior_on_the_same_episodes(tmp_path, small_scenario,
                                                                 command_text):
    from tqbot_drake.rl.es import train_es
    from tqbot_drake.rl.evaluate import evaluate
    out = tmp_path / "es"
    # Trained with the terrain curriculum on (from level 1 of 4): the evaluation must not
    # carry it over (each arm's env would lower its own blocks).
    with_curriculum = ("env: {start_range: 0.5, prior: constant_offsets, curriculum: "
                       "{enabled: true, levels: 4, start_level: 1, promote_forward_m: 0.0}}\n"
                       "es: {population: 3, episodes_per_candidate: 2, episode_s: 0.3}")
    train_es("feedback-offset", out, workers=1, iterations=1,
             config=load_config(data=with_curriculum),
             scenario_yaml=SMALL_TILE, progress=False)
    result = evaluate(out, episodes=2, seed=3, scenario=small_scenario, duration=0.3,
                      baseline="constant")
    for e in result["episodes"]:  # the full blocks in both arms, whatever the training saw
        assert e["policy"]["terrain_scale"] == e["baseline"]["terrain_scale"] == 1.0
    assert result["baseline_arm"].startswith("constant")
    assert "paired net forward" in command_text("evaluate", result, "--policy", str(out))
    c = result["comparison"]
    assert set(c) >= {"forward_m", "distance_m", "falls", "baseline_falls"}
    assert len(c["forward_m"]["ci95"]) == 2
    for e in result["episodes"]:  # the same start, heading and tile in both arms
        assert (e["policy"]["tile"], e["policy"]["heading"]) == (e["baseline"]["tile"],
                                                                  e["baseline"]["heading"])
    # Another stored prior as the constant arm, by name; a name without a file is refused.
    other = evaluate(out, episodes=1, seed=3, scenario=small_scenario, duration=0.3,
                     baseline="constant:trot_rough_all")
    assert other["baseline_arm"] == "constant (trot_rough_all)"
    assert other["episodes"][0]["policy"] == result["episodes"][0]["policy"]
    with pytest.raises(ConfigError, match="no prior file"):
        evaluate(out, episodes=1, seed=3, scenario=small_scenario, duration=0.3,
                 baseline="constant:nothing_here")


def test_evaluation_config_turns_the_curriculum_off_and_unpaired_arms_are_refused():
    from tqbot_drake.rl.evaluate import check_paired, compare_arms, evaluation_config
    trained = load_config(data="env: {curriculum: {enabled: true, levels: 5, start_level: 2}}")
    config = evaluation_config(trained)
    assert config["env"]["curriculum"]["enabled"] is False
    assert trained["env"]["curriculum"]["enabled"] is True  # a copy: the input is kept
    episode = dict(forward_m=0.3, distance_m=1.0, fell=False, tile=[7, 0], terrain_scale=1.0,
                   heading=0.25, command=0.0)
    compare_arms([episode], [dict(episode, forward_m=0.1)])  # the same ground: compared
    check_paired([episode], [dict(episode)])
    with pytest.raises(ValueError, match="episode 0 differs in terrain_scale"):
        compare_arms([episode], [dict(episode, terrain_scale=0.4)])
    with pytest.raises(ValueError, match="differs in tile"):
        check_paired([episode], [dict(episode, tile=[7, 1])])
    with pytest.raises(ValueError, match="1 episodes against 2"):
        check_paired([episode], [episode, episode])


# -- the curriculum ---------------------------------------------------------------------------

def test_terrain_curriculum_raises_and_lowers_the_blocks(small_scenario):
    from tqbot_drake.rl.env import TqbotEnv
    config = load_config(data="env: {episode_s: 0.2, terrain_redraw_episodes: 1, "
                         "curriculum: {enabled: true, levels: 4, start_level: 2, "
                         "promote_forward_m: 0.0}}")
    env = TqbotEnv("feedback-offset", small_scenario, config, terrain_seed=9)
    env.reset(seed=1)
    assert env.tile_scale == pytest.approx(0.5)  # level 2 of 4
    np.testing.assert_allclose(env.terrain.heights,
                               0.5 * block_heights(env.scenario.terrain, env.tile_key))
    while True:
        *_, terminated, truncated, info = env.step(np.zeros(15))
        if terminated or truncated:
            break
    episode = info["episode"]
    expected = 1 if episode["fell"] else (3 if episode["forward_m"] >= 0 else 2)
    assert env.curriculum_level == expected == episode["curriculum_level"]
    env.reset()  # the next tile, at the new level
    assert env.tile_scale == pytest.approx(env.curriculum_level / 4)
    np.testing.assert_allclose(env.terrain.heights, env.tile_scale * block_heights(
        env.scenario.terrain, env.tile_key))


# -- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize("text, field", [
    ("ppo: {algorithm: {learning_rate: -1}}", "ppo.algorithm.learning_rate"),
    ("env: {episode_s: [1, 2]}", "env.episode_s"),
    ("es: {population: 1}", "es.population"),
    ("es: {inputs: {feedback: [tail]}}", "es.inputs.feedback"),
    ("env: {commands: {trot: [0.3, 0.1]}}", "env.commands.trot"),
    ("env: {prior: nothing_here}", "env.prior"),
    ("ppo: {algorithm: {gamma: 1.5}}", "ppo.algorithm.gamma"),
])
def test_bad_learning_configurations_are_one_line_naming_the_field(text, field, tmp_path,
                                                                   capsys):
    from tqbot_drake.cli import main
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["train", "--task", "feedback-offset", "--config", str(path),
                 "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tqbot: error: ") and field in err[0]


def test_a_command_outside_the_trained_range_is_refused(capsys):
    from tqbot_drake.cli import main
    assert main(["walk", "--policy", str(ROOT / "policies/spine_trot"), "--command", "-5",
                 "--duration", "0.1", "--json"]) == 2
    err = capsys.readouterr().err
    assert "outside the spine-trot policy's trained range" in err and "\n" == err[-1]
    assert main(["walk", "--policy", str(ROOT / "policies/feedback_offset"), "--command",
                 "0.1", "--duration", "0.1", "--json"]) == 2
    assert "takes no speed command" in capsys.readouterr().err


def test_walking_a_shipped_policy_needs_no_rsl_rl(tmp_path):
    """`tqbot walk --policy` with rsl-rl (and tensordict, the trainers' other half)
    unimportable: the policy file loads with torch alone."""
    import subprocess
    import sys
    import textwrap
    small = tmp_path / "small.yaml"
    small.write_text(SMALL_TILE)
    code = textwrap.dedent(f"""
        import builtins, sys
        _real = builtins.__import__
        def _guard(name, *args, **kwargs):
            if name.split(".")[0] in ("rsl_rl", "tensordict"):
                raise ModuleNotFoundError(f"No module named {{name!r}} (blocked)", name=name)
            return _real(name, *args, **kwargs)
        builtins.__import__ = _guard
        from tqbot_drake.cli import main
        rc = main(["walk", "--policy", {str(ROOT / "policies/feedback_offset")!r},
                   "--terrain", "rough", "--duration", "0.3", "--scenario", {str(small)!r},
                   "--json"])
        print("LOADED", sorted(m for m in sys.modules if m.split(".")[0] in
                                ("rsl_rl", "tensordict")))
        sys.exit(rc)
    """)
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads(result.stdout.splitlines()[0])["duration_s"] > 0
    assert result.stdout.strip().splitlines()[-1] == "LOADED []"


def test_ppo_actor_with_a_prior_starts_at_exactly_zero():
    """PPO gets the prior too: its actor's last layer zeroed, the learned part of the action
    is 0 for any observation (iteration 0 acts as the prior), whatever the normaliser does."""
    pytest.importorskip("rsl_rl")
    from tqbot_drake.rl.env import PRIVILEGED_SIZE
    from tqbot_drake.rl.envgroup import build_model, make_models_cfg
    from tqbot_drake.rl.policy import actor_observation_size
    from tqbot_drake.rl.training import zero_last_layer
    config = load_config(data="env: {prior: constant_offsets}")
    task = make_task("feedback-offset", config)
    sizes = {"policy": actor_observation_size(task), "privileged": PRIVILEGED_SIZE}
    model = build_model(make_models_cfg(config), "actor", sizes, task.num_actions)
    module = model.as_jit().eval()
    x = torch.randn(5, sizes["policy"]) * 3
    assert module(x).abs().max() > 0  # a fresh actor's mean is not zero
    zero_last_layer(model, task.num_actions)
    assert torch.equal(model.as_jit().eval()(x), torch.zeros(5, task.num_actions))


def test_which_shipped_policies_read_the_imu():
    """`policy_reads_imu` (what a controller on hardware checks against the bridge's
    imu_valid): a linear policy reads the IMU only through attitude or body-rate features; a
    network reads its whole observation."""
    from tqbot_drake.rl.policy import load_policy_file, policy_reads_imu
    reads = {name: policy_reads_imu(load_policy_file(ROOT / "policies" / name)[1])
             for name in ("feedback_full", "feedback_all", "spine_walk",
                          "tried/feedback_amplitude_ppo")}
    assert reads == {"feedback_full": True, "feedback_all": False, "spine_walk": False,
                     "tried/feedback_amplitude_ppo": True}
