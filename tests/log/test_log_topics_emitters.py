"""The logger's emitters: the rewritten fast forms give the bytes of the table's plain expressions.

:func:`mavfc.log.topics.indexed` turns ``m.field`` into subscripts and unpacks spread vectors into
locals; a mistake there would put wrong numbers in every log without failing a read. Each entry is
packed from a record whose every field is distinct, both ways, and compared byte for byte.
"""

from __future__ import annotations

import random
import typing
from enum import IntEnum
from typing import Any

import pytest

from mavfc.log import topics
from mavfc.msgs import VehicleAttitude


def _sample(cls: type, seed: int) -> Any:
    """A record of ``cls`` with every field set to a value no other field has."""
    rng = random.Random(seed)
    hints = typing.get_type_hints(cls)
    values: list[Any] = []
    for name in cls._fields:  # type: ignore[attr-defined]
        h = hints[name]
        if h is bool:
            values.append(rng.random() < 0.5)
        elif isinstance(h, type) and issubclass(h, IntEnum):
            values.append(rng.choice(list(h)))
        elif h is int:  # times are large; counts and ids fit the log's uint8 fields
            values.append(rng.randrange(1, 2**40) if name.endswith("_us") else rng.randrange(0, 250))
        elif h is float:
            values.append(rng.uniform(-3.0, 3.0))
        elif h is str:
            values.append("x")
        else:
            args = typing.get_args(h)
            n = len(args) if Ellipsis not in args else len(cls._field_defaults.get(name, (0.0,) * 3))  # type: ignore[attr-defined]
            inner = args[0] if args else float
            lo = 0 if name.endswith("_clipping") else -5  # counts are unsigned, saturation flags signed
            values.append(tuple(rng.randrange(lo, 5) if inner is int else rng.uniform(-1.0, 1.0) for _ in range(n)))
    return cls(*values)


_EXPR_TOPICS = [t for t in topics.TABLE if t.expr]


@pytest.mark.parametrize("entry", _EXPR_TOPICS, ids=[t.ulog_name for t in _EXPR_TOPICS])
def test_indexed_form_packs_the_same_bytes_as_the_plain_expression(entry: topics.LoggedTopic) -> None:
    ns = topics.expr_namespace(250.0)
    fmt = entry.format()
    fast = entry.emitter(fmt, 7, lambda _n: None, ns)
    plain = fmt.compile(7, entry.expr, ns)
    for seed in range(5):
        m = _sample(entry.record_type, seed)
        if entry.ulog_name == "actuator_outputs":  # both branches of the armed test
            m = m._replace(armed=bool(seed % 2))
        assert fast(m) == plain(m)


def test_indexed_unpacks_vectors_and_constants_instead_of_spreading_them() -> None:
    prologue, expr = topics.indexed("m.timestamp_us, m.timestamp_sample_us, *m.q_wxyz, *ZEROS12",
                                    VehicleAttitude, {"ZEROS12": (0.0,) * 12})
    assert "*" not in expr and ".timestamp" not in expr
    assert prologue == ["_q_wxyz_0, _q_wxyz_1, _q_wxyz_2, _q_wxyz_3, = m[2]",
                        ", ".join(f"_ZEROS12_{k}" for k in range(12)) + ", = ZEROS12"]
    assert expr.startswith("m[0], m[1], _q_wxyz_0")
