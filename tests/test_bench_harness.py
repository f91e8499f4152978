"""The one measurement loop (vkparallax/bench/harness.py): warm-up rounds untimed, every case
once per round in the order given, per-round values aligned across cases, a case's own
figures kept over the harness's, the rounds timed so far kept on Ctrl-C."""

import pytest

from vkparallax.bench import system
from vkparallax.bench.harness import Rounds, interleaved


def test_rounds_interleave_cases_after_the_warmup():
    calls = []
    cases = {k: (lambda k=k: calls.append(k)) for k in ("a", "b", "c")}
    ticks = []
    rounds = interleaved(cases, warmup=2, repeat=3, tick=ticks.append)
    assert calls == ["a", "b", "c"] * 5
    assert len(ticks) == 15
    for k in cases:
        assert len(rounds.values(k, "wall")) == 3 and len(rounds.values(k, "cpu")) == 3
        assert rounds.median(k) is not None and rounds.median(k) >= 0


def test_a_case_keeps_its_own_figures_and_rounds_stay_aligned():
    n = iter(range(100))

    def a():
        i = next(n)
        return {"wall": float(i), "gpu": None if i == 2 else 2.0 * i}

    b_wall = iter([1.0, 2.0, 4.0, 8.0])
    rounds = interleaved({"a": a, "b": lambda: {"wall": next(b_wall)}}, warmup=1, repeat=3)
    # round 0 is the warm-up (a: 0); timed rounds: a = 1, 2, 3; b = 2, 4, 8
    assert rounds.values("a") == [1.0, 2.0, 3.0]
    assert rounds.values("a", "gpu") == [2.0, None, 6.0]
    assert rounds.median("a", "gpu") == 4.0  # the unmeasured round left out
    assert rounds.values("b", "gpu") == []
    assert rounds.median("b") == 4.0
    assert rounds.ratios("b", "a") == [2.0, 2.0, 8.0 / 3.0]
    assert rounds.ratio("b", "a") == 2.0
    assert rounds.medians()["a"]["wall"] == 2.0
    with pytest.raises(ValueError):
        rounds.must("b", "gpu")


def test_a_metric_a_round_leaves_out_is_none_in_that_round():
    r = Rounds()
    r.record("x", {"wall": 1.0})
    r.record("x", {"wall": 2.0, "gpu": 5.0})
    r.record("x", {"wall": 3.0})
    assert r.values("x", "gpu") == [None, 5.0, None]
    assert r.values("x", "wall") == [1.0, 2.0, 3.0]


def test_ctrl_c_keeps_the_rounds_timed_so_far():
    left = iter(range(5))

    def frame():
        if next(left) == 4:
            raise KeyboardInterrupt
        return {"wall": 1.0}

    rounds = Rounds()
    with pytest.raises(KeyboardInterrupt):
        interleaved({"a": frame, "b": frame}, warmup=1, repeat=5, into=rounds)
    # calls 0, 1: warm-up; 2 (a), 3 (b): round 1; 4 (a): raised
    assert rounds.values("a") == [1.0] and rounds.values("b") == [1.0]


def test_machine_facts_name_the_cpu_and_the_device():
    rounds = interleaved({"a": lambda: None}, 0, 1, device="llvmpipe (LLVM 15.0.7, 256 bits)")
    m = rounds.machine
    assert m["cpu"] == system.cpu_model() and m["usable_cpus"] >= 1
    assert m["device"].startswith("llvmpipe")
    line = system.machine_line(m["device"])
    assert m["cpu"] in line and "shared machine" in line and "llvmpipe" in line
