"""Learning benchmarks for `tqbot bench` (ratios measured in one run, interleaved)."""

import copy
import cProfile
import importlib.util
import multiprocessing
import pstats
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml
from pydrake.systems.analysis import Simulator

from tqbot_drake.cells import worker_pool
from tqbot_drake.fast_loop import FastWalker, event_times
from tqbot_drake.mujoco_model import MujocoStepper, make_mujoco_robot
from tqbot_drake.rl.env import PRIVILEGED_SIZE, TqbotEnv
from tqbot_drake.rl.envgroup import build_model, make_models_cfg
from tqbot_drake.rl.es import FeatureSpec, generation_episodes, generation_results
from tqbot_drake.rl.fast_env import make_env
from tqbot_drake.rl.policy import TorchActor, actor_observation_size
from tqbot_drake.rl.tasks import load_config, make_task
from tqbot_drake.scenario import load_scenario
from tqbot_drake.station import standing_command
from tqbot_drake.walking import gait_schedule, standing_bare, time_simulation, walking_replay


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


# Where each profiled Python function's time goes (module, function name) → part.
_PARTS = {
    ("cpg.py", "_Update"): "controller", ("cpg.py", "CalcSetpoints"): "controller",
    ("cpg.py", "CalcStanceWeight"): "controller", ("cpg.py", "CalcPhases"): "controller",
    ("spine_statics.py", "_update"): "controller",
    ("controller.py", "CalcRollPitchYaw"): "controller",
    ("actuators.py", "CalcOutput"): "station", ("actuators.py", "_calc"): "station",
    ("imu.py", "_Sample"): "station", ("foot_contact.py", "_calc"): "station",
    ("cables.py", "_CalcGeneralizedForces"): "wires", ("cables.py", "_calc_joints"): "wires",
    ("walking.py", "_record"): "loggers",
    ("policy.py", "_update"): "policy",
    ("env.py", "_observe"): "observation_reward", ("rewards.py", "step_reward"):
    "observation_reward",
}


def _profile_parts(function) -> tuple[float, dict]:
    """(wall [s], {part: inclusive seconds}) of ``function()`` under cProfile: each Python
    function of `_PARTS` counted with what it calls (cumulative time), the rest left to the
    caller to attribute (C++ physics, the simulator's own event handling)."""
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    function()
    profile.disable()
    wall = time.perf_counter() - start
    parts = {}
    for (filename, _, name), (_, _, _, cumulative, _) in pstats.Stats(profile).stats.items():
        part = _PARTS.get((Path(filename).name, name))
        if part is not None:
            parts[part] = parts.get(part, 0.0) + cumulative
    return wall, parts


def profile_env_step(scenario, steps: int = 250) -> dict:
    """Where one learning-env step's time goes (Drake, the walking Diagram with the
    PolicySystem, the rough trot without feedback), in ms per 20 ms of simulated time (one
    policy step): ``physics`` (the station replaying the same walk's commands without its
    Python systems: the plant's contact solve and integration), ``wires`` (the cable forces'
    Python call every plant step), ``station`` (command validator, IMU, foot contact),
    ``controller`` (CPG, internal feedback, spine statics, attitude), ``policy`` (the
    PolicySystem's latch and observation), ``observation_reward`` (the env's own measurements
    and reward terms), and ``simulator_events`` (the rest: the simulator's event handling and
    the C++ systems' calls). cProfile adds a few µs per profiled call: the Python parts are
    upper bounds, measured in one run."""
    env = TqbotEnv("feedback-offset", scenario)
    zero = np.zeros(env.task.num_actions)

    def run():
        env.reset(seed=0)
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(zero)
            if terminated or truncated:
                env.reset()
    run()  # warm: first calls, compilation
    wall, parts = _profile_parts(run)
    # The physics floor: the station alone replaying the same period's commands (its own
    # Python systems profiled and taken out).
    duration = steps * env.dt
    replay, prepare = walking_replay(scenario, duration)

    def replay_run():
        simulator = Simulator(replay)
        prepare(simulator.get_mutable_context())
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    replay_wall, replay_parts = _profile_parts(replay_run)
    physics = replay_wall - sum(replay_parts.values())
    per = 1e3 / steps  # [ms] per policy step of 20 ms
    table = {name: value * per for name, value in parts.items()}
    table["physics"] = physics * per
    table["simulator_events"] = max(0.0, wall * per - sum(table.values()))
    table["total"] = wall * per
    return dict(env_step_ms_by_part=table, env_step_profile_steps=steps)


ENGINE_STEPS = (("1/1000 s", 1e-3), ("1/600 s", 1.0 / 600), ("1/300 s", 1.0 / 300))


