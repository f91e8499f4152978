"""Shared fixtures: one Renderer for the session (validation on under `make test`), and an
autouse check that fails any test after which the validation layer reported an error."""

from __future__ import annotations

import os

import pytest

from vkparallax.vk.context import VALIDATION_LOG


@pytest.fixture(scope="session")
def renderer():
    from vkparallax.render import Renderer

    with Renderer("auto") as r:
        yield r


@pytest.fixture(autouse=True)
def _no_validation_errors():
    start = len(VALIDATION_LOG)
    yield
    errors = [m for s, m in VALIDATION_LOG[start:] if s == "error"]
    if errors:
        pytest.fail(f"{len(errors)} validation error(s), first: {errors[0]}", pytrace=False)


@pytest.fixture(scope="session")
def materials():
    from vkparallax.textures import builtin_names, load_material

    return {n: load_material(n) for n in builtin_names()}


def validation_on() -> bool:
    from vkparallax.vk.context import validation_requested

    return validation_requested()


def skip_or_fail(reason: str) -> None:
    """Skip a test whose tool is missing, except under `make test` (VKPARALLAX_STRICT=1),
    which installs every tool: there a missing one is a failure, not a quiet skip."""
    if os.environ.get("VKPARALLAX_STRICT", "") not in ("", "0"):
        pytest.fail(f"{reason} (VKPARALLAX_STRICT: `make test` installs it)", pytrace=False)
    pytest.skip(reason)


@pytest.fixture(scope="module")
def cluster():
    """A real local Ray cluster (2 CPUs, loopback only) for one test module, started by the
    same `connect` the command uses."""
    try:
        import ray  # noqa: F401
    except ImportError:
        skip_or_fail("ray is not installed (pip install 'vkparallax[cluster]')")
    from vkparallax.batch.cluster import connect, disconnect

    connection = connect("local", num_cpus=2)
    assert connection == "local"
    yield
    disconnect(connection)
