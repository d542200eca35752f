"""Progress of a run: a rich bar on a terminal, plain periodic lines otherwise."""

from __future__ import annotations

import sys
import time as _time


class Progress:
    def __init__(self, end_time: float, n_particles: int, enabled: bool = True, stream=None,
                 plain_interval: float = 10.0, start_step: int = 0, start_time: float = 0.0):
        self.end_time = end_time
        self.n_particles = n_particles
        # where this process took the run up (a restart starts part-way): rates and ETA count from here
        self.start_step = start_step
        self.start_time = start_time
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.plain_interval = plain_interval
        self.start_wall = _time.perf_counter()
        # where the rate and the ETA are measured from: the first update, once its step is done; the
        # first step of a run compiles what the set-up left, so counting it would put the ETA hours out
        self._base: tuple[int, float, float] | None = None
        self._last_plain = -1e9
        self._last_update = -1e9
        self._bar = None
        self._task = None
        self.is_terminal = bool(getattr(self.stream, "isatty", lambda: False)())
        if enabled and self.is_terminal:
            from rich.console import Console
            from rich.progress import BarColumn, Progress as RichProgress, TextColumn, TimeRemainingColumn

            self._bar = RichProgress(
                TextColumn("[bold]csph"), BarColumn(), TextColumn("{task.fields[info]}"), TimeRemainingColumn(),
                console=Console(file=self.stream), transient=False,
            )
            self._bar.start()
            self._task = self._bar.add_task("run", total=end_time, info="")

    def _line(self, step, t, dt, steps_per_s, eta):
        return (f"step {step}  t = {t:.6g} / {self.end_time:.6g} s  dt = {dt:.3g} s  "
                f"particles {self.n_particles}  {steps_per_s:.1f} steps/s  ETA {eta}")

    def update(self, step: int, t: float, dt: float, force: bool = False, particles: int | None = None):
        """Show the run at `step`, time t; `particles`, when given, is the current count (inflow adds
        particles as the run goes)."""
        if not self.enabled:
            return
        if particles is not None:
            self.n_particles = particles
        now = _time.perf_counter()
        if self._base is None:
            # the first step of a run compiles what the set-up left (seconds, against milliseconds for
            # the steps after it): rate and ETA count from its end when the first update comes right
            # after it, and the first plain line waits for steps that measure them
            if step == self.start_step + 1:
                self._base = (step, t, now)
                self._last_plain = now
                if self._bar is not None:
                    self._bar.reset(self._task, completed=min(t, self.end_time))
            else:
                self._base = (self.start_step, self.start_time, self.start_wall)
        if not force and now - self._last_update < 0.25:
            return
        self._last_update = now
        base_step, base_time, base_wall = self._base
        if step == base_step:  # nothing measured after the first step yet
            base_step, base_time, base_wall = self.start_step, self.start_time, self.start_wall
        elapsed = now - base_wall
        steps_per_s = (step - base_step) / elapsed if elapsed > 0 else 0.0
        done = t - base_time
        remaining = (self.end_time - t) / done * elapsed if done > 0 else float("nan")
        eta = _format_seconds(remaining)
        if self._bar is not None:
            self._bar.update(self._task, completed=min(t, self.end_time),
                             info=f"step {step}  t {t:.4g}/{self.end_time:.4g} s  dt {dt:.2e}  "
                                  f"N {self.n_particles}  {steps_per_s:.1f} steps/s")
        elif force or now - self._last_plain >= self.plain_interval:
            self._last_plain = now
            print(self._line(step, t, dt, steps_per_s, eta), file=self.stream, flush=True)

    def close(self):
        if self._bar is not None:
            self._bar.stop()


def _format_seconds(s: float) -> str:
    if s != s or s == float("inf"):
        return "--"
    s = int(round(s))
    h, rem = divmod(s, 3600)
    m, sec = divmod(rem, 60)
    return f"{h}:{m:02d}:{sec:02d}" if h else f"{m}:{sec:02d}"