def _engine_scenario(scenario, engine: str, step: float, loop: str = "diagram"):
    s = copy.deepcopy(scenario)
    s.physics.engine, s.physics.loop = engine, loop
    s.rates.plant_time_step = s.plant.time_step = step
    return s


def _mujoco_bare_arm(scenario, duration: float):
    """A timed run of MuJoCo's robot physics alone, standing (the joint spine's servos, the
    built-in PD motors: Drake's bare plant's set-up): a callable giving the real-time factor
    of one run from the standing pose (built once, reset each run)."""
    s = copy.deepcopy(scenario)
    s.robot.spine.model, s.actuators.driver = "joints", "builtin_pd"
    robot = make_mujoco_robot(s)
    stepper = MujocoStepper(robot)
    command = standing_command(s, float(robot.model.body_mass.sum()))
    steps = int(round(duration / s.rates.plant_time_step))

    def run() -> float:
        d = stepper.data
        d.qpos[:], d.qvel[:], d.qacc_warmstart[:] = stepper.model.qpos0, 0.0, 0.0
        robot.set_drake_state(d, robot.standing_state())
        stepper.refresh()
        stepper.step(command, 10)
        start = time.perf_counter()
        stepper.step(command, steps)
        return duration / (time.perf_counter() - start)
    return run


def _mujoco_replay_arm(scenario, duration: float):
    """A timed run of MuJoCo's station physics replaying a trot's commands (the
    walking-physics floor): the commands of one fast-loop walk at each control tick, held
    between ticks, the plant steps in between in the fast loop's schedule. A callable giving
    the real-time factor of one replay (the walk recorded once)."""
    walker = FastWalker(scenario, gait_schedule("trot"))
    x0 = walker.robot.standing_state()
    walker.reset(x0)
    period = 1.0 / scenario.rates.control_rate_hz
    ticks = event_times(period, 0.0, duration)
    commands = []
    for t in ticks:
        walker.advance(t)
        commands.append(walker.held.copy())
    plant = event_times(scenario.rates.plant_time_step, 0.0, duration)
    replay = FastWalker(scenario, gait_schedule("trot"), walker.robot)
    stepper = replay.stepper

    def run() -> float:
        replay.reset(x0)
        start = time.perf_counter()
        k, held = 0, commands[0]
        for t in plant:  # the command held at t: the last tick at or before t (its hold)
            while k + 1 < len(ticks) and ticks[k + 1] <= t:
                k += 1
                held = commands[k]
            stepper.step(held)
        return duration / (time.perf_counter() - start)
    return run


#: How long a two-worker job waits for the other at its start line [s] (a Drake env on the
#: 48 × 48 tile built in 13.9 s here, docs/speed.md; far more than that is a broken pool).
TWO_WORKER_BARRIER_S = 300.0


def _two_worker_job(args):
    """One worker's env steps (for ``two_worker_env_steps_per_s``): (steps, wall). Each
    worker builds and warms its env, then waits at ``barrier`` for the other, so the two
    timings overlap (unsynchronised, a worker that starts late steps partly alone and the pair
    reads faster than two cores give)."""
    scenario_yaml, steps, barrier = args
    env = make_env("feedback-offset", load_scenario(data=scenario_yaml))
    _env_steps(env, 10, 99)  # first calls, compilation
    barrier.wait(timeout=TWO_WORKER_BARRIER_S)
    return steps, _env_steps(env, steps, 7)


def _scenario_yaml(s) -> str:
    return yaml.safe_dump(dict(
        physics=dict(engine=s.physics.engine, loop=s.physics.loop),
        rates=dict(plant_time_step=float(s.rates.plant_time_step))))


