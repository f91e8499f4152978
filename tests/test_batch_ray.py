"""`vkparallax batch --ray` on a real local Ray cluster (2 CPUs, loopback only, started once
for this module by the same `connect` the command uses, shut down after): the same bytes and
summary as local workers, and with shipped inputs and a SIGKILLed actor."""

from __future__ import annotations

import os
import signal

import pytest
from batchkit import JOBS, files, jobs_of, no_temps, run, write
from conftest import validation_on


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch-local")
    jobs = write(d / "jobs.toml", JOBS)
    res = run(jobs, d / "out", workers=2)
    assert res.exit_code == 0
    return jobs, d / "out", res


def test_ray_actors_give_the_bytes_and_summary_of_local_workers(cluster, local_run, tmp_path):
    import ray

    jobs, out, res = local_run
    rres = run(jobs, tmp_path / "out", ray="", workers=2)
    assert rres.exit_code == 0, [r.error for r in rres.records if r.error]
    assert rres.executor["executor"] == "ray" and rres.executor["workers"] == 2
    assert files(tmp_path / "out") == files(out)
    assert jobs_of(rres.summary) == jobs_of(res.summary)
    assert ray.is_initialized(), "a caller's own cluster is left running"
    info = rres.executor["worker_info"]
    assert len(info) == 2 and all(w["threads"] == "1" for w in info)
    if validation_on():
        assert all(w["validate"] for w in info) and rres.executor["validation_errors"] == 0
    assert ray.get_runtime_context().gcs_address.startswith("127.0.0.1:")


def test_ray_with_shipped_inputs_and_a_killed_actor(cluster, local_run, tmp_path):
    """Inputs and outputs as bytes through the object store; an actor SIGKILLed mid-job has
    its job retried on a fresh actor, and the files are still the local workers' bytes."""
    jobs, out, _ = local_run
    killed = []

    def kill_once(kind, **kw):
        if kind == "begun" and kw["job"] == "bricks_default_m2_pom" and kw["attempt"] == 1:
            os.kill(kw["pid"], signal.SIGKILL)
            killed.append(kw["pid"])

    rres = run(jobs, tmp_path / "out", ray="", workers=2, ship_inputs=True, on_event=kill_once)
    assert killed and rres.exit_code == 0
    rec = next(r for r in rres.records if r.job == "bricks_default_m2_pom")
    assert rec.status == "ok" and rec.attempts == 2
    assert f"(pid {killed[0]}) died" in rec.retried[0]
    assert files(tmp_path / "out") == files(out)
    no_temps(tmp_path / "out")
