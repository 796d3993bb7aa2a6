"""The sample-efficient learner beside PPO: CMA-ES over a small linear policy on the prior.

What learns here is a residual on the prior (`Task.prior_action`): a linear map of a few
normalised measured features to the learned action,

    a = clip(prior + W f + b, -1, 1),   f = (o[index] - center) · scale,

where ``o`` is the actor's observation (`tqbot_drake.rl.policy.actor_observation`) and the
feature groups are the configuration's (``es.inputs``: IMU attitude and rates, the gait's phase
as cos/sin, ...). θ = (W, b) starts at zero — generation 0 is the prior — or, with
``init_from`` (``tqbot train --init-from``), at another linear policy's map (`warm_start`: a
run continued as another task, or under another configuration), and pycma's CMA-ES
(separable by default: ``es.diagonal``) searches it (Mania et al. 2018 and Iscen et al. 2019
train such policies in hundreds of rollouts; PPO's [512, 256, 128] actor has 10⁵ weights).

A generation: the optimiser proposes ``es.population`` candidates; each runs
``es.episodes_per_candidate`` episodes of ``es.episode_s``, one cell (a worker process, or a
Ray task) per candidate and episode, so the cells balance over the workers — the **same**
episodes for every candidate of the generation (one tile drawn for the generation, the same
starts, headings and commands), so candidates differ by their policy, not their luck. The
distribution's mean runs the same episodes too: its fitness is the learning curve, and it is
the policy the run exports. Fitness (``es.fitness``): ``forward`` (net forward displacement in
the start heading, minus ``es.fall_penalty_m`` per fall), ``tracking`` (minus the mean
|achieved − commanded speed| over the command range, minus the penalty per fall) or
``reward`` (the env's episode reward, PPO's objective).

After every generation the run folder gets ``es_state.pkl`` (the optimiser, the curriculum
level, the generator's state; written atomically: a killed run resumes from the last finished
generation with ``resume=True``), ``history.json`` and ``policy.pt`` — the mean as an exported
policy, loaded by everything that loads a PPO run's (`load_policy_system`).
"""

import contextlib
import json
import os
import pickle
import time
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from tqbot_drake.atomic import write_text_atomic
from tqbot_drake.cells import ray_session, run_cells, worker_pool
from tqbot_drake.cpg import NUM_OUTPUTS
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.policy import (
    POLICY_FILE,
    actor_observation_size,
    load_policy_file,
    observation_layout,
    save_policy_file,
)
from tqbot_drake.rl.tasks import ALL_FAMILIES, ConfigError, make_task, run_configuration
from tqbot_drake.scenario import load_scenario

STATE_FILE = "es_state.pkl"
# Normalisation of each feature group: f = (o − center) · scale, so a unit feature is a
# typical excursion (assumed, from the trot's measured ranges: joint offsets ~0.3 rad, joint
# rates ~5 rad/s, body tilt ~0.1 rad, body rates ~1 rad/s; phases are cos/sin already).
FEATURE_SCALE = dict(joint_positions=1 / 0.3, joint_velocities=1 / 5.0, attitude=1 / 0.1,
                     angular_velocity=1.0, hip_phase=1.0, gait_phase=1.0, stance_weight=1.0,
                     foot_contact=1.0)
ES_TERRAIN_SEED = 7 * 10 ** 8  # ES tiles: neither PPO's (1000·seed + i), the constant search's
                               # (5e8) nor evaluation's (1e9 + seed)


# -- the policy ---------------------------------------------------------------------------------

