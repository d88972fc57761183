"""Shared test set-up: a persistent numba cache, and where the measured CWRU data lives."""
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
os.environ.setdefault("NUMBA_CACHE_DIR", str(REPO / ".numba_cache"))

CWRU_CANDIDATES = (os.environ.get("CWRU_DIR"), "/work/shared/realdata/cwru",
                   REPO.parent / "shared" / "realdata" / "cwru")


def find_cwru_dir() -> Path | None:
    """The folder of the shared CWRU recordings: $CWRU_DIR, /work/shared/realdata/cwru
    or ../shared/realdata/cwru, the first holding MANIFEST.tsv; None when absent."""
    for candidate in CWRU_CANDIDATES:
        if candidate and (Path(candidate) / "MANIFEST.tsv").is_file():
            return Path(candidate)
    return None


@pytest.fixture(scope="session")
def cwru_dir() -> Path:
    found = find_cwru_dir()
    if found is None:
        pytest.skip("CWRU recordings not found: set CWRU_DIR, or provide "
                    "/work/shared/realdata/cwru or ../shared/realdata/cwru")
    return found
