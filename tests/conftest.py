"""Shared test set-up: a persistent numba cache, where the measured CWRU data lives, and
the quick sweep's dataset with every method trained on it (slow: shared by the
modules that need them)."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
os.environ.setdefault("NUMBA_CACHE_DIR", str(REPO / ".numba_cache"))

CWRU_CANDIDATES = (os.environ.get("CWRU_DIR"), REPO.parent / "shared" / "realdata" / "cwru")
HITSM_MFS_CANDIDATES = (os.environ.get("HITSM_MFS_DIR"),
                        REPO.parent / "shared" / "realdata" / "hitsm_mfs")


def _first_with_manifest(candidates) -> Path | None:
    for candidate in candidates:
        if candidate and (Path(candidate) / "MANIFEST.tsv").is_file():
            return Path(candidate)
    return None


def find_cwru_dir() -> Path | None:
    """The folder of the shared CWRU recordings: $CWRU_DIR or ../shared/realdata/cwru
    (beside the repository), the first holding MANIFEST.tsv; None when absent."""
    return _first_with_manifest(CWRU_CANDIDATES)


@pytest.fixture(scope="session")
def cwru_dir() -> Path:
    found = find_cwru_dir()
    if found is None:
        pytest.skip("CWRU recordings not found: set CWRU_DIR, or provide "
                    "../shared/realdata/cwru beside the repository")
    return found


@pytest.fixture(scope="session")
def hitsm_mfs_dir() -> Path:
    """The shared HIT-SM SpectraQuest recordings: $HITSM_MFS_DIR or
    ../shared/realdata/hitsm_mfs, the first holding MANIFEST.tsv."""
    found = _first_with_manifest(HITSM_MFS_CANDIDATES)
    if found is None:
        pytest.skip("HIT-SM MFS recordings not found: set HITSM_MFS_DIR, or provide "
                    "../shared/realdata/hitsm_mfs beside the repository")
    return found


@pytest.fixture(scope="session")
def quick(tmp_path_factory):
    """The quick sweep's dataset (configs/quick.toml), generated once."""
    from datagen.config import config_dir
    from datagen.generation.generator import generate
    root = tmp_path_factory.mktemp("quick") / "dataset"
    generate(config_dir() / "quick.toml", root, workers=1, progress=False)
    return root


@pytest.fixture(scope="session")
def trained(quick, tmp_path_factory):
    """Every registered method trained on the quick dataset and evaluated on its test
    split: runs/<name> and runs/<name>/eval."""
    from diagnostics.cli import main
    from diagnostics.methods import METHODS
    runs = tmp_path_factory.mktemp("runs")
    for name in METHODS:
        extra = ["--epochs", "4"] if "train" in METHODS[name].PARAMS else []
        assert main(["train", str(quick), "--method", name, "--out", str(runs / name), *extra]) == 0
        assert main(["evaluate", str(runs / name), str(quick), "--out",
                     str(runs / name / "eval")]) == 0
    return runs
