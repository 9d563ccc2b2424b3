"""Stage hooks: the timing log the bench reads and the progress bars the CLI draws."""

from __future__ import annotations

import fcntl
import io
import os
import pty
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

from sarmission.stages import NO_HOOKS, ProgressBars, StageLog

ROOT = Path(__file__).resolve().parents[1]


def test_stage_log_times_each_stage_and_reports_it_as_it_ends():
    seen = []
    log = StageLog(on_record=seen.append)
    with log.stage("planner", "lanes"):
        time.sleep(0.05)
    with log.stage("path", "lanes"):
        pass
    assert [(r.stage, r.method) for r in log.records] == [("planner", "lanes"), ("path", "lanes")]
    assert seen == log.records
    assert log.records[0].time_s >= 0.05 > log.records[1].time_s
    assert log.records[0].peak_rss_mb > 0


def test_a_stage_inside_another_is_not_counted_twice():
    log = StageLog()
    with log.stage("tracking", "lanes"):
        time.sleep(0.05)
        with log.stage("path", "lanes"):
            time.sleep(0.2)
    path, tracking = log.records
    assert (path.stage, tracking.stage) == ("path", "tracking")
    assert path.time_s >= 0.2
    assert 0.05 <= tracking.time_s < 0.2  # its own time, the path's left out
    assert tracking.cpu_s < path.time_s


def test_a_bar_shows_only_for_a_stage_longer_than_the_delay():
    out = io.StringIO()
    bars = ProgressBars(delay_s=0.3, file=out)
    with bars.stage("quick", "lanes"):
        time.sleep(0.05)
    assert out.getvalue() == ""
    with bars.stage("slow", "lanes"):
        time.sleep(1.2)
    assert "lanes slow" in out.getvalue()


def test_a_loop_counts_its_steps_in_the_bar():
    out = io.StringIO()
    bars = ProgressBars(delay_s=0.0, file=out)
    with bars.stage("path", "square"):
        tick = bars.loop("joins", 4)
        for _ in range(4):
            tick(1)
            time.sleep(0.6)  # past tqdm's refresh interval
    assert "4/4" in out.getvalue()
    assert NO_HOOKS.loop("joins", 4)(1) is None


def _stderr_on_a_terminal(args: list[str]) -> tuple[int, str]:
    """Run the CLI with stderr on a pseudo-terminal; (exit code, what it showed)."""
    leader, follower = pty.openpty()
    # a terminal 100 columns wide (a new pty has 0: tqdm would draw nothing)
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 100, 0, 0))
    proc = subprocess.Popen(
        [sys.executable, "-m", "cli.main", *args],
        cwd=ROOT,
        stdout=subprocess.DEVNULL,
        stderr=follower,
    )
    os.close(follower)
    shown = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        shown += chunk
    os.close(leader)
    return proc.wait(), shown.decode(errors="replace")


def test_progress_on_a_terminal_for_a_long_stage_and_none_with_json():
    # the optimiser plans for its 5 s budget: longer than the bars' 2 s delay
    example = str(ROOT / "examples" / "geojson_area.toml")
    code, shown = _stderr_on_a_terminal(["plan", example, "--method", "optimised"])
    assert code == 0
    assert "optimised planner" in shown
    code, shown = _stderr_on_a_terminal(["plan", example, "--method", "optimised", "--json"])
    assert code == 0
    assert shown == ""
