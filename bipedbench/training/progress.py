"""What a training run shows while it runs: a rich progress bar (steps/s, the time left,
the last evaluation), or one line per evaluation when the output is not a terminal."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator
from typing import Any


class LearningEta:
    """Time left, from the rate since learning started (the random-action steps before it
    run several times faster than learning ones, so their rate would promise too soon)."""

    def __init__(self, total: int, done: int, start_steps: int, now: float | None = None) -> None:
        self.total, self.start_steps = total, start_steps
        self.t0: float | None = None
        self.step0 = 0
        self.update(done, now)

    def update(self, step: int, now: float | None = None) -> None:
        if self.t0 is None and step >= self.start_steps:
            self.t0, self.step0 = (time.perf_counter() if now is None else now), step

    def seconds_left(self, step: int, now: float | None = None) -> float | None:
        """``None`` until some learning steps were timed."""
        now = time.perf_counter() if now is None else now
        if self.t0 is None or step <= self.step0 or now <= self.t0:
            return None
        rate = (step - self.step0) / (now - self.t0)
        return (self.total - step) / rate


@contextlib.contextmanager
def progress_bar(enabled: bool, total: int, done: int, start_steps: int = 0) -> Iterator[Any]:
    """Yields ``update(step, last_eval)``; a rich bar with steps/s, the time left (from the
    learning rate: :class:`LearningEta`) and the last evaluation."""
    if not enabled:
        yield lambda step, last_eval: None
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        ProgressColumn,
        TextColumn,
    )
    from rich.text import Text

    eta = LearningEta(total, done, start_steps)

    class RateColumn(ProgressColumn):
        def render(self, task: Any) -> Text:
            speed = task.speed
            return Text(f"{speed:,.0f} steps/s" if speed else "… steps/s")

    class LearningTimeLeft(ProgressColumn):
        def render(self, task: Any) -> Text:
            left = eta.seconds_left(int(task.completed))
            if left is None:
                return Text("ETA once learning starts" if task.completed < start_steps else "ETA …")
            minutes, secs = divmod(int(left), 60)
            hours, minutes = divmod(minutes, 60)
            return Text(f"ETA {hours}:{minutes:02d}:{secs:02d}")

    columns = (
        TextColumn("training"),
        BarColumn(),
        MofNCompleteColumn(),
        RateColumn(),
        LearningTimeLeft(),
        TextColumn("last eval: {task.fields[last_eval]}"),
    )
    with Progress(*columns, transient=False) as bar:
        task = bar.add_task("train", total=total, completed=done, last_eval="—")

        def update(step: int, last_eval: float | None) -> None:
            eta.update(step)
            text = "—" if last_eval is None or math.isnan(last_eval) else f"{last_eval:.1f}"
            bar.update(task, completed=step, last_eval=text)

        yield update
