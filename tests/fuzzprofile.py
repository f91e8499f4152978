"""Hypothesis settings for the fuzz tests (tests/test_fuzz_*.py): the `ci` profile that `make
test` runs (few examples, derandomized so a run is repeatable, about 40 s for all of them
together) and the `long` one that `tools/checks/fuzz.py --long` runs (VKPARALLAX_FUZZ=long; its
example count from VKPARALLAX_FUZZ_EXAMPLES, its seed from pytest's --hypothesis-seed)."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, settings

LONG = os.environ.get("VKPARALLAX_FUZZ", "ci") == "long"
LONG_EXAMPLES = int(os.environ.get("VKPARALLAX_FUZZ_EXAMPLES", "2000"))


def fuzz_settings(ci_examples: int, long_share: float = 1.0) -> settings:
    """`ci_examples` examples under `make test`; under the long profile LONG_EXAMPLES times
    `long_share` (a slow target takes a smaller share), random seeds."""
    return settings(
        max_examples=max(1, int(LONG_EXAMPLES * long_share)) if LONG else ci_examples,
        deadline=None,
        derandomize=not LONG,
        database=None,
        print_blob=True,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )
