"""A sweep's derived seeds, many at once: the first 64-bit word of numpy's
``SeedSequence(seed, spawn_key=key).generate_state(1, np.uint64)``, shifted right by
one bit, for every row of an array of spawn keys.

The hash is numpy's (O'Neill's seed_seq_fe, a pool of four 32-bit words), computed on
arrays of keys instead of one ``SeedSequence`` a key, so that a plan of 100 000 runs
derives its runs' noise and table seeds in milliseconds; a test checks it against
numpy for keys of every length the sweep uses.
"""
from __future__ import annotations

import numpy as np

_POOL = 4
_INIT_A, _MULT_A = np.uint32(0x43B0D7E5), np.uint32(0x931E8875)
_INIT_B, _MULT_B = np.uint32(0x8B51F9DD), np.uint32(0x58F38DED)
_MIX_L, _MIX_R = np.uint32(0xCA01F9DD), np.uint32(0x4973F715)
_SHIFT = np.uint32(16)


def _words(value: int) -> list[int]:
    """An entropy integer as numpy's little-endian 32-bit words (0: one word)."""
    if value < 0:
        raise ValueError(f"seed {value}: expected a non-negative integer")
    words = []
    while True:
        words.append(value & 0xFFFFFFFF)
        value >>= 32
        if not value:
            return words


class _Hasher:
    """numpy's hashmix, whose constant advances by the same steps for every row."""

    def __init__(self) -> None:
        self.const = _INIT_A

    def __call__(self, value: np.ndarray) -> np.ndarray:
        value = value ^ self.const
        self.const = self.const * _MULT_A
        value = value * self.const
        return value ^ (value >> _SHIFT)


def _mix(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    result = _MIX_L * x - _MIX_R * y
    return result ^ (result >> _SHIFT)


def derived_seeds(seed: int, spawn_keys: np.ndarray) -> np.ndarray:
    """The derived seed of every spawn key.

    Parameters
    ----------
    seed : int
        The sweep's seed (the SeedSequence's entropy), >= 0.
    spawn_keys : array_like of int, shape (n, k), k >= 1
        One spawn key a row, each entry in [0, 2**32).

    Returns
    -------
    numpy.ndarray of uint64, shape (n,)
        ``SeedSequence(seed, spawn_key=row).generate_state(1, np.uint64)[0] >> 1``.

    Examples
    --------
    >>> import numpy as np
    >>> from datagen.generation.seeds import derived_seeds
    >>> state = np.random.SeedSequence(7, spawn_key=(1, 4, 2)).generate_state(1, np.uint64)
    >>> int(derived_seeds(7, [[1, 4, 2]])[0]) == int(state[0] >> np.uint64(1))
    True
    """
    keys = np.asarray(spawn_keys, dtype=np.int64)
    if keys.ndim != 2 or keys.shape[1] < 1 or keys.min(initial=0) < 0 \
            or keys.max(initial=0) > 0xFFFFFFFF:
        raise ValueError("spawn_keys: expected (n, k) integers in [0, 2**32), k >= 1")
    n = keys.shape[0]
    run = _words(seed)
    run += [0] * max(0, _POOL - len(run))
    entropy = [np.full(n, w, dtype=np.uint32) for w in run] + \
        [keys[:, j].astype(np.uint32) for j in range(keys.shape[1])]
    with np.errstate(over="ignore"):
        hashmix = _Hasher()
        pool = [hashmix(entropy[i]) for i in range(_POOL)]
        for src in range(_POOL):
            for dst in range(_POOL):
                if src != dst:
                    pool[dst] = _mix(pool[dst], hashmix(pool[src]))
        for src in range(_POOL, len(entropy)):
            for dst in range(_POOL):
                pool[dst] = _mix(pool[dst], hashmix(entropy[src]))
        const, state = _INIT_B, []
        for word in pool[:2]:
            value = word ^ const
            const = const * _MULT_B
            value = value * const
            state.append(value ^ (value >> _SHIFT))
    return (state[0].astype(np.uint64) | (state[1].astype(np.uint64) << np.uint64(32))) \
        >> np.uint64(1)
