"""Learning benchmarks for `tqbot bench` (ratios measured in one run, interleaved)."""

import copy
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from tqbot_drake.cells import worker_pool
from tqbot_drake.rl.env import PRIVILEGED_SIZE, TqbotEnv
from tqbot_drake.rl.envgroup import build_model, make_models_cfg
from tqbot_drake.rl.es import FeatureSpec, generation_episodes, generation_results
from tqbot_drake.rl.policy import TorchActor, actor_observation_size
from tqbot_drake.rl.tasks import load_config, make_task


def _env_steps(env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    zero = np.zeros(env.task.num_actions)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(zero)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - start


def _bare(env, steps: int, seed: int) -> float:
    env.reset(seed=seed)
    start = time.perf_counter()
    env.simulator.AdvanceTo(steps * env.dt)
    return time.perf_counter() - start


def bench_env(scenario, steps: int = 100, repeats: int = 3) -> dict:
    """``rl_env_steps_per_s`` (one feedback-offset env on its rough tile, one core) and
    ``rl_env_overhead_ratio`` (the env's wall time per simulated second over the same walking
    diagram advanced bare, trot on flat ground so neither arm falls)."""
    # Deferred: gymnasium (the optional [rl] extras); pydrake (not on the robot's computer).
    rough = TqbotEnv("feedback-offset", scenario)
    rough_walls = [_env_steps(rough, steps, k) for k in range(repeats)]
    flat = TqbotEnv("feedback-offset", scenario, terrain="flat")
    env_walls, bare_walls = [], []
    for k in range(repeats):
        env_walls.append(_env_steps(flat, steps, k))
        bare_walls.append(_bare(flat, steps, k))
    return dict(rl_env_steps_per_s=steps / float(np.median(rough_walls)),
                rl_env_flat_steps_per_s=steps / float(np.median(env_walls)),
                rl_env_overhead_ratio=float(np.median(env_walls) / np.median(bare_walls)))


def bench_vector(steps: int = 100, envs: int = 2, repeats: int = 3) -> dict:
    """``rl_vector_scaling``: `LocalVecEnv` throughput with 2 worker processes over 1, the same
    `envs` flat trot envs either way; both vectors are built first (build time excluded) and
    timed in turn, `repeats` times, medians compared."""
    # Deferred: torch (the optional [rl] extras).
    import torch

    # Deferred: rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import LocalVecEnv
    config = load_config()
    vectors = {w: LocalVecEnv("feedback-offset", config, envs, w, terrain="flat")
               for w in (1, 2)}
    walls = {w: [] for w in vectors}
    zero = torch.zeros(envs, vectors[1].num_actions)
    try:
        for _ in range(repeats):
            for workers, vec in vectors.items():
                start = time.perf_counter()
                for _ in range(steps):
                    vec.step(zero)
                walls[workers].append(time.perf_counter() - start)
    finally:
        for vec in vectors.values():
            vec.close()
    rates = {w: steps * envs / float(np.median(walls[w])) for w in walls}
    return dict(rl_vector_steps_per_s_1_worker=rates[1], rl_vector_steps_per_s_2_workers=rates[2],
                rl_vector_scaling=rates[2] / rates[1])


def bench_policy_tick(calls: int = 2000) -> dict:
    """``policy_tick_us``: one inference of the [512, 256, 128] actor (feedback-all: 45
    actions), as the `PolicySystem` runs it (`TorchActor`: one thread, no grad)."""

    # Deferred: gymnasium, rsl_rl (the optional [rl] extras); pydrake (not on the robot's computer).
    from tqbot_drake.rl.training import export_actor
    config = load_config()
    task = make_task("feedback-all", config)
    sizes = {"policy": actor_observation_size(task), "privileged": PRIVILEGED_SIZE}
    model = build_model(make_models_cfg(config), "actor", sizes, task.num_actions)
    with tempfile.TemporaryDirectory() as folder:  # the exported file, as deployment loads it
        path = Path(folder) / "policy.pt"
        export_actor(model, path, dict(task=task.name, config=config, observation_sizes=sizes,
                                       num_actions=task.num_actions), 0, 0)
        actor = TorchActor(path)
    observation = np.random.default_rng(0).standard_normal(sizes["policy"])
    for _ in range(100):
        actor(observation)
    start = time.perf_counter()
    for _ in range(calls):
        actor(observation)
    return dict(policy_tick_us=(time.perf_counter() - start) / calls * 1e6)


STEPS_PER_S = (1000, 600, 500, 300)  # the plant steps `tqbot step-check` compares


def bench_env_steps(scenario, steps: int = 100, repeats: int = 3,
                    steps_per_s=STEPS_PER_S) -> dict:
    """``rl_env_steps_per_s_at``: one feedback-offset env on its rough tile (one core) at
    each plant step 1/n s, interleaved, medians; the robot trots without feedback, falls and
    starts again as in training."""
    envs = {}
    for n in steps_per_s:
        s = copy.deepcopy(scenario)
        s.rates.plant_time_step = s.plant.time_step = 1.0 / n
        envs[n] = TqbotEnv("feedback-offset", s)
    walls = {n: [] for n in envs}
    for k in range(repeats):
        for n, env in envs.items():
            walls[n].append(_env_steps(env, steps, k))
    return dict(rl_env_steps_per_s_at={f"1/{n} s": steps / float(np.median(w))
                                       for n, w in walls.items()})


def bench_es_generation(scenario, population: int = 8, episodes: int = 2,
                        episode_s: float = 1.0, repeats: int = 3) -> dict:
    """``es_generation_scaling``: one ES generation of feedback-offset (``population``
    candidates and the mean, ``episodes`` episodes of ``episode_s`` each: the learner's cells,
    one per candidate and episode, `generation_results`) on 2 worker processes over 1.

    Both pools are up for the whole benchmark and each runs the generation once untimed (its
    workers build their envs and compile); then ``repeats`` timings each, interleaved (1, 2,
    1, 2, …) so the machine's drift hits both alike. The figure is the ratio of the medians;
    ``es_generation_scaling_spread`` is the range of the per-repeat ratios (pair k: 1-worker
    timing k over 2-worker timing k). Two workers can give at most 2.0 on the same cells: a
    single timing per pool once read 2.67 here (11.44 s against 4.28 s)."""
    config = load_config(data=f"es: {{population: {population}, episodes_per_candidate: "
                              f"{episodes}, episode_s: {episode_s}}}")
    task = make_task("feedback-offset", config)
    n = FeatureSpec(task, config).num_parameters
    rng = np.random.default_rng(0)
    generation = generation_episodes(task, config, 0, 0)
    t = scenario.terrain  # the workers build their scenario from this (Drake objects do not
    scenario_yaml = yaml.safe_dump(dict(  # cross processes): the step and the tile
        rates=dict(plant_time_step=float(scenario.rates.plant_time_step)),
        terrain=dict(tile_size=float(t.tile_size), blocks_per_side=int(t.blocks_per_side),
                     height_range=float(t.height_range))))
    common = dict(task=task.name, config=yaml.safe_dump(config, sort_keys=True),
                  scenario=scenario_yaml, terrain_seed=12345, terrain_scale=None)
    thetas = [0.1 * rng.standard_normal(n) for _ in range(population + 1)]
    walls = {1: [], 2: []}
    with worker_pool(1) as one, worker_pool(2) as two:
        pools = {1: one, 2: two}
        for workers, pool in pools.items():  # warm-up: env builds, first calls
            generation_results(thetas, generation, common, workers=workers, pool=pool)
        for _ in range(repeats):
            for workers, pool in pools.items():
                start = time.perf_counter()
                generation_results(thetas, generation, common, workers=workers, pool=pool)
                walls[workers].append(time.perf_counter() - start)
    ratios = np.array(walls[1]) / np.array(walls[2])
    return dict(es_generation_s_1_worker=float(np.median(walls[1])),
                es_generation_s_2_workers=float(np.median(walls[2])),
                es_generation_scaling=float(np.median(walls[1]) / np.median(walls[2])),
                es_generation_scaling_spread=[float(ratios.min()), float(ratios.max())],
                es_generation_repeats=int(repeats))


def run_rl_benchmarks(scenario, repeats: int = 3, duration: float = 2.0) -> dict:
    """Every learning benchmark; the env timings run `duration` simulated seconds (50 policy
    steps a second, at least 10)."""
    steps = max(10, int(round(duration * 50)))
    results = bench_policy_tick()
    results.update(bench_env(scenario, steps=steps, repeats=repeats))
    results.update(bench_env_steps(scenario, steps=steps, repeats=repeats))
    results.update(bench_vector(steps=steps, repeats=repeats))
    # 2 episodes of duration/2 per candidate: a candidate simulates `duration` in all.
    results.update(bench_es_generation(scenario, episodes=2, episode_s=duration / 2,
                                       repeats=repeats))
    return results


__all__ = ["run_rl_benchmarks", "bench_env", "bench_env_steps", "bench_vector",
           "bench_es_generation", "bench_policy_tick", "STEPS_PER_S"]
