"""Convergence of the Oldroyd-B cylinder-channel profiles under refinement (paper Fig. 7; docs/validation.md,
"Oldroyd-B cylinders, profiles").

Runs cases/cylinder_channel_oldroyd_b.yaml at Lr = 6 (L_c = 0.12 m) at several resolutions and We,
samples u, tau_xy and N1 = tau_xx - tau_yy (Shepard interpolation) along the paper's paths: the vertical
line over the cylinder centre (x = x_c, from the cylinder to the wall), the vertical line midway between
cylinders, and the 45-degree line from the cylinder centre, and prints the largest difference of each
profile between successive resolutions, relative to the profile's range on the finest.

    python studies/cylinder_channel_profiles.py [--across 24,32,48] [--end 50] [--force 5e-5]
    python studies/cylinder_channel_profiles.py --we 0.06,0.6,1 --across 24,32,48,64
    python studies/cylinder_channel_profiles.py --we 0.6 --across 64,96 --cache runs/profiles   # resumable (below)
    python studies/cylinder_channel_profiles.py --we 1 --across 96 --series 2 --end 80   # the start-up's settling
    python studies/cylinder_channel_profiles.py --we 1 --across 48,64,96 --end 150 --average 26 --window 100 \
        --align --set scheme.density_diffusion.form=delta_sph --cache runs/profiles   # the long averages at We 1
    # docs/validation.md's We 1 table: the same with --across 48,64,96,128 and --set
    # scheme.particle_shifting.free_surface=none (what free_surface: auto does in this confined case), resumable

With --cache, a run writes a checkpoint of its simulation and its samples so far every --checkpoint-every
seconds of simulated time (runs/profiles/partial_<across>_<key>.h5 and .npz); the same command run again goes
on from the last one, bit for bit, so a fine level may take several invocations.

Each report gives the gap flow ratio: the mean over the samples of the larger of the flow rates through the
gaps above and below the cylinder over the smaller (1 for the symmetric flow; at We 1 csph's flow swings from
one gap to the other, the less the finer the particles). --align adds each path's profile taken on the
branch whose upper gap carries more (mirrored otherwise), as "<path>.aligned".

--we sets the force for lambda U / r_c at Lr = 6 (MEAN_VELOCITY_PER_FORCE) and raises the sound speed as
sqrt(F); without it the case's force gives We 0.125 here (its U is twice that of Lr = 2.5).

--force overrides the case's body force. docs/validation.md's figures are at the case's force and without
density diffusion, as the case is (the paper's F = 5e-5 m/s^2 is a tenth of it).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

from csph.analysis.sampling import shepard_sample
from csph.case.loader import load_case
from csph.engine.options import shifting_detects_surfaces
from csph.engine.simulation import Simulation
from csph.engine.restore import restore_simulation
from csph.io.checkpoint import read_checkpoint, write_checkpoint

LC, H, RC = 0.12, 0.08, 0.02
XC, YC = LC / 2, H / 2


def paths(points=40):
    s = np.linspace(0.0, 1.0, points)
    gap = RC + 0.03 * (H / 2 - RC)
    over = np.stack([np.full(points, XC), YC + gap + s * (H / 2 - gap - 0.02 * H)], axis=1)
    between = np.stack([np.full(points, 0.0), 0.02 * H + s * 0.96 * H], axis=1)
    diag_len = (H / 2) * np.sqrt(2) * 0.95
    d = gap + s * (diag_len - gap)
    diagonal = np.stack([XC + d / np.sqrt(2), YC + d / np.sqrt(2)], axis=1)
    keep = diagonal[:, 1] < H - 0.02 * H
    return {"over_cylinder": over, "between_cylinders": between, "diagonal_45": diagonal[keep]}


LAMBDA = 10.0  # the case's relaxation time [s]
# mean velocity per unit body force of this geometry (Lr = 6), measured by csph at 96 across
# [m/s per m/s^2]; the case's force and sound speed [m/s^2], [m/s]
MEAN_VELOCITY_PER_FORCE = 0.507
CASE_FORCE, CASE_SOUND_SPEED = 4.92e-4, 0.1


def force_of(we: float) -> tuple[float, float]:
    """The body force that gives `we` = lambda U / r_c at Lr = 6, and a sound speed growing as sqrt(F) so
    that the density error stays that of the case."""
    force = we * RC / LAMBDA / MEAN_VELOCITY_PER_FORCE
    return force, float(CASE_SOUND_SPEED * np.sqrt(force / CASE_FORCE))


def case_of(across: int, force: float | None = None, sound_speed: float | None = None, extra: tuple[str, ...] = ()):
    d0 = H / across
    overrides = [f"particles.spacing={d0!r}", f"domain.max=[{LC}, {H}]", f"fluid_blocks.0.max=[{LC}, {H}]",
                 f"walls.2.centre=[{XC}, {YC}]"]
    if force is not None:
        overrides.append(f"body_force=[{force!r}, 0.0]")
    if sound_speed is not None:
        overrides.append(f"equation_of_state.sound_speed={sound_speed!r}")
    overrides += list(extra)
    return load_case("cases/cylinder_channel_oldroyd_b.yaml", overrides).case


def series(across: int, end: float, every: float, force=None, sound_speed=None, extra=()):
    """The mean velocity (and the We it gives) every `every` seconds up to `end`: whether the start-up has
    settled where the profiles are sampled."""
    case = case_of(across, force, sound_speed, extra)
    sim = Simulation(case)
    h = case.particles.spacing * case.particles.smoothing_ratio
    for t in np.arange(every, end + 1e-9, every):
        sim.advance_to(float(t))
        s = sim.state
        fluid = s.kind == 0
        volume = s.mass[fluid] / s.density[fluid]
        mean = float((volume * s.velocity[fluid, 0]).sum() / (LC * H))
        above, below = gap_flows(s.position[fluid], s.velocity[fluid], volume, h)
        print(json.dumps({"t": float(t), "mean_velocity": mean, "we": LAMBDA * mean / RC,
                          "gap_above": above, "gap_below": below}), flush=True)


def gap_flows(position, velocity, volume, h):
    """Flow rates [m^2/s] through the gaps above and below the cylinder (over the vertical line x = x_c)."""
    rates = []
    for lo, hi in ((YC + RC, H), (0.0, YC - RC)):
        ys = np.linspace(lo, hi, 81)
        pts = np.stack([np.full_like(ys, XC), ys], axis=1)
        u = shepard_sample(position, velocity[:, :1], volume, pts, h, period=np.array([LC, 0.0]))[:, 0]
        rates.append(float(np.trapezoid(np.nan_to_num(u), ys)))
    return rates


def run(across: int, end: float, force: float | None = None, sound_speed: float | None = None,
        extra: tuple[str, ...] = (), average: int = 1, window: float = 5.0, align: bool = False,
        resume: Path | None = None, every: float = 10.0):
    """The profiles, mean velocity and fluid count; with `align`, also each path's profile taken on the branch
    where the gap above the cylinder carries the larger flow ("<path>.aligned": each sample mirrored in y = y_c
    where the gap below carries more, tau_xy changing sign), since at We 1 the flow breaks its up-down symmetry,
    to either side in turn (docs/validation.md). Also returned: the mean ratio of the larger gap flow to the
    smaller.

    With `resume` (a path without suffix), the run writes a checkpoint (resume.h5) and its samples so far
    (resume.npz) every `every` seconds of simulated time and after each sample, and a later call with the same
    `resume` goes on from there: a fine level can take several invocations."""
    case = case_of(across, force, sound_speed, extra)
    h = case.particles.spacing * case.particles.smoothing_ratio
    # the profiles and the mean velocity averaged over `average` samples equally spaced over the last
    # `window` seconds (one sample at `end` by default): a single snapshot carries the particles' noise
    times = [end] if average <= 1 else list(np.linspace(end - window, end, average))
    out, means, ratios, done, earlier_seconds = {}, [], [], 0, 0.0
    start = time.perf_counter()
    if resume is not None and resume.with_suffix(".h5").exists() and resume.with_suffix(".npz").exists():
        sim = restore_simulation(read_checkpoint(resume.with_suffix(".h5")), case)
        partial = np.load(resume.with_suffix(".npz"), allow_pickle=False)
        meta = json.loads(str(partial["meta"]))
        means, ratios, done, earlier_seconds = meta["means"], meta["ratios"], meta["done"], meta["seconds"]
        out = {name: partial[name] for name in meta["paths"]}
        print(f"# {across} across: resumed at t = {sim.time:.6g} s with {done} of {len(times)} samples", flush=True)
        if abs(meta["time"] - sim.time) > 1e-9:
            print(f"# note: the samples were saved at t = {meta['time']:.6g} s, after the checkpoint", flush=True)
    else:
        sim = Simulation(case)

    def save():
        if resume is None:
            return
        resume.parent.mkdir(parents=True, exist_ok=True)
        meta = dict(means=means, ratios=ratios, done=done, paths=list(out), time=sim.time,
                    seconds=earlier_seconds + time.perf_counter() - start)
        # both files are written in full under other names first, then renamed one after the other, so a run
        # cut short at any point leaves a checkpoint and samples that belong together (or, between the two
        # renames, samples one sample ahead of the checkpoint, which the resumed run reports and keeps: each
        # sample was taken on a whole run)
        write_checkpoint(resume.with_suffix(".tmp.h5"), sim, case.model_dump_json())
        np.savez(resume.with_suffix(".tmp.npz"), meta=json.dumps(meta), **out)
        resume.with_suffix(".tmp.npz").replace(resume.with_suffix(".npz"))
        resume.with_suffix(".tmp.h5").replace(resume.with_suffix(".h5"))

    def advance(t):
        while resume is not None and sim.time < t - 1e-12:
            # checkpoints at multiples of `every`: the same times whether the run was resumed or not
            stop = min(t, (np.floor(sim.time / every + 1e-9) + 1.0) * every)
            sim.advance_to(float(stop))
            if stop < t:
                save()
        sim.advance_to(t)

    for t in times[done:]:
        advance(t)
        s = sim.state
        fluid = s.kind == 0
        tau = s.polymer_stress[fluid, 0]
        fields = np.stack([s.velocity[fluid, 0], tau[:, 2], tau[:, 0] - tau[:, 1]], axis=1)
        volume = s.mass[fluid] / s.density[fluid]
        above, below = gap_flows(s.position[fluid], s.velocity[fluid], volume, h)
        ratios.append(max(above, below) / min(above, below))
        for name, pts in paths().items():
            sample = shepard_sample(s.position[fluid], fields, volume, pts, h, period=np.array([LC, 0.0]))
            out[name] = out.get(name, 0.0) + sample / len(times)
            if align:
                if below > above:
                    pts = np.stack([pts[:, 0], H - pts[:, 1]], axis=1)
                    sample = shepard_sample(s.position[fluid], fields, volume, pts, h, period=np.array([LC, 0.0]))
                    sample[:, 1] *= -1.0
                out[name + ".aligned"] = out.get(name + ".aligned", 0.0) + sample / len(times)
        means.append(float((volume * s.velocity[fluid, 0]).sum() / (LC * H)))
        done += 1
        save()
    fluid = sim.state.kind == 0
    mean = float(np.mean(means))
    seconds = earlier_seconds + time.perf_counter() - start  # over every invocation the run took
    return out, mean, int(fluid.sum()), float(np.mean(ratios)), seconds


def cached_run(cache: Path | None, across: int, end: float, force, sound_speed, extra, average, window, align,
               every: float = 10.0):
    """`run`, kept in `cache` (one .npz per run, named by a hash of its settings) so that a finer level can
    be added later without running the coarser ones again."""
    settings = dict(across=across, end=end, force=force, sound_speed=sound_speed, extra=list(extra),
                    average=average, window=window)
    if align:
        settings["align"] = True  # only when set, so that the keys of runs without it do not change
    if not shifting_detects_surfaces(case_of(across, force, sound_speed, extra)):
        # a confined case shifts every particle (free_surface: auto); the key tells its runs apart from cached
        # ones that left particles in voids unshifted
        settings["shifts_voids"] = True
    key = hashlib.sha1(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]
    path = cache / f"profiles_{across}_{key}.npz" if cache is not None else None
    if path is not None and path.exists():
        data = np.load(path, allow_pickle=False)
        meta = json.loads(str(data["meta"]))
        return ({name: data[name] for name in meta["paths"]}, meta["mean"], meta["fluid"],
                meta.get("gap_ratio", float("nan")))
    resume = cache / f"partial_{across}_{key}" if cache is not None else None
    profiles, mean, fluid, gap_ratio, seconds = run(across, end, force, sound_speed, extra, average, window, align, resume,
                                           every)
    print(f"# {across} across: {fluid} fluid particles, {seconds:.0f} s", flush=True)
    if path is not None:
        cache.mkdir(parents=True, exist_ok=True)
        meta = dict(settings, paths=list(profiles), mean=mean, fluid=fluid, seconds=seconds, gap_ratio=gap_ratio)
        np.savez(path, meta=json.dumps(meta), **profiles)
        for suffix in (".h5", ".npz"):
            resume.with_suffix(suffix).unlink(missing_ok=True)
    return profiles, mean, fluid, gap_ratio


def convergence(levels, results) -> dict:
    finest = results[levels[-1]][0]
    report = {"mean_velocity": {n: results[n][1] for n in levels}, "fluid": {n: results[n][2] for n in levels},
              "gap_ratio": {n: results[n][3] for n in levels}, "differences": {}}
    for name in finest:
        for k, field in enumerate(("u", "tau_xy", "N1")):
            scale = float(np.nanmax(finest[name][:, k]) - np.nanmin(finest[name][:, k])) or 1.0
            diffs = []
            for a, b in zip(levels[:-1], levels[1:]):
                diffs.append(float(np.nanmax(np.abs(results[a][0][name][:, k] - results[b][0][name][:, k]))) / scale)
            report["differences"][f"{name}.{field}"] = {f"{a}->{b}": d for (a, b), d in
                                                        zip(zip(levels[:-1], levels[1:]), diffs)}
    return report


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--across", default="24,32,48")
    ap.add_argument("--end", type=float, default=50.0)
    ap.add_argument("--we", help="Weissenberg numbers (lambda U / r_c), comma-separated: each sets the force "
                                 "and the sound speed (force_of); the measured We is reported")
    ap.add_argument("--force", type=float, help="body force [m/s^2] instead of the case's (without --we)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a further case override")
    ap.add_argument("--average", type=int, default=1, help="samples averaged over the last --window seconds")
    ap.add_argument("--window", type=float, default=5.0)
    ap.add_argument("--align", action="store_true",
                    help="take each sample on the branch where the gap above the cylinder carries more flow")
    ap.add_argument("--cache", type=Path, help="folder keeping each run's profiles, so a rerun with a further "
                                                "--across level runs only the new one")
    ap.add_argument("--checkpoint-every", type=float, default=10.0, metavar="SECONDS",
                    help="with --cache, a run writes a checkpoint every SECONDS of simulated time and a rerun "
                         "goes on from the last one")
    ap.add_argument("--series", type=float, metavar="SECONDS",
                    help="instead of the profiles, print the mean velocity every SECONDS up to --end, at each level")
    args = ap.parse_args()
    levels = [int(x) for x in args.across.split(",")]
    settings = ([(float(w), *force_of(float(w))) for w in args.we.split(",")] if args.we
                else [(None, args.force, None)])
    if args.series:
        for we, force, sound_speed in settings:
            for n in levels:
                print(f"# We {we}, {n} across", flush=True)
                series(n, args.end, args.series, force, sound_speed, tuple(args.set))
        return
    for we, force, sound_speed in settings:
        results = {n: cached_run(args.cache, n, args.end, force, sound_speed, tuple(args.set), args.average,
                                 args.window, args.align, args.checkpoint_every) for n in levels}
        report = convergence(levels, results)
        finest_mean = results[levels[-1]][1]
        report.update(we_asked=we, we_measured=LAMBDA * finest_mean / RC, body_force=force, sound_speed=sound_speed,
                      overrides=args.set, average=args.average, window=args.window)
        print(json.dumps(report, indent=1), flush=True)


if __name__ == "__main__":
    main()