class FeatureSpec:
    """Which observation entries the linear policy reads, and their normalisation."""

    def __init__(self, task, config):
        groups = config["es"]["inputs"][task.kind]
        layout = observation_layout(task)
        index, center, scale, names = [], [], [], []
        for group in groups:
            entries = np.arange(actor_observation_size(task))[layout[group]]
            if group == "command":
                if task.command_range is None:
                    raise ConfigError(f"es.inputs.{task.kind}: the {task.name} task has no "
                                      "command")
                low, high = task.command_range
                c, s = 0.5 * (low + high), 2.0 / max(high - low, 1e-9)
            else:
                c, s = 0.0, FEATURE_SCALE[group]
            index += entries.tolist()
            center += [c] * len(entries)
            scale += [s] * len(entries)
            names += [f"{group}[{k}]" for k in range(len(entries))]
        if not index:
            raise ConfigError(f"es.inputs.{task.kind} is empty: the policy would see nothing "
                              "(a constant residual needs no learner: use env.prior)")
        self.index = np.array(index, dtype=np.int64)
        self.center = np.array(center)
        self.scale = np.array(scale)
        self.names = names
        self.num_actions = task.num_actions

    @property
    def num_features(self) -> int:
        return len(self.index)

    @property
    def num_parameters(self) -> int:
        return self.num_actions * (self.num_features + 1)

    def unpack(self, theta):
        """(W (n_a, n_f), b (n_a,)) from the flat parameter vector."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (self.num_parameters,):
            raise ValueError(f"{theta.shape} parameters, the policy has {self.num_parameters}")
        n_f = self.num_features
        W = theta[:self.num_actions * n_f].reshape(self.num_actions, n_f)
        return W, theta[self.num_actions * n_f:]


class LinearActor:
    """observation → W f + b in numpy (the training cells' actor; `torch_module` is the same
    map for the exported file)."""

    def __init__(self, spec: FeatureSpec, theta=None):
        self.spec = spec
        self.set(np.zeros(spec.num_parameters) if theta is None else theta)

    def set(self, theta) -> None:
        self.W, self.b = self.spec.unpack(theta)

    def features(self, observation) -> np.ndarray:
        o = np.asarray(observation, dtype=float)
        return (o[self.spec.index] - self.spec.center) * self.spec.scale

    def __call__(self, observation) -> np.ndarray:
        return self.W @ self.features(observation) + self.b

    def torch_module(self):
        """The same map as a torch module (float32), for `save_policy_file`."""
        # Deferred: torch (the optional [rl] extras).
        import torch

        class LinearPolicy(torch.nn.Module):
            """a = W ((o[index] − center) · scale) + b: the learned part of the action."""

            def __init__(self, index, center, scale, W, b):
                super().__init__()
                self.register_buffer("index", torch.as_tensor(index, dtype=torch.long))
                self.register_buffer("center", torch.as_tensor(center, dtype=torch.float32))
                self.register_buffer("scale", torch.as_tensor(scale, dtype=torch.float32))
                self.register_buffer("weight", torch.as_tensor(W, dtype=torch.float32))
                self.register_buffer("bias", torch.as_tensor(b, dtype=torch.float32))

            def forward(self, x: torch.Tensor) -> torch.Tensor:
                f = (torch.index_select(x, 1, self.index) - self.center) * self.scale
                return f @ self.weight.t() + self.bias

        s = self.spec
        return LinearPolicy(s.index, s.center, s.scale, self.W, self.b)


# -- one candidate: a cell ------------------------------------------------------------------------

_ENVS = {}  # per worker process: (task, config text, scenario, terrain seed) → (env, actor)


def _env(cell):
    # Deferred: gymnasium (the optional [rl] extras).
    key = (cell["task"], cell["config"], cell.get("scenario"), cell["terrain_seed"])
    if key not in _ENVS:
        config = yaml.safe_load(cell["config"])
        config["env"]["episode_s"] = float(config["es"]["episode_s"])
        task = make_task(cell["task"], config)
        actor = LinearActor(FeatureSpec(task, config))
        scenario = load_scenario(data=cell["scenario"]) if cell.get("scenario") else None
        env = make_env(task=cell["task"], scenario=scenario, config=config,
                       terrain_seed=cell["terrain_seed"], actor=actor)
        _ENVS[key] = (env, actor)
    return _ENVS[key]


def episode_fitness(episode, fitness: str, fall_penalty: float, command_range) -> float:
    """One episode's fitness (module docstring)."""
    penalty = fall_penalty if episode["fell"] else 0.0
    if fitness == "forward":
        return float(episode["forward_m"]) - penalty
    if fitness == "tracking":
        low, high = command_range
        return -abs(episode["mean_speed_mps"] - episode["command"]) / max(high - low, 1e-9) \
            - penalty
    return float(episode["reward"])


