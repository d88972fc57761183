"""With every variability option at its default the simulator writes the samples it
wrote before slip, speed profiles, random machines and the measurement chain existed.

tests/data/steady_samples.npz holds the float32 channels of two 0.03 s runs, written
by the simulator as it was at commit 59fc0e9; they are equal to the bit on the CPU
families and numba version they were checked on (RECORDED_ON), and within 1e-5
elsewhere.

tests/data/quick_samples.npz fingerprints the quick sweep's dataset (configs/quick.toml,
as the ``quick`` fixture generates it): per record (by record_id) and channel, the L2
norm of all its samples and QUICK_SUBSET samples spread evenly over the record, and
the SHA-256 of every sample with the platform it was taken on. Everywhere, each
record's norms and its subset must stay within a relative L2 distance of
SAMPLE_RTOL; the bytes are compared only on that platform. How to record them again:
tests/fingerprints.py.
"""
import hashlib
from pathlib import Path

import llvmlite.binding as llvm
import numba
import numpy as np
import pytest

from datagen import simulate
from datagen.dataset import open_dataset

from fingerprints import DATA, RECORDING, platform

GOLDEN = DATA / "steady_samples.npz"
QUICK = DATA / "quick_samples.npz"
RECORDED_ON = {("rocketlake", "0.68.1"), ("znver4", "0.68.1")}
CASES = {"paper_case": {},
         "rolling_element_left": {"fault.type": "rolling_element", "fault.location": "support_left",
                                  "fault.width_mm": 1.0, "fault.depth_mm": 0.5}}
# A record's samples may move by this much (relative L2) from one CPU to another: the
# float rounding of the integration, about 1e-7 of a sample, not a change of behaviour.
SAMPLE_RTOL = 1e-5
QUICK_SUBSET = 32       # samples kept per record and channel


def same_platform() -> bool:
    return (llvm.get_host_cpu_name(), numba.__version__) in RECORDED_ON


@pytest.mark.parametrize("case", CASES)
def test_default_runs_write_todays_samples(case):
    result = simulate(overrides={**CASES[case], "simulation.duration_s": 0.03})
    samples = np.stack([np.asarray(x, np.float32) for x in result.channels.values()])
    golden = np.load(GOLDEN)[case]
    if same_platform():
        np.testing.assert_array_equal(samples, golden)
    else:
        np.testing.assert_allclose(samples, golden, rtol=1e-5, atol=1e-5 * np.abs(golden).max())


def quick_samples(root: Path) -> dict[str, np.ndarray]:
    """The fingerprint of a dataset's samples: record_id (n,), channels (c,), norms
    (n, c) float64, subset (n, c, QUICK_SUBSET) float32 and sha256 (of every sample,
    records by record_id, channels in order)."""
    data = open_dataset(root)
    channels = data.channels
    frame = data.read(columns=["record_id", *channels]).sort_values("record_id")
    digest = hashlib.sha256()
    norms, subset = [], []
    for row in frame.itertuples(index=False):
        x = np.stack([np.asarray(getattr(row, name), np.float32) for name in channels])
        digest.update(x.tobytes())
        norms.append(np.linalg.norm(x.astype(np.float64), axis=-1))
        subset.append(x[:, np.linspace(0, x.shape[-1] - 1, QUICK_SUBSET).astype(int)])
    return {"record_id": frame["record_id"].to_numpy(str), "channels": np.array(channels),
            "norms": np.array(norms), "subset": np.array(subset),
            "sha256": np.array(digest.hexdigest())}


def relative_l2(now: np.ndarray, then: np.ndarray, axes: tuple[int, ...]) -> np.ndarray:
    """||now - then|| / ||then|| over ``axes`` (0 where both are 0)."""
    diff = np.sqrt(np.sum((now.astype(np.float64) - then) ** 2, axis=axes))
    scale = np.sqrt(np.sum(then.astype(np.float64) ** 2, axis=axes))
    return np.divide(diff, scale, out=np.where(diff > 0, np.inf, 0.0), where=scale > 0)


@pytest.fixture(scope="module")
def quick_now(quick):
    now = quick_samples(quick)
    if RECORDING:
        recorded_on = platform()
        np.savez_compressed(QUICK, **now, recorded_on=np.array(
            [recorded_on["cpu"], recorded_on["numba"]]))
        pytest.skip(f"recorded {QUICK}")
    return now


@pytest.mark.slow
def test_the_quick_sweep_writes_todays_samples(quick_now):
    then = np.load(QUICK)
    assert quick_now["record_id"].tolist() == then["record_id"].tolist()
    assert quick_now["channels"].tolist() == then["channels"].tolist()
    norms = np.abs(quick_now["norms"] - then["norms"]) / then["norms"]
    worst = np.unravel_index(np.argmax(norms), norms.shape)
    assert norms.max() <= SAMPLE_RTOL, (f"record {then['record_id'][worst[0]]}, channel "
                                        f"{then['channels'][worst[1]]}: norm off by "
                                        f"{norms.max():.3g} (relative)")
    subset = relative_l2(quick_now["subset"], then["subset"], axes=(1, 2))
    assert subset.max() <= SAMPLE_RTOL, (f"record {then['record_id'][np.argmax(subset)]}: "
                                         f"samples off by {subset.max():.3g} (relative L2)")


@pytest.mark.slow
def test_the_quick_sweep_writes_todays_bytes_where_they_were_recorded(quick_now):
    then = np.load(QUICK)
    here = (llvm.get_host_cpu_name(), numba.__version__)
    if here != tuple(then["recorded_on"]):
        pytest.skip(f"bytes recorded on {tuple(then['recorded_on'])}, this is {here}")
    assert str(quick_now["sha256"]) == str(then["sha256"])