def bench_engines(scenario, steps: int = 100, repeats: int = 3, duration: float = 2.0) -> dict:
    """``engines``: for Drake and MuJoCo at plant steps 1/1000, 1/600 and 1/300 s —
    ``env_steps_per_s`` (the learning env through the walking Diagram: Drake's `TqbotEnv`;
    null for MuJoCo, whose env is the fast loop), ``fast_loop_env_steps_per_s`` (the fast loop:
    `DrakeFastTqbotEnv`, `FastTqbotEnv`; MuJoCo's with its compiled advance, and
    ``fast_loop_per_group_env_steps_per_s`` the same env with one Python call per event
    group, null for Drake), ``bare_plant_realtime_factor`` (the robot's physics
    alone, standing), ``walking_replay_realtime_factor`` (the station replaying a trot's
    commands: the walking-physics floor, over ``duration`` × 5), ``policy_rate_hz``,
    ``floor_ratio`` (the fastest env's steps/s ÷ policy rate ÷ the floor; of the medians),
    ``floor_ratio_rotations`` (the same ratio within each rotation) and, at 1/1000 s,
    ``two_worker_env_steps_per_s`` (the fast loop on 2 worker processes stepping at once,
    5 × ``steps`` each from a common start); plus the goals' ratios. The rough feedback-offset
    env without feedback (it falls and restarts, as in training), one core each: ``steps``
    env steps a repeat on Drake, 5 × ``steps`` on MuJoCo. Every arm of one plant step —
    both engines' envs, bare plants and floors — is built first and then timed in turn,
    ``repeats`` rotations (each starting one arm later), the medians reported: a ratio of
    two figures of one plant step (the floor ratio, MuJoCo over Drake's Diagram env) compares
    timings interleaved within seconds, not stretches minutes apart (the host's speed drifts
    by ±20 % over minutes, docs/speed.md)."""
    config = load_config()
    rate = float(config["env"]["policy_rate_hz"])
    walk = 5.0 * duration
    results = {"drake": {}, "mujoco": {}}
    for label, step in ENGINE_STEPS:
        d, d_fast, m_fast = (_engine_scenario(scenario, "drake", step),
                             _engine_scenario(scenario, "drake", step, "fast"),
                             _engine_scenario(scenario, "mujoco", step, "fast"))
        envs = {("drake", "diagram"): TqbotEnv("feedback-offset", d),
                ("drake", "fast"): make_env("feedback-offset", d_fast),
                ("mujoco", "fast"): make_env("feedback-offset", m_fast),
                ("mujoco", "per_group"): make_env("feedback-offset", m_fast)}
        # MuJoCo's fast loop once more with one Python call per event group (the compiled
        # advance's reference path): what compiling the loop gained.
        envs[("mujoco", "per_group")].walker.fused = False
        arms = {}
        for name, env in envs.items():
            n = steps if name[0] == "drake" else 5 * steps
            _env_steps(env, 10, 99)  # first calls, compilation
            arms[name] = lambda k, env=env, n=n: n / _env_steps(env, n, k)
        bare_d, replay_d = standing_bare(d), walking_replay(d, walk)
        arms[("drake", "bare")] = lambda k: duration / time_simulation(*bare_d, duration)
        arms[("drake", "floor")] = lambda k: walk / time_simulation(*replay_d, walk)
        bare_m, replay_m = _mujoco_bare_arm(m_fast, duration), _mujoco_replay_arm(m_fast, walk)
        arms[("mujoco", "bare")] = lambda k: bare_m()
        arms[("mujoco", "floor")] = lambda k: replay_m()
        names = list(arms)
        timed = {name: [] for name in names}
        for k in range(repeats):
            for name in names[k % len(names):] + names[:k % len(names)]:
                timed[name].append(arms[name](k))
        median = {name: float(np.median(v)) for name, v in timed.items()}
        for engine in ("drake", "mujoco"):
            env_rate = median[("drake", "diagram")] if engine == "drake" else None
            fast_rate = median[(engine, "fast")]
            floor = median[(engine, "floor")]
            fastest = max(r for r in (env_rate, fast_rate) if r is not None)
            # The same ratio within each rotation (its arms timed seconds apart): how far
            # the host's drift moves it, beside the ratio of the medians.
            env_arms = [(engine, "fast")] + ([("drake", "diagram")] if engine == "drake" else [])
            rotations = [max(timed[a][k] for a in env_arms) / rate / timed[(engine, "floor")][k]
                         for k in range(repeats)]
            results[engine][label] = dict(
                env_steps_per_s=env_rate, fast_loop_env_steps_per_s=fast_rate,
                fast_loop_per_group_env_steps_per_s=(median[("mujoco", "per_group")]
                                                     if engine == "mujoco" else None),
                bare_plant_realtime_factor=median[(engine, "bare")],
                walking_replay_realtime_factor=floor,
                policy_rate_hz=rate, floor_ratio=fastest / rate / floor,
                floor_ratio_rotations=rotations, two_worker_env_steps_per_s=None)
        del envs, arms  # this step's envs go before the next step's are built
    # The fastest path (the fast loop) on 2 worker processes at 1 ms, each engine: both
    # workers start stepping together (a barrier) and step 5 × ``steps`` each; the rate is
    # their steps over the slower one's wall.
    with worker_pool(2) as pool, multiprocessing.Manager() as manager:
        for engine in ("drake", "mujoco"):
            yaml_text = _scenario_yaml(_engine_scenario(scenario, engine, 1e-3, "fast"))
            barrier = manager.Barrier(2)
            jobs = [pool.submit(_two_worker_job, (yaml_text, 5 * steps, barrier))
                    for _ in range(2)]
            done = [j.result() for j in jobs]
            results[engine]["1/1000 s"]["two_worker_env_steps_per_s"] = (
                sum(n for n, _ in done) / max(w for _, w in done))
    d, m = results["drake"], results["mujoco"]

    def fastest(row):
        return max(v for v in (row["env_steps_per_s"], row["fast_loop_env_steps_per_s"])
                   if v is not None)
    goals = dict(
        drake_fastest_over_floor={label: d[label]["floor_ratio"] for label, _ in ENGINE_STEPS},
        mujoco_fastest_over_drake_diagram_1ms=fastest(m["1/1000 s"])
        / d["1/1000 s"]["env_steps_per_s"],
        mujoco_fastest_over_drake_fastest={label: fastest(m[label]) / fastest(d[label])
                                           for label, _ in ENGINE_STEPS})
    return dict(engines=results, engine_goals=goals)