def run_candidate(cell) -> dict:
    """Runs one candidate's episodes (a cell: plain data); returns its fitness and episodes."""
    # Deferred: torch (the optional [rl] extras).
    import torch
    torch.set_num_threads(1)
    env, actor = _env(cell)
    actor.set(cell["theta"])
    config = yaml.safe_load(cell["config"])
    fitness_kind = config["es"]["fitness"][env.task.kind]
    penalty = float(config["es"]["fall_penalty_m"])
    episodes, steps = [], 0
    for spec in cell["episodes"]:
        options = dict(tile_seed=spec["tile_seed"], terrain_scale=cell.get("terrain_scale"))
        if spec.get("command") is not None:
            options["command"] = spec["command"]
        env.reset(seed=spec["seed"], options=options)
        while True:
            _, _, terminated, truncated, info = env.step(None)
            if terminated or truncated:
                e = info["episode"]
                steps += e["steps"]
                episodes.append({k: e[k] for k in (
                    "steps", "duration_s", "reward", "distance_m", "forward_m",
                    "mean_speed_mps", "fell", "command", "stability_value")})
                break
    scores = [episode_fitness(e, fitness_kind, penalty, env.task.command_range)
              for e in episodes]
    return dict(index=cell["index"], episode=cell.get("episode"),
                fitness=float(np.mean(scores)), env_steps=steps, episodes=episodes)


def generation_results(thetas, episodes, common: dict, **run) -> dict:
    """Every candidate θ of ``thetas`` on every episode of ``episodes``: {i: the candidate's
    row (fitness = mean over its episodes, env_steps, episodes in order)}. One cell per
    (candidate, episode), so a generation's cells balance over the workers whatever the
    population (with one cell per candidate, 9 cells on 2 workers take 5 rounds: 1.8x at best);
    ``run``: `run_cells`' workers, backend, address, pool."""
    cells = [dict(common, index=i, episode=j, theta=[float(v) for v in theta],
                  episodes=[episode])
             for i, theta in enumerate(thetas) for j, episode in enumerate(episodes)]
    rows = {}
    run_cells(run_candidate, cells, on_result=lambda row: rows.__setitem__(
        (row["index"], row["episode"]), row), **run)
    results = {}
    for i in range(len(thetas)):
        parts = [rows[(i, j)] for j in range(len(episodes))]
        results[i] = dict(index=i, fitness=float(np.mean([r["fitness"] for r in parts])),
                          env_steps=sum(r["env_steps"] for r in parts),
                          episodes=[e for r in parts for e in r["episodes"]])
    return results


def fitness_noise(results, population: int, config, task) -> dict:
    """How noisy a generation's fitnesses are, against how much its candidates differ:

    * ``episode_fitness_sd``: the spread of one candidate's fitness over the generation's
      episodes (mean over candidates of the standard deviation of its per-episode scores);
    * ``paired_fitness_se``: the standard error of a candidate's fitness relative to the
      distribution's mean on the same episodes (common random numbers: the episodes' own
      difficulty cancels), mean over candidates;
    * ``candidate_fitness_sd``: the spread between the candidates' fitnesses;
    * ``fitness_snr``: candidate_fitness_sd / paired_fitness_se — above 1, the ranking the
      optimizer sees is more the policies' than the episodes' (issue 29: "fitness noise below
      the improvement sought")."""
    kind = config["es"]["fitness"][task.kind]
    penalty = float(config["es"]["fall_penalty_m"])

    def scores(row):
        return np.array([episode_fitness(e, kind, penalty, task.command_range)
                         for e in row["episodes"]])
    mean = scores(results[population])
    per = [scores(results[i]) for i in range(population)]
    k = len(mean)
    within = float(np.mean([s.std(ddof=1) for s in per])) if k > 1 else float("nan")
    paired = (float(np.mean([(s - mean).std(ddof=1) / np.sqrt(k) for s in per])) if k > 1
              else float("nan"))
    between = float(np.std([s.mean() for s in per], ddof=1))
    return dict(episode_fitness_sd=within, paired_fitness_se=paired,
                candidate_fitness_sd=between,
                fitness_snr=between / paired if paired and np.isfinite(paired) else None)


