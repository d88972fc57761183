"""What planning computes in bulk is what numpy and json compute one at a time: the
derived seeds (datagen.generation.seeds) and the canonical JSON a run_id hashes."""
import hashlib
import json

import numpy as np
import pytest

from datagen.generation.planning import _json_items, _run_id
from datagen.generation.seeds import derived_seeds


@pytest.mark.parametrize("seed", [0, 7, 2026, 2 ** 32 + 5, 2 ** 70 + 3])
@pytest.mark.parametrize("length", [1, 2, 3, 4, 5])
def test_derived_seeds_are_numpys(seed, length):
    keys = np.random.default_rng(length).integers(0, 2 ** 32, size=(20, length))
    keys[:4] = np.arange(4 * length).reshape(4, length)
    want = [int(np.random.SeedSequence(seed, spawn_key=tuple(int(k) for k in row))
                .generate_state(1, np.uint64)[0] >> np.uint64(1)) for row in keys]
    assert derived_seeds(seed, keys).tolist() == want


def test_derived_seeds_refuse_keys_numpy_would_split():
    with pytest.raises(ValueError):
        derived_seeds(1, [[2 ** 32]])


def test_a_run_id_hashes_the_canonical_json_of_its_overrides():
    overrides = {"fault.width_mm": 0.1 + 0.2, "slip.seed": 2 ** 62 + 1, "fault.type": "inner",
                 "simulation.split_at_defect_edges": True, "fault.phase_deg": -0.0,
                 "bearings.support": "Lager-\u00e9\"x", "operating.hp_speed_hz": 1e-300,
                 "measurement.bits_low": 12, "loads.hp_static_load_n": 5e22}
    text = json.dumps(overrides, sort_keys=True)
    assert _run_id(_json_items(overrides)) == hashlib.sha256(text.encode()).hexdigest()[:16]
