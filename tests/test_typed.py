"""pipeline.core.config.typed keeps what OmegaConf checked flat values to: the same answers as checking anew.

A stage types its sections twice (before Hydra and in its task) and a test process hundreds of times; the values
of one dataclass that OmegaConf converted once are handed out again (as a copy) for the same values, told apart
by their repr (1, 1.0, True and "1" are four inputs).
"""

from __future__ import annotations

import pytest

from pipeline.core import config
from pipeline.core.config import Axis, ConfigError, TrainConfig, typed

SECTIONS = [
    (Axis, {"low": 0, "high": 1, "count": 2}),
    (Axis, {"low": 0.0, "high": 1.0, "count": 2}),
    (Axis, {"low": 1, "high": 1, "count": 2}),
    (Axis, {"low": True, "high": 1, "count": 2}),  # equal to the one before (True == 1), but refused
    (Axis, {"low": "0", "high": "1", "count": "2"}),
    (Axis, {"low": 0, "high": 1, "count": 2.5}),
    (Axis, {"low": 0, "high": 1, "count": 2.0}),
    (Axis, {"low": 0, "high": 1, "count": True}),
    (Axis, {"low": 0, "high": "abc", "count": 2}),
    (Axis, {"low": 2, "high": 1, "count": 2}),
    (Axis, {"count": 2, "high": 1, "low": 0}),
    (TrainConfig, {"runs": 2, "start": [0, 0.1]}),
    (TrainConfig, {"runs": 2, "start": [0.0, 0.1]}),
    (TrainConfig, {"runs": 2, "start": ["0", 0.1]}),
    (TrainConfig, {"runs": 2, "start": []}),
    (TrainConfig, {"runs": 2, "start": [None]}),
    (TrainConfig, {"runs": 0, "start": [0]}),
]


def _outcome(cls, node):
    try:
        section = typed(cls, node, "sec")
    except ConfigError as err:
        return ("error", str(err))
    return ("ok", type(section), repr(section))


def test_kept_values_give_what_a_fresh_check_gives():
    fresh = []
    for cls, node in SECTIONS:
        config._CHECKED.clear()
        fresh.append(_outcome(cls, node))
    config._CHECKED.clear()
    for _ in range(2):  # the first pass fills the cache, the second reads it
        assert [_outcome(cls, node) for cls, node in SECTIONS] == fresh
    assert {o[0] for o in fresh} == {"ok", "error"}


def test_each_typed_section_is_its_own_object():
    node = {"runs": 2, "start": [0.0, 0.1]}
    first = typed(TrainConfig, node, "train")
    first.start.append(9.0)
    second = typed(TrainConfig, node, "train")
    assert second.start == [0.0, 0.1] and second is not first
    assert node == {"runs": 2, "start": [0.0, 0.1]}


def test_a_failed_check_is_not_kept():
    bad = {"low": 0, "high": "abc", "count": 2}
    for _ in range(2):
        with pytest.raises(ConfigError, match=r"^sec\.high: "):
            typed(Axis, bad, "sec")
