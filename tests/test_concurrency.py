"""Two writers, one folder: one complete dataset or a clean refusal, never a mix; and
no worker process outlives a generation killed with SIGKILL."""
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from datagen.dataset import verify

pytestmark = pytest.mark.slow
TINY = """seed = 1
[base]
simulation.duration_s = {duration}
simulation.settle_s = 0.01
[sweep]
realizations = {runs}
[sweep.random]
"fault.phase_deg" = {{ uniform = [0.0, 360.0] }}
[[sweep.group]]
name = "inner"
grid = {{ "fault.type" = "inner", "fault.width_mm" = 0.3 }}
[noise]
clean = true
[split]
train = 1.0
val = 0.0
test = 0.0
[output]
max_shard_mb = 0.05
"""


def generation(config: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "datagen.cli", "generate", str(config),
                             "--out", str(out), "--no-progress", "--workers", "1", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finished(procs) -> list[tuple[int, str]]:
    return [(p.wait(), p.communicate()[1].strip()) for p in procs]


def test_two_generations_into_one_folder_give_one_dataset_or_a_refusal(tmp_path):
    config = tmp_path / "tiny.toml"
    config.write_text(TINY.format(duration=0.05, runs=3))
    for trial in range(20):
        out = tmp_path / f"trial{trial}"
        seeds = (10 + 2 * trial, 11 + 2 * trial)
        results = finished([generation(config, out, "--seed", str(s)) for s in seeds])
        codes = [code for code, _ in results]
        assert sorted(codes) == [0, 1], results
        err = results[codes.index(1)][1]
        assert "\n" not in err and ("being written by" in err or "not empty" in err), err
        assert verify(out) == []
        manifest = json.loads((out / "manifest.json").read_text())
        assert manifest["seed"] == seeds[codes.index(0)]


def test_an_overwrite_during_a_generation_is_refused_or_replaces_it_whole(tmp_path):
    slow, quick = tmp_path / "slow.toml", tmp_path / "quick.toml"
    slow.write_text(TINY.format(duration=0.4, runs=6))
    quick.write_text(TINY.format(duration=0.05, runs=2))
    outcomes = set()
    for trial, delay in enumerate((0.0, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0)):
        out = tmp_path / f"trial{trial}"
        first = generation(slow, out)
        time.sleep(delay)
        second = generation(quick, out, "--overwrite", "--seed", "5")
        (code_first, err_first), (code_second, err_second) = finished([first, second])
        assert verify(out) == []
        seed = json.loads((out / "manifest.json").read_text())["seed"]
        if code_first != 0:     # the overwrite took the lock first: the slow one was refused
            assert code_first == 1 and ("being written by" in err_first
                                        or "not empty" in err_first), err_first
            assert code_second == 0 and seed == 5, err_second
            outcomes.add("first refused")
        elif code_second == 0:              # it came after: it replaced the dataset whole
            assert seed == 5
            outcomes.add("replaced")
        else:
            assert code_second == 1 and "\n" not in err_second and seed == 1, err_second
            outcomes.add("refused")
    assert outcomes & {"refused", "first refused"}      # the lock turned one away


def _descendants(pid: int) -> set[int]:
    found, todo = set(), [pid]
    while todo:
        parent = todo.pop()
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    stat = Path(f"/proc/{entry}/stat").read_text()
                except OSError:
                    continue
                if int(stat.rsplit(")", 1)[1].split()[1]) == parent:
                    found.add(int(entry))
                    todo.append(int(entry))
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_no_worker_outlives_a_generation_killed_with_sigkill(tmp_path):
    config = tmp_path / "long.toml"
    config.write_text(TINY.format(duration=2.0, runs=40))
    proc = subprocess.Popen([sys.executable, "-m", "datagen.cli", "generate", str(config),
                             "--out", str(tmp_path / "out"), "--no-progress", "--workers", "2"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while len(_descendants(proc.pid)) < 3 and time.monotonic() < deadline:
        time.sleep(0.2)                # the forkserver, its tracker and two workers
    children = _descendants(proc.pid)
    assert len(children) >= 3
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in children) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [p for p in children if _alive(p)]