def _replay_trajectory(env, steps: int, seed: int) -> dict:
    """One timed run of ``steps`` env steps of the fast-loop Drake ``env`` from
    ``reset(seed)``, the commands it put on its station recorded (`DrakeFastWalker.recorded`),
    then the same station (the env's own: plant, tile, hold, IMU, cables) replaying them from
    the same initial state with the same stops (one AdvanceTo to each policy step's end, the
    whole command trajectory on the source): the physics and the station's systems of exactly
    that trajectory, without the controller, policy path, or the env's observation and reward.
    Returns both walls, the simulated time and how far the replay's final state is from the
    env's (it must be 0: the same trajectory)."""
    env.reset(seed=seed)
    walker = env.walker
    walker.recorded = []
    initial = walker.context.get_discrete_state().Clone()
    zero = np.zeros(env.task.num_actions)
    done = 0
    start = time.perf_counter()
    for done in range(1, steps + 1):
        _, _, terminated, truncated, _ = env.step(zero)
        if terminated or truncated:
            break
    env_wall = time.perf_counter() - start
    end = walker.context.get_time()
    final = walker.state().copy()
    recorded, walker.recorded = walker.recorded, None
    context = walker.context
    context.SetTime(0.0)
    context.SetDiscreteState(initial)
    walker.set_source([t for t, _ in recorded], [c for _, c in recorded])
    walker.simulator.Initialize()
    stops = [k * env.dt for k in range(1, done + 1)]
    start = time.perf_counter()
    for t in stops:
        walker.simulator.AdvanceTo(t)
    replay_wall = time.perf_counter() - start
    return dict(env_wall=env_wall, replay_wall=replay_wall, simulated=end, steps=done,
                state_error=float(np.abs(walker.state() - final).max()))


def bench_env_replay(scenario, steps: int = 250, repeats: int = 3,
                     prior: str = "trot_rough_all") -> dict:
    """``env_replay``: Drake's fast-loop env against its own trajectory replayed, at the
    plant steps of `bench_engines` — the rough feedback-all env walking its ``prior`` (it
    stays up: every step is a walking step on the blocks, no reset timed), ``steps`` env steps
    from one reset per repeat, then the station replaying that run's commands
    (`_replay_trajectory`). ``same_trajectory_ratio`` is the replay's wall over the env's
    (1.0: the env costs nothing beyond its physics; medians of ``repeats``), the floor of
    `bench_engines`'s ``floor_ratio`` taken on the env's own ground and states instead of a
    flat-ground walk; ``replay_state_error`` checks that the replay is that trajectory."""
    config = load_config(data=f"env: {{prior: {prior}}}")
    out = {}
    for label, step in ENGINE_STEPS:
        s = _engine_scenario(scenario, "drake", step, "fast")
        env = make_env("feedback-all", s, config)
        env.reset(seed=99)  # first calls, compilation
        runs = [_replay_trajectory(env, steps, k) for k in range(repeats)]
        ratios = [r["replay_wall"] / r["env_wall"] for r in runs]
        out[label] = dict(
            env_steps_per_s=float(np.median([r["steps"] / r["env_wall"] for r in runs])),
            replay_realtime_factor=float(np.median([r["simulated"] / r["replay_wall"]
                                                    for r in runs])),
            same_trajectory_ratio=float(np.median(ratios)),
            same_trajectory_ratio_range=[float(min(ratios)), float(max(ratios))],
            steps=[r["steps"] for r in runs],
            replay_state_error=max(r["state_error"] for r in runs))
    return dict(env_replay=out)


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
    results.update(profile_env_step(scenario, steps=max(50, steps)))
    if importlib.util.find_spec("mujoco") is None:  # the optional [mujoco] extra
        results["engines"] = 'not installed (pip install "tqbot-drake[mujoco]")'
    else:
        results.update(bench_engines(scenario, steps=steps, repeats=repeats, duration=duration))
    results.update(bench_env_replay(scenario, steps=max(50, 2 * steps), repeats=repeats))
    return results


__all__ = ["run_rl_benchmarks", "bench_env", "profile_env_step", "bench_engines",
           "bench_env_replay",
           "bench_env_steps", "bench_vector", "bench_es_generation", "bench_policy_tick",
           "STEPS_PER_S"]
