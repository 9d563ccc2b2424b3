"""Hooks around the pipeline's stages: timing, peak memory and progress bars.

:func:`sarmission.pipeline.plan_site` runs each stage (grid, planner, path,
mission, tracking, coverage, writers) inside ``hooks.stage(name, method)``; a stage with
a loop of known length (the path's joins) calls the ``tick`` the context gives
it. The default :class:`StageHooks` does nothing, so the library is silent
unless asked. :class:`StageLog` records each stage's wall time and the
process's peak resident set when it ends (the bench); a stage may run inside
another (the tracking choice rebuilds the path and missions for each
candidate), and then the outer one is charged only its own time, so the
records add up to the whole; :class:`ProgressBars`
draws a tqdm bar on stderr for every stage that runs longer than
``delay_s`` (the CLI, when stderr is a terminal and ``--json`` is not given).
"""

from __future__ import annotations

import resource
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

Tick = Callable[[int], None]


def _no_tick(n: int = 1) -> None:
    return None


class StageHooks:
    """No timing, no progress: what the library does by default."""

    # the hooks measure this process's stages (StageLog): a plan's methods then
    # run one after another in it, not in processes of their own
    # (sarmission.pipeline.method_jobs)
    one_process = False

    @contextmanager
    def stage(self, name: str, method: str = "", total: int | None = None) -> Iterator[Tick]:
        yield _no_tick

    def loop(self, name: str, total: int) -> Tick:
        """A tick for a loop of ``total`` steps inside the current stage (``name``
        describes it); the stages that know their loop call this."""
        return _no_tick


NO_HOOKS = StageHooks()


@dataclass(frozen=True)
class StageRecord:
    stage: str
    method: str
    time_s: float  # wall clock
    cpu_s: float  # this process's CPU time (user + system): steadier on a busy machine
    peak_rss_mb: float  # the process's peak resident set when the stage ended


def peak_rss_mb() -> float:
    """The process's peak resident set so far, MiB (getrusage: KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class StageLog(StageHooks):
    """Records every stage's wall time and the peak resident set when it ends;
    ``on_record`` (if given) gets each record as its stage ends. A stage
    opened inside another is recorded on its own and its time left out of
    the outer stage's (each record is that stage's exclusive time)."""

    one_process = True

    def __init__(self, on_record: Callable[[StageRecord], None] | None = None) -> None:
        self.records: list[StageRecord] = []
        self.on_record = on_record
        self._inner: list[list[float]] = []  # per open stage: [wall, cpu] of the stages inside

    @contextmanager
    def stage(self, name: str, method: str = "", total: int | None = None) -> Iterator[Tick]:
        t0, c0 = time.perf_counter(), time.process_time()
        inner = [0.0, 0.0]
        self._inner.append(inner)
        try:
            yield _no_tick
        finally:
            self._inner.pop()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if self._inner:  # the enclosing stage is not charged this one
            self._inner[-1][0] += wall
            self._inner[-1][1] += cpu
        record = StageRecord(name, method, wall - inner[0], cpu - inner[1], peak_rss_mb())
        self.records.append(record)
        if self.on_record is not None:
            self.on_record(record)


class ProgressBars(StageHooks):
    """A tqdm bar on stderr per stage, shown once the stage has run ``delay_s``.

    A stage without a loop count shows its elapsed time (a background thread
    ticks the bar twice a second); the path stage shows its joins done of all.
    """

    def __init__(self, delay_s: float = 2.0, file=None) -> None:
        self.delay_s = delay_s
        self.file = file if file is not None else sys.stderr
        self._current: tuple[str, object, Tick, threading.Lock] | None = None

    @contextmanager
    def stage(self, name: str, method: str = "", total: int | None = None) -> Iterator[Tick]:
        from tqdm import tqdm

        desc = f"{method} {name}" if method else name
        bar = tqdm(
            total=total,
            desc=desc,
            delay=self.delay_s,
            file=self.file,
            leave=False,
            mininterval=0.5,
            unit="step" if total else "",
            bar_format=None if total else "{desc}: {elapsed}",
        )
        lock = threading.Lock()
        stop = threading.Event()

        def tick(n: int = 1) -> None:
            with lock:
                bar.update(n)

        def keep_alive() -> None:
            while not stop.wait(0.5):
                tick(0)  # update(0) redraws once the delay has passed

        thread = threading.Thread(target=keep_alive, daemon=True)
        thread.start()
        outer = self._current  # a stage inside another gives the loop back when it ends
        self._current = (desc, bar, tick, lock)
        try:
            yield tick
        finally:
            stop.set()
            thread.join()
            self._current = outer
            bar.close()

    def loop(self, name: str, total: int) -> Tick:
        if self._current is None:
            return _no_tick
        desc, bar, tick, lock = self._current
        with lock:
            bar.reset(total=total)
            bar.set_description(f"{desc}: {name}", refresh=False)
            bar.bar_format = None
            bar.unit = name
        return tick