def generation_episodes(task, config, seed: int, generation: int) -> list[dict]:
    """The episodes every candidate of a generation runs: one tile for the generation, seeded
    starts and headings, and (spine task) commands stratified over the range, its two ends
    included."""
    k = int(config["es"]["episodes_per_candidate"])
    rng = np.random.default_rng([int(seed), int(generation), 0xE5])
    tile = int(rng.integers(2 ** 62))
    commands = [None] * k
    if task.command_range is not None:
        low, high = task.command_range
        commands = (low + (high - low) * (np.arange(k) + rng.uniform(0, 1, k)) / k).tolist()
        if k >= 2:  # the range's ends, where a policy linear in the command is most extreme
            commands[0], commands[-1] = float(low), float(high)  # (a trot run fell at 0.03)
    return [dict(seed=int(rng.integers(2 ** 31)), tile_seed=tile, command=c) for c in commands]


# -- the run --------------------------------------------------------------------------------------

def warm_start(task, spec: FeatureSpec, config, folder) -> np.ndarray:
    """θ₀ for `train_es`'s ``init_from``: the learned map of the linear policy in ``folder``
    (an ES run folder or its ``policy.pt``), as this task's parameters, so that generation 0's mean
    commands the same feedback as that policy on the same measurements.

    A linear policy's feedback, in the feedback space (`Task.feedback_map` M, the prior p in
    action units, the held part h), is M (p + W f + b) + h. Here θ₀ = (W₀, b₀) solves
    M W₀ = M_d W_d on the donor's features (zero columns for features it did not read) and
    M (p + b₀) + h = M_d (p_d + b_d) + h_d — e.g. a ``feedback-swing`` reflex (24 swing actions,
    the prior's 45 held) continued as ``feedback-full`` (the 45 acted on from the prior, the 24
    from the reflex). Refused, naming what: a donor that is not an ES policy, one that reads a
    feature this policy does not (or normalises it otherwise), or one whose feedback lands
    where this task has no action."""
    module, info = load_policy_file(folder)
    if info.get("learner") != "es":
        raise ConfigError(f"--init-from {folder}: a {info.get('learner', 'ppo')} "
                          "policy, not a linear (ES) one")
    donor_config = info["config"]
    donor = make_task(info["task"], donor_config)
    W_d = module.weight.detach().double().numpy()
    b_d = module.bias.detach().double().numpy()
    center_d = module.center.detach().double().numpy()
    scale_d = module.scale.detach().double().numpy()
    names = {name: i for i, name in enumerate(spec.names)}
    columns = []
    for j, name in enumerate(info["features"]):
        if name not in names:
            raise ConfigError(f"--init-from {folder} reads {name}, which es.inputs."
                              f"{task.kind} = {config['es']['inputs'][task.kind]} does not")
        i = names[name]
        if not (np.isclose(spec.center[i], center_d[j], atol=1e-6)
                and np.isclose(spec.scale[i], scale_d[j], rtol=1e-6)):
            raise ConfigError(f"--init-from {folder} normalises {name} otherwise "
                              "(another command range?)")
        columns.append(i)
    M, M_d = task.feedback_map(config), donor.feedback_map(donor_config)
    target_W = np.zeros((M.shape[0], spec.num_features))
    target_W[:, columns] = M_d @ W_d
    target_b = (M_d @ (donor.prior_action(donor_config) + b_d) + donor.held_feedback(donor_config)
                - task.held_feedback(config))
    pinv = np.linalg.pinv(M)
    W0 = pinv @ target_W
    b0 = pinv @ target_b - task.prior_action(config)
    residual = np.abs(M @ W0 - target_W).max(axis=1) + np.abs(
        M @ (task.prior_action(config) + b0) - target_b)
    lost = np.flatnonzero(residual > 1e-9)
    if lost.size:
        where = [f"{ALL_FAMILIES[k // NUM_OUTPUTS]}[{k % NUM_OUTPUTS}]" for k in lost]
        raise ConfigError(f"--init-from {folder} ({info['task']}) sets feedback the "
                          f"{task.name} task does not act on ({', '.join(where)})")
    return np.concatenate([W0.ravel(), b0])


