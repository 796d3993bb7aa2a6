import fcntl
import os
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("LCM_DEFAULT_URL", "memq://")
os.environ.setdefault("TQBOT_FAST", "1")  # notebooks shorten themselves under test


@pytest.fixture(scope="session")
def scenario():
    from tqbot_drake.scenario import default_scenario
    return default_scenario()


# A small rough tile (12 × 12 blocks of 0.25 m, ±5 cm) keeps the tests' builds fast; the code
# is the same for the 48 × 48 tile.
SMALL_TILE = "terrain: {blocks_per_side: 12, tile_size: 3.0}"


@pytest.fixture(scope="module")
def small_scenario():
    from tqbot_drake.scenario import load_scenario
    return load_scenario(data=SMALL_TILE)


@pytest.fixture
def ray_exclusive():
    """One local-Ray test at a time on this machine, whichever shard runs it
    (tests/run_shards.py runs the suite as several pytest processes at once): a Ray node
    starting beside another one's start-up on a 2-core machine risks `ray start`'s fixed 30 s
    registration wait (what failed CI once, for the two-node cluster test). A file lock held
    for the test's duration. The two-node cluster test does not take it: it runs in a PID
    namespace of its own, so its `ray stop` cannot reach another test's Ray."""
    with open(Path(tempfile.gettempdir()) / "tqbot-tests-ray.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


@pytest.fixture
def realtime_exclusive():
    """One test at a time, whichever shard runs it, that starts the bridge and controller as
    processes asking for real-time scheduling (SCHED_FIFO, granted in CI as root). Assumed,
    not shown: two such tests in two shards at once put four FIFO loops on two cores, where
    each may hold off the other's controller past the bridge's hold window, and a watchdog trip
    the host made reads as the demo's fault (what one clean-clone CI run saw: one trip before
    the kill, beside the other shard and two busy loops; the test passes alone). The busy loops
    and the rest of the suite run at normal priority, which is what those tests are about. A
    file lock held for the test's duration."""
    with open(Path(tempfile.gettempdir()) / "tqbot-tests-realtime.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        yield


@pytest.fixture(autouse=True)
def _text_output_too(monkeypatch):
    """Every command the suite runs with ``--json`` also renders its text output (what it
    prints without ``--json``), so a text renderer that fails on its own result (a dict value
    meeting a number format: `tqbot control` once ended a good run in a traceback) fails the
    test that ran it."""
    cli = __import__("sys").modules.get("tqbot_drake.cli")
    if cli is None:
        import tqbot_drake.cli as cli
    printed = cli._print_result

    def print_result(result, args):
        printed(result, args)
        if getattr(args, "json", False):
            text = cli.render_text(result, args)
            assert isinstance(text, str) and text.strip(), f"{args.command}: empty text output"
    monkeypatch.setattr(cli, "_print_result", print_result)


@pytest.fixture(scope="session")
def command_text():
    """``command_text(name, result, *argv)``: ``result`` rendered as ``tqbot name *argv``
    prints it without ``--json`` — for the tests that run a command's function directly."""
    from tqbot_drake.cli import build_parser, render_text
    parser = build_parser()

    def render(name, result, *argv):
        args = parser.parse_args([name, *argv])
        text = render_text(result, args)
        assert isinstance(text, str) and text.strip(), f"{name}: empty text output"
        return text
    return render
