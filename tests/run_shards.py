"""`make test`: the whole suite as one pytest process per core, at once.

The suite is mostly single-threaded simulation, so on the 2-core machines it is developed on,
two pytest processes finish it in a little over half the time of one. Each process runs one
shard of pytest-split (``--splits N --group k``, algorithm ``least_duration``), balanced by
the per-test durations in ``tests/durations.json`` (rewrite it with ``--store-durations``
after adding slow tests: see below; a test missing from it counts as the average). Every test
runs in exactly one shard, so nothing is dropped; tests that need a quiet machine do not exist
by rule (the suite passes with a core kept busy).

    python tests/run_shards.py [PYTEST_ARGS...]     # what `make test` runs
    TQBOT_TEST_SHARDS=1 python tests/run_shards.py  # one process, the plain pytest run
    python tests/run_shards.py --store-durations    # also refresh tests/durations.json

Each shard's output goes to its own log (``.pytest_shards/shard-k.log``, printed whole when
the shard ends, so two progress lines never interleave); the exit status is the worst of the
shards' (pytest's codes: 0 all passed, 1 a test failed, 2+ an error in the run itself).
"""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DURATIONS = ROOT / "tests" / "durations.json"
LOGS = ROOT / ".pytest_shards"
NO_TESTS = 5  # pytest's exit code when a shard collected nothing


def shard_count() -> int:
    """``TQBOT_TEST_SHARDS``, else one per core (at most 4: several tests use 2 workers)."""
    value = os.environ.get("TQBOT_TEST_SHARDS")
    if value is not None:
        try:
            count = int(value)
        except ValueError:
            count = 0
        if count < 1:
            sys.exit(f"run_shards: TQBOT_TEST_SHARDS must be a positive integer, got {value!r}")
        return count
    return max(1, min(4, os.cpu_count() or 1))


def main(argv: list[str]) -> int:
    shards = shard_count()
    store = "--store-durations" in argv
    args = [a for a in argv if a != "--store-durations"]
    if shards == 1:
        extra = ["--store-durations", "--durations-path", str(DURATIONS)] if store else []
        return subprocess.call([sys.executable, "-m", "pytest", *extra, *args], cwd=ROOT)
    LOGS.mkdir(exist_ok=True)
    started = time.monotonic()
    running = []
    for k in range(1, shards + 1):
        log = LOGS / f"shard-{k}.log"
        # Each shard reads the committed durations to pick its tests; with
        # --store-durations it also writes its own part (merged below).
        command = [sys.executable, "-m", "pytest", "--splits", str(shards), "--group", str(k),
                   "--splitting-algorithm", "least_duration", "--durations-path",
                   str(DURATIONS), *args]
        if store:
            part = LOGS / f"durations-{k}.json"
            part.write_text(DURATIONS.read_text() if DURATIONS.exists() else "{}")
            command[command.index(str(DURATIONS))] = str(part)
            command.append("--store-durations")
        out = log.open("w")
        running.append((k, log, out, subprocess.Popen(command, cwd=ROOT, stdout=out,
                                                      stderr=subprocess.STDOUT)))
    print(f"run_shards: {shards} pytest processes at once; logs in {LOGS}/", flush=True)
    codes = {}
    pending = list(running)
    while pending:
        for item in list(pending):
            k, log, out, process = item
            if process.poll() is None:
                continue
            out.close()
            pending.remove(item)
            codes[k] = process.returncode
            print(f"\n===== shard {k}/{shards}: exit {process.returncode} after "
                  f"{time.monotonic() - started:.0f} s =====", flush=True)
            sys.stdout.write(log.read_text())
            sys.stdout.flush()
        time.sleep(0.5)
    if store:
        # Each part holds every duration it started from plus its own shard's, measured.
        original = json.loads(DURATIONS.read_text()) if DURATIONS.exists() else {}
        merged = dict(original)
        for k in range(1, shards + 1):
            part = LOGS / f"durations-{k}.json"
            for test, seconds in (json.loads(part.read_text()) if part.exists() else {}).items():
                if original.get(test) != seconds:
                    merged[test] = seconds
        DURATIONS.write_text(json.dumps(dict(sorted(merged.items())), indent=1) + "\n")
        print(f"run_shards: {len(merged)} test durations written to {DURATIONS}")
    ran = [c for c in codes.values() if c != NO_TESTS]
    worst = max(ran) if ran else NO_TESTS
    print(f"run_shards: {shards} shards in {time.monotonic() - started:.0f} s; exit codes "
          f"{dict(sorted(codes.items()))}", flush=True)
    return worst


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
