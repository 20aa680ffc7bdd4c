"""Run planning attempts up to `workers` at a time, in spawned single-process pools.

Each attempt is one single-threaded HiGHS solve, so two cores run two attempts in the time
of one. The first attempt runs in this process while one spawned worker starts (~1 s of
imports) and takes the second, so an object certified by its first attempt pays nothing and
no core is oversubscribed; the next worker starts once this process is free. Workers are
killed when the caller stops (certified, or out of time). A daemonic process may not have
children: there, attempts run one after another (the planner node's worker is not daemonic
for this reason).

The jobs come from an object with `take(lane) -> (ticket, args) | None`, `count` (lanes) and
`done` (set: start nothing new), the level policy's `Lanes`; nothing here knows what an
attempt is.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Callable, Iterator


def completed_attempts(
    jobs, workers: int, run: Callable, deadline: float | None = None
) -> Iterator[tuple[tuple[int, int], object, list[tuple[int, int]]]]:
    """Run `run(*args)` for each job, up to `workers` at a time; yields (ticket, outcome,
    tickets of the attempts still running) as they finish. Past `deadline` (perf_counter)
    the workers' attempts still running are stopped and yielded with outcome None: an
    attempt keeps to its share of the time limit in the MILP, but the QP polish's ProxQP
    fallback has no time limit of its own (it can run for about a minute on a large QP)
    and must not hold the call."""
    if workers <= 1 or multiprocessing.current_process().daemon:
        while (job := jobs.take(0)) is not None:
            yield job[0], run(*job[1]), []
        return
    first = jobs.take(0)
    if first is None:
        return
    yield from _in_workers(jobs, workers, run, deadline, first)


def _in_workers(jobs, workers: int, run: Callable, deadline: float | None, first):
    """completed_attempts with worker processes; `first` runs in this process."""
    ctx = multiprocessing.get_context("spawn")
    # [pool, (ticket, async result) or None, lane]: worker k takes from lane k first (the
    # first attempt's core: lane 0)
    slots: list[list] = [[ctx.Pool(1), None, (k + 1) % jobs.count] for k in range(workers - 1)]

    def running() -> list[tuple[int, int]]:
        return [slot[1][0] for slot in slots if slot[1] is not None]

    try:

        def fill() -> None:
            for slot in slots:
                if slot[1] is None and not jobs.done:
                    job = jobs.take(slot[2])
                    if job is not None:
                        slot[1] = (job[0], slot[0].apply_async(run, job[1]))

        fill()
        outcome = run(*first[1])
        yield first[0], outcome, running()
        slots.append([ctx.Pool(1), None, 0])  # the core this process ran the first attempt on
        while True:
            fill()
            busy = [slot for slot in slots if slot[1] is not None]
            if not busy:
                return
            done = [slot for slot in busy if slot[1][1].ready()]
            if not done and deadline is not None and time.perf_counter() > deadline:
                jobs.done = True
                for slot in busy:
                    (ticket, _), slot[1] = slot[1], None
                    yield ticket, None, running()
                return
            if not done:
                time.sleep(0.01)
                continue
            for slot in done:
                (ticket, pending), slot[1] = slot[1], None
                outcome = pending.get()
                yield ticket, outcome, running()
    finally:
        for pool, _, _ in slots:
            pool.terminate()
            pool.join()
