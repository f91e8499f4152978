"""The batch's default split on a GPU (batch/choose.py's gpu_workers): the workers
are the encoder pool, one per core, bounded by the jobs (start-up) and memory; --workers wins
(choose.local takes it as given)."""

from __future__ import annotations

from vkparallax.batch.choose import GPU_JOBS_PER_WORKER, WORKER_MEMORY, gpu_workers

ROOM = 64 * WORKER_MEMORY


def test_one_worker_per_core_on_a_big_batch():
    assert gpu_workers(16, 1, 10_000, ROOM) == 16
    assert gpu_workers(2, 1, 10_000, ROOM) == 2


def test_few_jobs_start_few_workers():
    assert gpu_workers(16, 1, GPU_JOBS_PER_WORKER * 4, ROOM) == 4
    assert gpu_workers(16, 1, 3, ROOM) == 1


def test_every_gpu_gets_a_worker_and_memory_bounds_the_rest():
    assert gpu_workers(16, 2, 5, ROOM) == 2
    assert gpu_workers(16, 1, 10_000, 3 * WORKER_MEMORY) == 3


def test_lavapipe_default_is_unchanged():
    from vkparallax.batch.choose import cpu_workers

    assert cpu_workers(16, ROOM) == 16


def test_the_work_is_counted_in_1080p_frames(tmp_path):
    """96 4K jobs are 384 1080p frames of work: 12 workers, not the 3 that 96 jobs give."""
    from vkparallax.batch import load_jobs
    from vkparallax.batch.choose import work_of
    from vkparallax.batch.prepare import prepare

    p = tmp_path / "jobs.toml"
    p.write_text(
        '[[job]]\noutput = "a.png"\nsize = "3840x2160"\n'
        '[[job]]\noutput = "b.png"\nsize = "1920x1080"\ngrid = true\n'
        '[[job]]\noutput = "c.png"\n'
    )
    items = [prepare(j, tmp_path / "out") for j in load_jobs(p).jobs]
    assert work_of(items) == 4 + 4 + 800 * 600 / (1920 * 1080)
    assert gpu_workers(16, 1, 96 * 4.0, ROOM) == 12
