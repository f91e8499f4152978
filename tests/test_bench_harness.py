"""The one measurement loop (vkparallax/bench/harness.py): warm-up rounds untimed, every case
once per round in the order given, per-round values aligned across cases, a case's own
figures kept over the harness's, the rounds timed so far kept on Ctrl-C."""

import ast
from pathlib import Path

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


# -- every benchmark uses it --------------------------------------------------------------------
ROOT = Path(__file__).resolve().parents[1]
OWN_LOOPS = {
    "tools/figures/serve_fairness.py": "a distribution of key-press latencies, not cases",
    "tools/figures/png_encoders.py": "a thread pool's throughput: one timed batch per encoder",
}
"""Files that time spans inside a loop of their own, and why that is not the harness's loop."""


def timing_loops(path: Path) -> list[int]:
    """Lines of the loops of a file that time by hand: a `for`/`while` whose body reads
    `perf_counter`, or a `for` over a warm-up or repeat count (`range(cfg.warmup)`,
    `range(args.repeat)`, `range(rounds)`)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.For, ast.While)):
            continue
        timed = any(
            isinstance(n, ast.Attribute) and n.attr == "perf_counter"
            for stmt in node.body
            for n in ast.walk(stmt)
        )
        counts = (
            isinstance(node, ast.For)
            and isinstance(node.iter, ast.Call)
            and ast.unparse(node.iter.func) == "range"
            and any(w in ast.unparse(node.iter) for w in ("warmup", "repeat", "rounds"))
        )
        if timed or counts:
            out.append(node.lineno)
    return out


def test_no_benchmark_writes_its_own_timing_loop():
    files = [*(ROOT / "vkparallax" / "bench").glob("*.py"), *(ROOT / "tools").rglob("*.py")]
    found = {str(p.relative_to(ROOT)): timing_loops(p) for p in files if p.name != "harness.py"}
    mine = {k: v for k, v in found.items() if v and k not in OWN_LOOPS}
    assert not mine, f"timing loops outside vkparallax.bench.harness: {mine}"
    assert all(found[k] for k in OWN_LOOPS), "an allowed loop is gone: drop it from OWN_LOOPS"


def test_the_loop_finder_finds_a_loop(tmp_path):
    path = tmp_path / "probe.py"
    path.write_text("import time\nfor _ in range(3):\n    t0 = time.perf_counter()\n")
    assert timing_loops(path) == [2]
    path.write_text("for _ in range(cfg.warmup):\n    frame()\nfor x in xs:\n    pass\n")
    assert timing_loops(path) == [1]
