"""Run a command and measure it: wall time and the peak resident memory (VmHWM) of its
process and of every process below it (worker processes, a forkserver's children),
polled from /proc. Shared by the benchmarks."""
from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import subprocess
import threading
import time


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                stat = Path(f"/proc/{entry}/stat").read_text()
            except OSError:
                continue
            ppid = int(stat.rsplit(")", 1)[1].split()[1])
            tree.setdefault(ppid, []).append(int(entry))
    return tree


def _hwm_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def _watch(root_pid: int, peaks: dict[int, int], stop: threading.Event) -> None:
    """Record the peak RSS of root_pid and every descendant until stopped."""
    while not stop.is_set():
        tree, todo = _children(), [root_pid]
        while todo:
            pid = todo.pop()
            peaks[pid] = max(peaks.get(pid, 0), _hwm_kb(pid))
            todo += tree.get(pid, [])
        stop.wait(0.02)


@dataclass
class Measured:
    """A finished command: exit code, wall seconds, its stdout, and peak RSS (MB) of the
    main process, of its largest descendant, and of all of them together."""

    returncode: int
    seconds: float
    stdout: str
    main_mb: float
    worker_mb: float
    total_mb: float


def run_measured(argv: list[str], env: dict | None = None, cwd: str | None = None) -> Measured:
    """Run argv to its end, stdout captured, stderr passed through."""
    start = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, text=True, env=env, cwd=cwd)
    peaks: dict[int, int] = {}
    stop = threading.Event()
    watcher = threading.Thread(target=_watch, args=(proc.pid, peaks, stop), daemon=True)
    watcher.start()
    stdout, _ = proc.communicate()
    seconds = time.perf_counter() - start
    stop.set()
    watcher.join()
    main = peaks.pop(proc.pid, 0)
    return Measured(proc.returncode, seconds, stdout, main / 1024,
                    max(peaks.values(), default=0) / 1024, (main + sum(peaks.values())) / 1024)
