"""`csph run`: a Simulation with snapshots, diagnostics, a log and progress."""

from __future__ import annotations

import logging
import time as _time
from pathlib import Path

from csph import __version__
from csph.engine.simulation import Simulation
from csph.io.diagnostics import DiagnosticsWriter, measure
from csph.io.output import prepare_output_dir
from csph.io.progress import Progress
from csph.io.snapshots import snapshot_name, write_snapshot


def _output_times(end: float, every: float):
    n = int(round(end / every))
    times = [k * every for k in range(1, n + 1) if k * every < end * (1 - 1e-12)]
    times.append(end)
    return times


def run_case(loaded, output_dir: Path | None = None, overwrite: bool = False, progress: bool = True) -> Path:
    case = loaded.case
    out = Path(output_dir) if output_dir is not None else Path("runs") / case.name
    out = prepare_output_dir(out, overwrite)
    (out / "case.yaml").write_text(loaded.resolved_yaml())
    log = logging.getLogger(f"csph.run.{id(out)}")
    log.setLevel(logging.INFO)
    handler = logging.FileHandler(out / "run.log")
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    log.addHandler(handler)
    log.info("csph %s, case %s from %s", __version__, case.name, loaded.source)
    wall0 = _time.perf_counter()
    try:
        sim = Simulation(case)
        setup_s = _time.perf_counter() - wall0
        log.info("particles: %s; set-up and compilation %.2f s", sim.scene.counts, setup_s)
        for note in sim.scene.notes:
            log.warning(note)
        diag = DiagnosticsWriter(out / "diagnostics.csv")
        snap_index = 0

        def write_outputs(snapshot: bool):
            nonlocal snap_index
            row = {"step": sim.step_count, "time": sim.time, "dt": sim.dt,
                   "wall_seconds": _time.perf_counter() - wall0}
            row.update(measure(sim.state, sim.options.rest_density))
            diag.write(row)
            if snapshot:
                write_snapshot(out / "snapshots" / snapshot_name(snap_index), sim.state, sim.time,
                               sim.step_count, sim.dt, case.name)
                snap_index += 1

        write_outputs(True)
        snap_times = _output_times(case.time.end, case.output.every)
        diag_every = case.output.diagnostics_every or case.output.every
        diag_times = _output_times(case.time.end, diag_every)
        targets = sorted(set(snap_times) | set(diag_times))
        snap_set = set(snap_times)
        bar = Progress(case.time.end, sim.particle_count, enabled=progress)
        loop0 = _time.perf_counter()
        step0 = sim.step_count
        try:
            for t in targets:
                sim.advance_to(t, on_step=lambda s: bar.update(s.step_count, s.time, s.dt))
                write_outputs(t in snap_set)
                if sim.options.max_steps is not None and sim.step_count >= sim.options.max_steps:
                    break
            bar.update(sim.step_count, sim.time, sim.dt, force=True)
        finally:
            bar.close()
            diag.close()
        loop_s = _time.perf_counter() - loop0
        steps = sim.step_count - step0
        rate = steps * sim.particle_count / loop_s if loop_s > 0 else float("nan")
        summary = (f"finished: {steps} steps to t = {sim.time:.6g} s in {loop_s:.1f} s "
                   f"({rate:.3g} particle-steps/s; set-up {setup_s:.1f} s); output in {out}")
        log.info(summary)
        print(summary)
    except Exception as e:  # noqa: BLE001 - logged, then passed on to the CLI's handler
        log.error("run stopped: %s", e)
        raise
    finally:
        log.removeHandler(handler)
        handler.close()
    return out
