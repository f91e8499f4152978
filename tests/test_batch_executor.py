"""The execute stage's one interface: the local pool and Ray implement every method of the
Executor protocol with its signature, so the scheduler cannot tell them apart."""

from __future__ import annotations

import inspect

import pytest

from vkparallax.batch.cluster import RayExecutor
from vkparallax.batch.executor import Executor
from vkparallax.batch.local import LocalExecutor

METHODS = [n for n, v in vars(Executor).items() if inspect.isfunction(v) and not n.startswith("_")]


def test_the_protocol_has_the_schedulers_methods():
    assert set(METHODS) == {"start", "idle", "submit", "poll", "restart", "pid", "drain", "close"}


@pytest.mark.parametrize("cls", [LocalExecutor, RayExecutor], ids=lambda c: c.__name__)
def test_each_executor_implements_the_protocol(cls):
    for name in METHODS:
        want = inspect.signature(getattr(Executor, name))
        got = inspect.signature(getattr(cls, name))
        assert list(got.parameters) == list(want.parameters), (cls.__name__, name)
        assert got.return_annotation == want.return_annotation, (cls.__name__, name)
    assert isinstance(cls.name, str) and cls.slots == 0
