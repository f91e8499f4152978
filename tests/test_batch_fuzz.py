"""Property-based fuzzing of what batch reads from disk: the jobs file (arbitrary bytes as
TOML, JSON or CSV, and structurally valid documents of wrong keys and values) and the
--resume journal (arbitrary bytes, torn lines, records with hostile fields). Batch either
plans the file or refuses it with one line (a VkParallaxError: exit 2 or 1 from the command),
never another exception; --resume with any journal never crashes and never keeps more than
a clip's frames.

Most examples stop at the plan (load_jobs + plan + resume: no Vulkan); a few run the command
end to end. Profiles: `ci` (default, derandomized, a few seconds) and `nightly`:

    VKPARALLAX_FUZZ=long python -m pytest tests/test_batch_fuzz.py -q
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import os
import shutil
from pathlib import Path

import pytest
from batchkit import run, write
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vkparallax.batch import load_jobs, summary
from vkparallax.batch.items import MaterialSpec, Status
from vkparallax.batch.plan import plan, resume
from vkparallax.batch.worker import job_material
from vkparallax.cli import main
from vkparallax.errors import VkParallaxError

settings.register_profile(
    "batch-ci",
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
settings.register_profile(
    "batch-nightly",
    max_examples=5000,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
LONG = os.environ.get("VKPARALLAX_FUZZ") == "long"
FUZZ = settings.get_profile("batch-nightly" if LONG else "batch-ci")
END_TO_END = settings(FUZZ, max_examples=200 if LONG else 4)

TINY = '[defaults]\nsize = "16x12"\nmax_samples = 8\n'


@functools.cache
def _cached_material(spec: MaterialSpec) -> object:
    return job_material(spec)


def _load(spec: MaterialSpec) -> object:
    """A clip's material, loaded once for every example (built-ins are generated)."""
    return _cached_material(spec)


# -- strategies ------------------------------------------------------------------------------
TOP = ["template", "defaults", "job", "jobs", "product", "products", "animate", "jbo"]
KEYS = [
    "output", "name", "flags", "command", "mode", "method", "eye", "target", "fov", "size",
    "max_samples", "min-samples", "material", "color", "normal", "height", "depth_out", "grid",
    "specular", "backend", "preset", "frames", "fps", "duration", "caption", "keyframes", "crf",
    "materials", "views", "modes", "methods", "sizes", "resume", "device", "shadows", "zzz",
]  # fmt: skip
WORDS = [
    "bricks", "shapes", "noise", "cobbles", "orbit", "spin", "modes", "pom", "cone", "steep",
    "0,0.3,2", "64x48", "16x12", "0x0", "a.png", "b.jpg", "../x.png", "/tmp/x.png", "frames/",
    "clip.mp4", "clip.gif", "x.webm", "summary.json", "{material}_{index}.png", "{nope}.png",
    "{0}", "{material!r:>9}", "*/", "nope/*/", "--mode 2", "--frobnicate", "-o x.png", "'",
    "default", "grazing", "down", "render", "animate", "true", "no", "", " ", "\u00e9\u00df",
]  # fmt: skip
NUMBERS = st.one_of(
    st.integers(-3, 64),
    st.floats(-2.0, 40.0, allow_nan=False),
    st.sampled_from([0, 4, 2**31, -(2**63), float("inf"), float("nan")]),
)
SCALARS = st.one_of(st.booleans(), NUMBERS, st.sampled_from(WORDS), st.text(max_size=8))
VALUES = st.one_of(
    SCALARS,
    st.lists(st.one_of(NUMBERS, st.sampled_from(WORDS)), max_size=4),
    st.lists(st.dictionaries(st.sampled_from(["name", "eye", "fov", "x"]), SCALARS), max_size=2),
)
TABLES = st.dictionaries(st.sampled_from(KEYS), VALUES, max_size=6)
DOCS = st.dictionaries(
    st.sampled_from(TOP),
    st.one_of(st.lists(TABLES, max_size=3), TABLES, SCALARS),
    max_size=4,
)


