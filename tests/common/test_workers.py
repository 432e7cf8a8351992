"""Worker pools die with their parent (issue #43: after kill -9 of `vsynth corpus make`, two workers of 190 MB
lived on for 11 minutes)."""

import os
import signal
import subprocess
import sys
import time

import pytest
from conftest import ROOT

PARENT = """
import sys, time
sys.path.insert(0, {root!r})
from common.workers import process_pool
pool = process_pool(2)
futures = [pool.submit(time.sleep, 120) for _ in range(2)]
time.sleep(1.0)
print(" ".join(str(p) for p in pool._processes), flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:                                   # a zombie (not yet reaped by init) is gone too
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_workers_die_within_seconds_of_a_kill_9():
    parent = subprocess.Popen([sys.executable, "-c", PARENT.format(root=str(ROOT))], stdout=subprocess.PIPE,
                              text=True)
    try:
        workers = [int(p) for p in parent.stdout.readline().split()]
        assert len(workers) == 2 and all(_alive(p) for p in workers)
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=10)
        deadline = time.time() + 5
        while time.time() < deadline and any(_alive(p) for p in workers):
            time.sleep(0.05)
        assert not any(_alive(p) for p in workers), "a worker outlived its parent's kill -9 by 5 s"
    finally:
        parent.kill()
        parent.wait()
        parent.stdout.close()


def test_a_worker_whose_parent_is_gone_ends_at_once(monkeypatch):
    from common import workers

    ended = []
    monkeypatch.setattr(workers.os, "_exit", lambda code: ended.append(code))
    workers.die_with_parent(os.getppid() + 10 ** 6)      # not our parent: as if it died before we started
    assert ended == [1]
