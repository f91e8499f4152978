"""`vkparallax serve`'s time budget (hardening round 4): a frame is refused by its cost
predicted from the frames measured on this machine (it counted sample-pixels, so an exact
torus with pbr and soft shadows at a size that fit took seconds while a cheap pom frame could
be refused), the render thread is shared by recent render time, and a client cycling through
new variants (pipeline compiles, seconds each on lavapipe) cannot keep it to itself."""

from __future__ import annotations

import threading
import time

import pytest
from serveclient import Client, parts, run
from synthetic import raised_block

from vkparallax.scene import Scene, with_shape
from vkparallax.serve import BackgroundServer
from vkparallax.serve.costs import ALPHA, CLAMP, FRAME_BUDGET_MS, CostModel, factor, work
from vkparallax.serve.protocol import ProtocolError, frame_cost
from vkparallax.serve.renderloop import Job, RenderLoop

OLD_BUDGET = 2048 * 2048 * 128
"""The sample-pixel budget every frame was held to before (0.3.2's default)."""
TORUS = {"shape": "torus", "method": "exact", "shading": "pbr", "shadows": "soft"}


# -- the cost model --------------------------------------------------------------------------
def test_a_variant_is_predicted_from_its_own_frames():
    m = CostModel(prior_s=1e-9)
    s = Scene(width=100, height=50)
    m.record(s, 0.5, cold=True)  # the first frame compiles: not a sample of the rate
    assert m.compiles == 1 and m.compile_s == 0.5
    assert m.rate(s) == 1e-9
    m.record(s, 0.010, cold=False)
    assert m.predict([s]).seconds == pytest.approx(0.010)
    assert m.predict([s.replace(width=400, height=200)]).seconds == pytest.approx(0.160)
    p = m.predict([s])
    assert p.measured and not p.cold and p.calibrated
    # another variant, never measured: from the overall rate and its static factor
    t = with_shape(s, "torus").replace(method="exact")
    q = m.predict([t])
    assert q.cold and not q.measured
    assert q.seconds == pytest.approx(work(t) * factor(t) * m.rate())
    assert q.seconds > 5 * p.seconds


def test_one_slow_measurement_moves_the_rate_by_a_bounded_factor():
    m = CostModel()
    s = Scene(width=64, height=64)
    m.record(s, 0.001, cold=True)
    m.record(s, 0.001, cold=False)
    r = m.rate(s)
    m.record(s, 1.0, cold=False)  # 1000x: a machine busy for a moment
    assert m.rate(s) == pytest.approx(r + ALPHA * (CLAMP - 1) * r)
    for _ in range(20):  # and back
        m.record(s, 0.001, cold=False)
    assert m.rate(s) == pytest.approx(r, rel=0.01)


def test_check_names_the_prediction_and_the_budget():
    m = CostModel()
    big = Scene(width=2048, height=2048, max_samples=4096, min_samples=8)
    with pytest.raises(ProtocolError, match=r"predicted .* over this server's budget of 500 ms"):
        m.check([big], FRAME_BUDGET_MS)
    m.check([Scene(width=320, height=240)], FRAME_BUDGET_MS)
    with pytest.raises(ProtocolError, match="cap of 1,000"):  # --frame-budget, when given
        m.check([Scene(width=320, height=240)], FRAME_BUDGET_MS, 1000)


# -- the server ------------------------------------------------------------------------------
def test_an_exact_torus_frame_is_refused_once_its_cost_is_known_and_cheap_pom_is_not():
    """The probe's pair: a 320x240 pom frame at 128 samples is accepted; the exact torus with
    pbr and soft shadows at 2048x2048 -- a size the sample-pixel budget accepted -- is refused
    once a frame of it was measured (it takes seconds here)."""
    options, catalog = parts("--size", "320x240")
    big = with_shape(Scene(width=2048, height=2048), "torus").replace(
        method="exact", shading="pbr", shadows="soft"
    )
    assert frame_cost([big]) <= OLD_BUDGET  # what 0.3.2 let through
    with BackgroundServer(options, catalog) as bg:

        async def frame(c: Client, **fields) -> dict:
            k = await c.send(type="set", fields=fields)
            got = await c.until(lambda it: it[0] != "frame" or it[1]["input"] == k, 300)
            assert got[0] == "frame", got  # accepted
            return got[1]

        async def scenario():
            async with Client(bg.url) as c:
                await c.settled(timeout=300)
                got = await frame(c, max_samples=128, min_samples=8)
                assert got["state"]["scene"]["max_samples"] == 128
                await frame(c, **TORUS, width=128, height=96)  # cold: compiles
                warm = await frame(c, light=[0.5, 1.0, 0.75])  # warm: a sample of its rate
                k = await c.send(type="set", fields={"width": 2048, "height": 2048})
                item = await c.until(lambda it: it[0] != "frame", timeout=300)
                return warm, k, item

        warm, k, item = run(scenario(), timeout=900)
        assert bg.server.renderloop.costs.predict([big]).measured
        if warm["render_ms"] * (2048 * 2048) / (128 * 96) < 2 * FRAME_BUDGET_MS:
            pytest.skip(f"this device renders the torus fast ({warm['render_ms']} ms)")
        assert item[0] == "text" and item[1]["type"] == "error", item
        msg = item[1]["message"]
        assert item[1]["seq"] == k and "predicted" in msg and "torus, exact, pbr" in msg, msg
        assert "measured here" in msg and "500 ms" in msg, msg


