"""Issue 28's floor ratio counted in instructions instead of seconds (docs/speed.md).

Wall-clock ratios on a shared 2-core host move by ±20 % in minutes; instruction counts do not.
Under callgrind this script counts, for one plant step:

* ``env``: ``--steps`` steps of the benchmark's env (`make_env("feedback-offset")`, Drake's
  fast loop, the rough tile, no feedback: `tqbot bench`'s Drake fast-loop arm) from
  ``reset(seed=--seed)``, stopping at a fall;
* ``replay``: the commands that run put on its station, replayed by the same station from the
  same initial state with the same stops (`tqbot_drake.rl.bench._replay_trajectory`'s replay:
  the physics and station systems of exactly that trajectory; its final state is checked to be
  the env's);
* ``floor``: the same number of policy periods of the flat-ground trot's replay
  (`walking_replay`, `tqbot bench`'s ``walking_replay_realtime_factor``), after 1 s of warm-up.

Run it under valgrind (instrumentation starts only around the counted parts; the build,
imports and numba compilation run uninstrumented)::

    valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file=OUT/cg.%p \\
        .venv/bin/python docs/bench/callgrind_floor.py --step 1/300 --steps 40 --out OUT

It writes ``OUT/callgrind_floor_<step>_s<seed>.json``: the three counts (instructions
executed, ``Ir``), ``floor / env`` (the floor ratio if every instruction cost the same),
``env / replay`` (what the env adds to its own physics), the env's instructions a step beyond
its replay, and every event callgrind counted (``events``). Add ``--cache-sim=yes`` (and
``--LL=1048576,16,64`` for a 1 MB last level, this host's L2) to valgrind's options to get
cache misses in the dumps. Minutes per plant step at 40 steps (valgrind runs ~50× slower).
"""

import argparse
import glob
import json
import os
import subprocess
import sys
import time
from fractions import Fraction

import numpy as np


def _under_callgrind() -> bool:
    return "vgpreload" in os.environ.get("LD_PRELOAD", "")


def _control(*args) -> None:
    subprocess.run(["callgrind_control", *args, str(os.getpid())], check=True,
                   capture_output=True)


def _dump(prefix: str, name: str) -> dict:
    """Dumps the counts since the last zeroing as part ``name``; returns its totals by event
    (``Ir``, and the cache misses with ``--cache-sim=yes``)."""
    before = set(glob.glob(f"{prefix}.{os.getpid()}.*"))
    _control("-d", name)
    for _ in range(600):  # callgrind writes the dump asynchronously
        new = set(glob.glob(f"{prefix}.{os.getpid()}.*")) - before
        if new:
            path = new.pop()
            for _ in range(100):
                events = None
                with open(path) as f:
                    for line in f:
                        if line.startswith("events:"):
                            events = line.split()[1:]
                        elif line.startswith("summary:") and events:
                            return dict(zip(events, map(int, line.split()[1:])))
                time.sleep(0.1)
        time.sleep(0.1)
    raise RuntimeError(f"callgrind wrote no dump for {name!r} beside {prefix}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--step", default="1/300", help="plant step [s], e.g. 1/300 or 0.001")
    parser.add_argument("--steps", type=int, default=40, help="env steps (policy periods)")
    parser.add_argument("--seed", type=int, default=3, help="the env episode's reset seed")
    parser.add_argument("--out", required=True,
                        help="the folder of valgrind's --callgrind-out-file=OUT/cg.%%p")
    args = parser.parse_args(argv)
    if not _under_callgrind():
        parser.error("run under valgrind --tool=callgrind --instr-atstart=no "
                     "--callgrind-out-file=OUT/cg.%p (this module's docstring)")
    step = float(Fraction(args.step))
    prefix = os.path.join(args.out, "cg")

    # Deferred: pydrake and the learning extras are heavy; --help needs neither.
    from pydrake.systems.analysis import Simulator

    from tqbot_drake.rl.bench import _engine_scenario
    from tqbot_drake.rl.fast_env import make_env
    from tqbot_drake.scenario import load_scenario
    from tqbot_drake.walking import walking_replay

    env = make_env("feedback-offset", _engine_scenario(load_scenario(), "drake", step, "fast"))
    walker, zero = env.walker, np.zeros(env.task.num_actions)
    env.reset(seed=99)
    for _ in range(5):  # first calls, compilation
        env.step(zero)
    floor, prepare = walking_replay(_engine_scenario(load_scenario(), "drake", step), 4.0)
    floor_sim = Simulator(floor)
    prepare(floor_sim.get_mutable_context())
    floor_sim.Initialize()
    floor_sim.AdvanceTo(1.0)

    env.reset(seed=args.seed)
    initial = walker.context.get_discrete_state().Clone()
    walker.recorded = []
    counts = {}
    _control("-i", "on")
    _control("-z")
    steps = 0
    for steps in range(1, args.steps + 1):
        _, _, terminated, truncated, _ = env.step(zero)
        if terminated or truncated:
            break
    counts["env"] = _dump(prefix, "env")

    recorded, walker.recorded = walker.recorded, None
    final = walker.state().copy()
    walker.context.SetTime(0.0)
    walker.context.SetDiscreteState(initial)
    walker.set_source([t for t, _ in recorded], [c for _, c in recorded])
    walker.simulator.Initialize()
    _control("-z")
    for k in range(1, steps + 1):
        walker.simulator.AdvanceTo(k * env.dt)
    counts["replay"] = _dump(prefix, "replay")
    error = float(np.abs(walker.state() - final).max())
    if error != 0.0:
        raise RuntimeError(f"the replay left the env's trajectory (state error {error})")

    _control("-z")
    t0 = floor_sim.get_context().get_time()
    for k in range(1, steps + 1):
        floor_sim.AdvanceTo(t0 + k * env.dt)
    counts["floor"] = _dump(prefix, "floor")

    ir = {part: c["Ir"] for part, c in counts.items()}
    result = dict(step=args.step, steps=steps, seed=args.seed, instructions=ir,
                  floor_over_env=ir["floor"] / ir["env"],
                  env_over_replay=ir["env"] / ir["replay"],
                  floor_over_replay=ir["floor"] / ir["replay"],
                  env_instructions_per_step_beyond_replay=(ir["env"] - ir["replay"]) / steps,
                  events=counts)
    name = f"callgrind_floor_{args.step.replace('/', '_')}_s{args.seed}.json"
    with open(os.path.join(args.out, name), "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
