"""The ``--address`` path against a real two-node Ray cluster on this machine: a head and a
second node started with ``ray start`` (token authentication, as ray 2.60 turns it on, every
node on 127.0.0.1) inside a network and PID namespace of the test's own (loopback only: Ray's
GCS listens on every interface it has), both stopped by the test. The ES learner and a cell
study run their cells there.

``ray start`` gives its raylet a fixed 30 s to register with the GCS (``ray/_private/node.py``),
and on a slow 2-core CI host beside the other test shard a node ran past it. So the cluster is
started at nice -5 where the test may (root), and a node that times out is retried: the whole
cluster is stopped and started again, three tries at most, each one logged. Beside a busy loop
on each core, measured here: at nice 0 the two nodes came up in 37.8 s and the ES part took
340 s; at nice -5, 25.5 s and 154 s (the whole test 287 s); at nice -10 the whole test took
181 s. -5 rather than -10 is a judgement, not a measurement: by Linux's CFS weights a nice 0
process of the other shard keeps about a quarter of a contended core against -5, a tenth
against -10. The robot's real-time tests that may run beside it take SCHED_FIFO as root,
above any nice level."""

import json
import os
import secrets
import subprocess
import sys
from pathlib import Path

import pytest

from tqbot_drake.hardware.demo import netns_available

pytest.importorskip("ray")
pytest.importorskip("cma")
ROOT = Path(__file__).resolve().parent.parent
NO_NETNS = netns_available()
PORT = 6393


def _may_raise_priority():
    """Whether this process may start the cluster at a negative nice (root, CAP_SYS_NICE)."""
    try:  # without the capability nice warns, runs the command unchanged and exits 0
        return subprocess.run(["nice", "-n", "-5", "nice"], capture_output=True,
                              text=True).stdout.strip() == "-5"
    except OSError:
        return False


def _phases(log: Path) -> str:
    """The script's phases and the seconds each took, from its time stamps."""
    if not log.exists():
        return "no phases logged"
    stamps = [line.split(" ", 1) for line in log.read_text().splitlines()]
    return ", ".join(f"{name} +{float(t) - float(stamps[i][0]):.1f} s"
                     for i, (t, name) in enumerate(stamps[1:]))


@pytest.mark.skipif(NO_NETNS is not None, reason=f"no private network namespace: {NO_NETNS}")
def test_es_and_a_sweep_run_on_a_two_node_cluster(tmp_path, request):
    bin_dir = Path(sys.executable).parent
    config = tmp_path / "es.yaml"
    config.write_text("es: {population: 2, episodes_per_candidate: 1, episode_s: 0.3}\n")
    address = f"127.0.0.1:{PORT}"
    tqbot = f"{sys.executable} -m tqbot_drake.cli"
    script = f"""
        set -e
        ip link set lo up
        export PATH={bin_dir}:$PATH
        stop() {{ ray stop --force > /dev/null 2>&1 || true; }}
        trap stop EXIT
        mark() {{ echo "$(date +%s.%N | cut -c1-14) $1" >> {tmp_path}/phases.log; }}
        mark begin
        start() {{
            echo "attempt $1" >> {tmp_path}/head.log; echo "attempt $1" >> {tmp_path}/node.log
            ray start --head --node-ip-address=127.0.0.1 --port={PORT} --num-cpus=1 \\
                --include-dashboard=false --disable-usage-stats >> {tmp_path}/head.log 2>&1 &&
            ray start --address={address} --node-ip-address=127.0.0.1 --num-cpus=1 \\
                --disable-usage-stats >> {tmp_path}/node.log 2>&1
        }}
        for attempt in 1 2 3; do
            if start $attempt; then break; fi
            stop
            [ $attempt -lt 3 ] || exit 1
        done
        mark "cluster up"
        python -c "import ray; ray.init(address='{address}', log_to_driver=False); \\
print(sum(n['Alive'] for n in ray.nodes()))" > {tmp_path}/nodes.txt
        mark "driver counted the nodes"
        {tqbot} train --task spine-trot --algorithm es --iterations 2 --workers 2 \\
            --config {config} --backend ray --address {address} --out {tmp_path}/es --json \\
            > {tmp_path}/es.json
        mark "ES trained"
        {tqbot} sweep-roll-yaw --amplitudes 5 --phases 2 --study-amplitudes --repeats 0 \\
            --duration 0.3 --backend ray --address {address} --out {tmp_path}/sweep --json \\
            > {tmp_path}/sweep.json
        mark "sweep ran"
    """
    token = secrets.token_hex(32)  # every node and the driver share it: the cluster's token
    env = dict(os.environ, RAY_AUTH_MODE="token", RAY_AUTH_TOKEN=token,
               PYTHONPATH=str(ROOT), RAY_USAGE_STATS_ENABLED="0")
    # Its own network namespace (loopback only) and its own PID namespace: `ray stop` sees
    # only this cluster's processes (a local Ray of another shard's test runs on), and when
    # the script ends, timed out or not, the kernel ends every process the cluster left.
    prefix = ["unshare", "-n" if os.geteuid() == 0 else "-rn", "-p", "-f", "--mount-proc"]
    if subprocess.run([*prefix, "true"], capture_output=True).returncode != 0:
        # No PID namespace here (a container that may not mount /proc): the network one
        # alone, and then its `ray stop` reaches every Ray of the machine: hold the lock.
        prefix = prefix[:2]
        request.getfixturevalue("ray_exclusive")
    if _may_raise_priority():
        prefix = ["nice", "-n", "-5", *prefix]
    result = subprocess.run([*prefix, "sh", "-c", script], capture_output=True, text=True,
                            cwd=ROOT, env=env, timeout=900)
    phases = _phases(tmp_path / "phases.log")
    print("cluster test phases:", phases)
    assert result.returncode == 0, (phases + "\n" + result.stderr[-3000:] +
                                    (tmp_path / "head.log").read_text()[-1500:] +
                                    (tmp_path / "node.log").read_text()[-1500:])
    # how many tries the cluster took to start, should a slow host need to know
    print("cluster start attempts:", (tmp_path / "head.log").read_text().count("attempt "))
    assert (tmp_path / "nodes.txt").read_text().strip() == "2"
    es = json.loads((tmp_path / "es.json").read_text())
    assert es["last_iteration"] == 1 and es["env_steps"] > 0
    assert (tmp_path / "es" / "policy.pt").is_file()
    sweep = json.loads((tmp_path / "sweep.json").read_text())
    assert sweep["computed"] == 4