def _toml_value(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if v != v else ("inf" if v == float("inf") else repr(v))
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(c) for c in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def toml(doc: dict) -> str:
    """A document as TOML: scalars first, tables as [k], lists of tables as [[k]]."""
    head, body = [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            body.append(f"[{json.dumps(k)}]")
            body += [f"{json.dumps(a)} = {_toml_value(b)}" for a, b in v.items()]
        elif isinstance(v, list) and v and all(isinstance(t, dict) for t in v):
            for t in v:
                body.append(f"[[{json.dumps(k)}]]")
                body += [f"{json.dumps(a)} = {_toml_value(b)}" for a, b in t.items()]
        else:
            head.append(f"{json.dumps(k)} = {_toml_value(v)}")
    return "\n".join(head + body) + "\n"


def csv_text(rows: list[dict]) -> str:
    import csv

    header = list(dict.fromkeys(k for r in rows for k in r)) or ["output"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    for r in rows:
        w.writerow(["" if r.get(h) is None else str(r.get(h)) for h in header])
    return buf.getvalue()


# -- the property ----------------------------------------------------------------------------
def planned_or_refused(path: Path, outdir: Path) -> None:
    """The file plans (every bad job failed alone, with one line) or is refused with one
    line; nothing else, and nothing written."""
    try:
        p = plan(load_jobs(path), outdir, load=_load)
    except VkParallaxError as e:
        assert str(e).strip() and "\n" not in str(e), repr(str(e))
        return
    finally:
        assert not outdir.exists(), "planning wrote something"
    for r in p.records:
        assert r.status in (Status.NOT_RUN, Status.FAILED)
        assert "\n" not in r.error and (r.status != Status.FAILED or r.error)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    (d / "c.png").write_bytes(b"\x89PNG\r\n\x1a\n")  # a texture that exists (and is bad)
    return d


@FUZZ
@given(data=st.binary(max_size=300), suffix=st.sampled_from([".toml", ".json", ".csv"]))
def test_jobs_files_of_arbitrary_bytes(scratch, data, suffix):
    path = scratch / f"bytes{suffix}"
    path.write_bytes(data)
    planned_or_refused(path, scratch / "out")


@FUZZ
@given(doc=DOCS, form=st.sampled_from(["toml", "json", "csv"]))
def test_jobs_files_of_wrong_keys_and_values(scratch, doc, form):
    if form == "toml":
        text = toml(doc)
    elif form == "json":
        text = json.dumps(doc)
    else:
        rows = [t for v in doc.values() for t in (v if isinstance(v, list) else [v])]
        text = csv_text([t for t in rows if isinstance(t, dict)])
    path = scratch / f"doc.{form}"
    path.write_text(text, encoding="utf-8")
    planned_or_refused(path, scratch / "out")


@END_TO_END
@given(data=st.binary(max_size=200), suffix=st.sampled_from([".toml", ".json", ".csv"]))
def test_the_command_on_arbitrary_bytes_exits_2_with_one_line(scratch, data, suffix):
    path = scratch / f"cli{suffix}"
    path.write_bytes(data)
    try:
        p = plan(load_jobs(path), scratch / "out", load=_load)
    except VkParallaxError:
        p = None
    if p is not None and (p.items or p.clips):
        return  # it would render: the structured tests and the run tests cover that
    out = scratch / "cli-out"
    shutil.rmtree(out, ignore_errors=True)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["batch", str(path), "-o", str(out), "--workers", "1", "--no-progress"])
    text = err.getvalue()
    assert "Traceback" not in text and "internal error" not in text, text
    if p is None:
        assert code == 2 and text.count("\n") == 1, (code, text)
    else:
        assert code == 1  # every job failed alone


# -- the journal -----------------------------------------------------------------------------
CLIPS = TINY + (
    '[[job]]\nname = "still"\n'
    '[[animate]]\noutput = "folder/"\nframes = 4\n'
    '[[animate]]\noutput = "clip.gif"\nframes = 3\n'
)
OUTPUTS = ["still.png", "folder/", "clip.gif", "other.png"]


@pytest.fixture(scope="module")
def clips_file(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzzjournal")
    path = write(d / "jobs.toml", CLIPS)
    params = {r.output: r.params for r in plan(load_jobs(path), d / "out", load=_load).records}
    return path, params


def _records(params: dict[str, str]) -> st.SearchStrategy[bytes]:
    ranges = st.lists(
        st.one_of(
            st.lists(st.integers(-(2**40), 2**40), min_size=0, max_size=3),
            st.sampled_from([[0, 10**9], [0, 2], [True, 3], "x", None]),
        ),
        max_size=4,
    )
    record = st.fixed_dictionaries(
        {
            "output": st.sampled_from(OUTPUTS),
            "status": st.sampled_from(["ok", "skipped", "partial", "failed", 7, None]),
            "params": st.one_of(st.sampled_from(sorted(params.values())), st.text(max_size=4)),
        },
        optional={"frames_done": st.one_of(ranges, st.integers(), st.text(max_size=3))},
    )
    line = record.map(lambda r: json.dumps(r).encode())
    torn = st.tuples(line, st.integers(0, 60)).map(lambda t: t[0][: t[1]])
    return st.one_of(line, torn, st.binary(max_size=40))


@st.composite
def journals(draw, params):
    lines = draw(st.lists(_records(params), max_size=6))
    return b"\n".join(lines) + draw(st.sampled_from([b"", b"\n"]))


@FUZZ
@given(data=st.data())
def test_resume_with_any_journal_never_crashes(clips_file, tmp_path_factory, data):
    path, params = clips_file
    outdir = tmp_path_factory.mktemp("resume")
    (outdir / "folder").mkdir()
    (outdir / summary.JOURNAL).write_bytes(data.draw(journals(params)))
    if data.draw(st.booleans()):
        (outdir / summary.SUMMARY_JSON).write_bytes(data.draw(journals(params)))
    p = plan(load_jobs(path), outdir, load=_load)
    left = resume(p, outdir)
    for c in p.clips:
        assert c.kept <= frozenset(range(c.total))
    assert len(left.items) + len(left.clips) <= 3


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzzdone")
    path = write(d / "jobs.toml", CLIPS)
    res = run(path, d / "out", workers=1)
    assert res.exit_code == 0, [r.error for r in res.records]
    return path, d / "out", {r.output: r.params for r in res.records}


@END_TO_END
@given(data=st.data())
def test_the_command_resumes_with_any_journal(finished, tmp_path_factory, data):
    path, done, params = finished
    out = tmp_path_factory.mktemp("cli") / "out"
    shutil.copytree(done, out)
    (out / summary.JOURNAL).write_bytes(data.draw(journals(params)))
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["batch", str(path), "-o", str(out), "--resume", "--workers", "1"])
    assert code == 0, err.getvalue()
    assert "Traceback" not in err.getvalue() and "internal error" not in err.getvalue()
    jobs = json.loads((out / summary.SUMMARY_JSON).read_text())["jobs"]
    assert all(j["status"] in ("ok", "skipped") for j in jobs)
