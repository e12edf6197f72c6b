"""Named random streams: every random number of an experiment comes from one root seed.

A stream is ``numpy.random.SeedSequence(root_seed, spawn_key=key)`` with the
purpose's spawn key from :data:`PURPOSES`. Learning run i uses the key ``(i,)``;
the other purposes use fixed keys far above any run index (the smallest is
0x1417 = 5143), so the streams of learning runs 0 .. 5142 can never coincide
with a demonstration, evaluation or imitation-check stream.

Examples
--------
>>> from zpolicy import streams
>>> rng = streams.generator(0, "learning", 3)  # run 3 under root seed 0
>>> streams.sequence(0, "demonstration").spawn_key
(56880,)
"""

from __future__ import annotations

import numpy as np

__all__ = ["PURPOSES", "sequence", "generator"]

#: Purpose -> (spawn key, or None if the key is the run index; what the stream drives).
PURPOSES = {
    "learning": (None, "one learning run (index = the run): exploration, sensor noise and line search"),
    "demonstration": ((0xDE30,), "the demonstrator's sensor noise and hand jitter"),
    "evaluation": ((0xE7A1,), "sensor noise of the noise-seeded evaluation trials"),
    "imitation_check": ((0x1417,), "exploration and sensor noise of the closed-loop check of an imitation"),
}


def sequence(root_seed: int, purpose: str, index: int | None = None) -> np.random.SeedSequence:
    """The seed sequence of one named stream.

    Parameters
    ----------
    root_seed : int
        The experiment's root seed, >= 0.
    purpose : str
        A key of :data:`PURPOSES`.
    index : int, optional
        The learning run; required for ``"learning"``, not allowed for the others.

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(root_seed, spawn_key=(index,))`` for ``"learning"``, else
        ``SeedSequence(root_seed, spawn_key=PURPOSES[purpose][0])``.

    Raises
    ------
    ValueError
        For an unknown purpose, a missing or unexpected index, or a root seed or
        index that is None, negative or not an int.
    """
    if purpose not in PURPOSES:
        raise ValueError(f"purpose must be one of {sorted(PURPOSES)}, got {purpose!r}")
    root_seed = _non_negative_int(root_seed, "root_seed")
    key = PURPOSES[purpose][0]
    if key is None:
        if index is None:
            raise ValueError(f"index must be given for purpose {purpose!r} (the run), got None")
        key = (_non_negative_int(index, "index"),)
    elif index is not None:
        raise ValueError(f"index must be None for purpose {purpose!r}, got {index!r}")
    return np.random.SeedSequence(root_seed, spawn_key=key)


def generator(root_seed: int, purpose: str, index: int | None = None) -> np.random.Generator:
    """``numpy.random.default_rng(sequence(root_seed, purpose, index))``; see :func:`sequence`."""
    return np.random.default_rng(sequence(root_seed, purpose, index))


def _non_negative_int(value: object, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name} must be an int >= 0, got {value!r}")
    return int(value)
