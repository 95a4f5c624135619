"""The embedded Ray's reaper: when the driver dies without shutting Ray down (SIGKILL), kill
the processes it left behind.

Ray's agents notice a dead raylet only through their own periodic parent check, so after a
SIGKILL of ``bench run`` they linger for about a minute. :func:`watch` starts this module as
a separate process; it records the driver's descendants every ``interval`` seconds and, once
the driver is gone, kills those it last saw (each checked by its start time, so a reused pid
is left alone) and their descendants at that moment (started since the last look).
``python -m bench.engine.reaper PID``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import psutil

INTERVAL_S = 0.5


def reap(driver_pid: int, interval: float = INTERVAL_S) -> int:
    """Watch ``driver_pid`` until it exits, then kill its last known descendants; returns
    how many were killed."""
    me = os.getpid()
    try:
        driver = psutil.Process(driver_pid)
    except psutil.NoSuchProcess:
        return 0
    known: dict[int, float] = {}
    while True:
        try:
            if driver.status() == psutil.STATUS_ZOMBIE:
                break
            known = {p.pid: p.create_time() for p in driver.children(recursive=True)
                     if p.pid != me}
        except psutil.NoSuchProcess:
            break
        time.sleep(interval)
    targets: dict[int, psutil.Process] = {}
    for pid, created in known.items():
        try:
            proc = psutil.Process(pid)
            if proc.create_time() == created:
                # and what it started since the last look (Ray's agents start late, under
                # the raylet, and a kill soon after the start would otherwise miss them)
                for p in [proc, *proc.children(recursive=True)]:
                    if p.pid != me:
                        targets[p.pid] = p
        except psutil.Error:
            pass
    killed = 0
    for proc in targets.values():
        try:
            proc.kill()
            killed += 1
        except psutil.Error:
            pass
    return killed


def watch() -> subprocess.Popen:
    """Start the reaper for this process (stop it with ``.kill()`` after a clean shutdown)."""
    return subprocess.Popen([sys.executable, "-m", "bench.engine.reaper", str(os.getpid())],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)


if __name__ == "__main__":
    reap(int(sys.argv[1]))