def test_the_starting_scene_is_checked_by_time():
    from vkparallax.cli import build_parser
    from vkparallax.cli.serve import _check_budget, options_from_args
    from vkparallax.errors import UsageError

    def check(*flags: str) -> None:
        args = build_parser().parse_args(["serve", *flags])
        _check_budget(Scene(), options_from_args(args))

    check("--size", "2048x2048")
    with pytest.raises(UsageError, match="frame-budget-ms"):
        check("--size", "2048x2048", "--frame-budget-ms", "10")
    with pytest.raises(UsageError, match="frame-budget sets the cap"):
        check("--size", "320x240", "--frame-budget", "1000")


# -- the render thread's share ---------------------------------------------------------------
def _variants() -> list[Scene]:
    base = Scene(width=96, height=72)
    out = []
    for shape, method in (("torus", "exact"), ("sphere", "cone"), ("cube", "relief")):
        for shading in ("pbr", "lab"):
            out.append(with_shape(base, shape).replace(method=method, shading=shading))
    return out


def test_a_client_cycling_through_new_variants_does_not_keep_the_render_thread():
    """A asks for a new variant (a pipeline compile) as soon as each frame is back; B presses
    keys. B's frame always starts right after the job in progress (never behind a second of
    A's), and A starts a cold job only while its recent compile time is within the allowance:
    checked on the loop's own trace, so the machine's speed does not matter."""
    half_life = 0.5
    loop = RenderLoop(half_life_s=half_life)
    loop.compile_allowance_s = 0.1
    loop.start()
    m = raised_block(16, 4, 12)
    cheap = Scene(width=48, height=36, mode=1)
    try:
        loop.submit(("B", "frame"), Job((cheap,), m)).result(120)  # B's variant is warm
        done = threading.Event()

        def cycle() -> None:
            try:
                for s in _variants():
                    loop.submit(("A", "frame"), Job((s,), m)).result(300)
            finally:
                done.set()

        a = threading.Thread(target=cycle)
        a.start()
        presses = 0
        while not done.wait(0.05):  # a key press: the light moves (the same variant)
            lit = cheap.replace(light=(0.5, 1.0, 0.7 + 0.1 * (presses % 2)))
            loop.submit(("B", "frame"), Job((lit,), m)).result(300)
            presses += 1
        a.join()
    finally:
        loop.close()
    trace = list(loop.trace)[1:]
    a_jobs = [t for t in trace if t.key[0] == "A"]
    b_jobs = [t for t in trace if t.key[0] == "B"]
    assert len(a_jobs) == len(_variants()) and all(t.cold for t in a_jobs)
    assert presses >= 3 and loop.held > 0
    for b in b_jobs:  # B never waits behind more than the job in progress
        jumped = [t for t in a_jobs if b.submitted < t.started < b.started]
        assert not jumped, (b, jumped)
        longest_a = max(t.ended - t.started for t in a_jobs)
        assert b.ended - b.submitted <= longest_a + 2 * (b.ended - b.started) + 1.0
    for j in a_jobs:  # the compile allowance held at each cold start
        recent = sum(
            (t.ended - t.started) * 0.5 ** ((j.started - t.ended) / half_life)
            for t in a_jobs
            if t.ended <= j.started
        )
        assert recent <= loop.compile_allowance_s * (1 + 1e-6), (j, recent)


def test_the_session_with_less_recent_render_time_goes_first():
    """C's job blocks the thread while A's cold job and B's warm one wait: B goes first (A's
    job is charged its expected compile), whatever the order they came in."""
    loop = RenderLoop()
    loop.start()
    try:
        release, order = threading.Event(), []
        m = raised_block(16, 4, 12)

        def material(tag: str, wait: bool = False):
            def make():
                order.append(tag)
                if wait:
                    release.wait(30)
                return m

            return make

        warm = (Scene(width=24, height=18),)
        loop.submit(("B", "frame"), Job(warm, m)).result(120)  # B's variant has been rendered
        first = loop.submit(("C", "frame"), Job(warm, material("C", wait=True)))
        deadline = time.monotonic() + 30
        while not order and time.monotonic() < deadline:
            time.sleep(0.01)
        cold = (with_shape(Scene(width=24, height=18), "torus").replace(method="exact"),)
        later = [
            loop.submit(("A", "frame"), Job(cold, material("A"))),
            loop.submit(("B", "frame"), Job(warm, material("B"))),
        ]
        assert loop.charge(Job(cold, m)) > loop.charge(Job(warm, m))
        release.set()
        for f in (first, *later):
            f.result(120)
        assert order == ["C", "B", "A"], order
        assert loop.used("A") > 0 and loop.compiled("A") > 0
    finally:
        loop.close()