def _make_optimizer(n: int, es_cfg: dict, seed: int, x0=None):
    # Deferred: cma (the optional [rl] extras).
    import cma
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    return cma.CMAEvolutionStrategy(x0, float(es_cfg["sigma0"]), {
        "popsize": int(es_cfg["population"]), "seed": int(seed) + 1,
        "CMA_diagonal": bool(es_cfg["diagonal"]), "verbose": -9})


def _write_state(out: Path, state: dict) -> None:
    tmp = out / f".{STATE_FILE}.tmp"
    tmp.write_bytes(pickle.dumps(state))
    os.replace(tmp, out / STATE_FILE)


def export_mean(out: Path, task, config, spec, theta, generation: int, env_steps: int) -> None:
    """``policy.pt`` of the distribution's mean."""
    metadata = dict(task=task.name, config=config, num_actions=task.num_actions,
                    observation_size=actor_observation_size(task), learner="es",
                    iteration=int(generation), env_steps=int(env_steps),
                    features=spec.names)
    save_policy_file(LinearActor(spec, theta).torch_module(), out / POLICY_FILE, metadata)


def train_es(task: str, out, *, workers: int = 1, iterations: int = 10, config: dict | None = None,
             config_path: str | None = None, resume: bool = False, backend: str = "local",
             address: str | None = None, seed: int = 0, scenario_yaml: str | None = None,
             progress: bool = True, max_wall_s: float | None = None,
             init_from: str | Path | None = None) -> dict:
    """Runs `iterations` more generations of CMA-ES on `task` (module docstring); returns the
    summary dict (the keys of PPO's `train`). `init_from` (an ES run folder or policy file,
    of this or another feedback task) starts a new run whose generation-0 mean is that
    policy's map (`warm_start`), under this run's own configuration (its ``es.sigma0``, a
    fresh covariance); recorded in ``config.yaml`` (``init_from``: the source, its task,
    generation and env steps)."""

    out = Path(out)
    saved = out / "config.yaml"
    if init_from is not None and resume:
        raise ConfigError("--init-from starts a new run; --resume continues one: pass one")
    config, run = run_configuration(task, out, config, config_path, resume, STATE_FILE)
    state = None
    if run is not None:
        seed, scenario_yaml = run["seed"], run["scenario"]
        state = pickle.loads((out / STATE_FILE).read_bytes())
    if iterations < 0:
        raise ConfigError(f"iterations must not be negative, got {iterations}")
    task_spec = make_task(task, config)
    spec = FeatureSpec(task_spec, config)
    es_cfg = config["es"]
    curriculum = config["env"]["curriculum"]
    if state is None:
        # the warm start is checked before the run folder is made
        x0 = warm_start(task_spec, spec, config, init_from) if init_from is not None else None
        out.mkdir(parents=True, exist_ok=True)
        record = dict(task=task, seed=seed, envs=int(es_cfg["population"]),
                      scenario=scenario_yaml, algorithm="es", config=config)
        if x0 is not None:
            _, info = load_policy_file(init_from)
            record["init_from"] = dict(checkpoint=str(init_from), task=info["task"],
                                       iteration=info.get("iteration"),
                                       env_steps=info.get("env_steps"))
        write_text_atomic(saved, yaml.safe_dump(record, sort_keys=False))
        state = dict(optimizer=_make_optimizer(spec.num_parameters, es_cfg, seed, x0),
                     generation=0, level=int(curriculum["start_level"]))
        _write_state(out, state)  # a run killed in its first generation resumes from here
    history_path = out / "history.json"
    history = json.loads(history_path.read_text()) if history_path.exists() else []
    history = [h for h in history if h["iteration"] < state["generation"]]
    config_text = yaml.safe_dump(config, sort_keys=True)
    optimizer = state["optimizer"]
    started = time.perf_counter()
    terrain_seed = ES_TERRAIN_SEED + 1000 * int(seed)
    pool = worker_pool(workers) if backend == "local" else None
    session = ray_session(workers, address) if backend == "ray" else contextlib.nullcontext()
    session.__enter__()
    bar = tqdm(range(state["generation"], state["generation"] + iterations), desc=task,
               unit="gen", disable=not progress)
    try:
        for generation in bar:
            t0 = time.perf_counter()
            candidates = optimizer.ask()
            episodes = generation_episodes(task_spec, config, seed, generation)
            scale = (state["level"] / int(curriculum["levels"])
                     if curriculum["enabled"] and task_spec.terrain == "rough" else None)
            thetas = [*candidates, optimizer.mean]
            results = generation_results(thetas, episodes, dict(
                task=task, config=config_text, scenario=scenario_yaml,
                terrain_seed=terrain_seed, terrain_scale=scale), workers=workers,
                backend=backend, address=address, pool=pool)
            fitness = [results[i]["fitness"] for i in range(len(candidates))]
            optimizer.tell(candidates, [-f for f in fitness])  # pycma minimises
            mean_result = results[len(candidates)]
            mean_falls = sum(e["fell"] for e in mean_result["episodes"])
            if scale is not None:  # the curriculum follows the policy the run exports
                if mean_falls == 0:
                    state["level"] = min(int(curriculum["levels"]), state["level"] + 1)
                elif mean_falls > len(episodes) / 2:
                    state["level"] = max(0, state["level"] - 1)
            wall = time.perf_counter() - t0
            steps = sum(r["env_steps"] for r in results.values())
            previous = history[-1] if history else dict(env_steps=0, wall_s=0.0)
            record = dict(
                iteration=generation, env_steps=previous["env_steps"] + steps,
                wall_s=previous["wall_s"] + wall,
                mean_reward=mean_result["fitness"],  # the exported policy's fitness
                mean_episode_length=float(np.mean([e["steps"] for e in
                                                   mean_result["episodes"]])),
                steps_per_s=steps / wall, population_mean_fitness=float(np.mean(fitness)),
                best_fitness=float(np.max(fitness)), sigma=float(optimizer.sigma),
                mean_falls=int(mean_falls),
                mean_forward_m=float(np.mean([e["forward_m"] for e in mean_result["episodes"]])),
                terrain_scale=scale, curriculum_level=state["level"] if scale is not None
                else None)
            record.update(fitness_noise(results, len(candidates), config, task_spec))
            history.append(record)
            state["generation"] = generation + 1
            _write_state(out, state)
            write_text_atomic(history_path, json.dumps(history) + "\n")
            export_mean(out, task_spec, config, spec, optimizer.mean, generation,
                        record["env_steps"])
            bar.set_postfix(fitness=f"{record['mean_reward']:.3f}",
                            steps_s=f"{record['steps_per_s']:.0f}")
            if max_wall_s is not None and time.perf_counter() - started > max_wall_s:
                break
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
        session.__exit__(None, None, None)
    last = history[-1] if history else {}
    summary = dict(task=task, algorithm="es", iterations=len(history),
                   last_iteration=state["generation"] - 1, env_steps=last.get("env_steps", 0),
                   wall_time_s=last.get("wall_s", 0.0),
                   session_wall_s=time.perf_counter() - started,
                   final_mean_reward=last.get("mean_reward"),
                   checkpoint=str(out / STATE_FILE), policy=str(out / POLICY_FILE),
                   parameters=spec.num_parameters)
    write_text_atomic(out / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary


__all__ = ["train_es", "run_candidate", "generation_results", "LinearActor", "FeatureSpec",
           "generation_episodes", "episode_fitness", "export_mean", "STATE_FILE", "fitness_noise",
           "ES_TERRAIN_SEED", "FEATURE_SCALE", "warm_start"]
