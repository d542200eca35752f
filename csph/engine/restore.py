"""A Simulation in the state of a checkpoint that csph.io.checkpoint has read."""

from __future__ import annotations

import json

import numpy as np

from csph.engine.inflow import InletState
from csph.engine.simulation import Simulation
from csph.io.checkpoint import checkpoint_decomposition, read_share

__all__ = ["restore_simulation"]


def restore_simulation(data: dict, case, comm=None):
    """A Simulation of `case` in the state of a checkpoint read by read_checkpoint. With an MPI
    communicator, each rank keeps the particles in its box of a decomposition of the checkpoint's
    particles, whatever the number of ranks that wrote it."""
    sim = Simulation(case, comm=comm)
    s = sim.state
    total = int(data["n_owned"])
    if comm is not None and comm.parallel:
        sc = sim.scene
        # the boxes are cut on rank 0 from the checkpoint's particles; each rank reads its own rows only
        checkpoint_decomposition(data["path"], comm, sc.lower, sc.upper, sc.periodic)
        share = read_share(data["path"], lambda position, kind: comm.mine(position))
        for name in s.row_names():
            if name in share:
                setattr(s, name, np.ascontiguousarray(share[name]))
        _zero_missing_rows(s, share, len(share["id"]))
        s.n_owned = len(share["id"])
        # the halo rows and the neighbour list are built afresh from the new boxes
        sim.system.neighbours.reference_position = None
        _restore_scalars(sim, data)
        if sim.inflow is not None and sim.inflow.next_id is None:
            # the serial run had added no layer yet: the next id is the same on every rank
            largest = int(share["id"].max()) if len(share["id"]) else -1
            sim.inflow.next_id = int(comm.comm.allreduce(largest, op=comm.MPI.MAX)) + 1
        if _fresh_rates_needed(sim, data):
            sim.system.evaluate()
            sim.integrator._measure()
        return sim
    for name, array in data["state"].items():
        setattr(s, name, np.array(array))
    _zero_missing_rows(s, data["state"], len(data["state"]["id"]))
    s.n_owned = total
    _restore_scalars(sim, data)
    nl = sim.system.neighbours
    reference = data.get("reference_position")
    if reference is not None:
        if reference.shape == s.position.shape:
            # the list as it was built: from those positions, in this particle order
            nl.build(reference, s.kind, s.n_owned)
        nl.reference_position = np.array(reference)
    else:
        nl.reference_position = None  # a checkpoint written under MPI: build the list afresh
    if _fresh_rates_needed(sim, data):
        sim.system.evaluate()
        sim.integrator._measure()
    return sim


def _zero_missing_rows(state, present, rows: int) -> None:
    """Arrays this run carries that the checkpoint's writer did not (the rate history, restarting the
    extrapolated midpoint from a predictor-corrector's checkpoint): `rows` rows of zeros, as at a run's
    start, in place of the scene-sized ones the restored state was built with."""
    for name in state.row_names():
        if name not in present:
            array = getattr(state, name)
            setattr(state, name, np.zeros((rows,) + array.shape[1:], dtype=array.dtype))


def _fresh_rates_needed(sim, data: dict) -> bool:
    """A predictor-corrector restarting from the extrapolated midpoint's checkpoint: the rates there are a
    midpoint's, not the present state's, so they are evaluated afresh."""
    return not hasattr(sim.integrator, "rate_age") and "rate_age" in json.loads(data["integrator"])


def _restore_scalars(sim, data: dict) -> None:
    sim.time = float(data["time"])
    sim.step_count = int(data["step"])
    sim.dt = float(data["dt"])
    it = json.loads(data["integrator"])
    sim.integrator.umax, sim.integrator.amax = it["umax"], it["amax"]
    sim.integrator.density_error, sim.integrator.finite = it["density_error"], it["finite"]
    if hasattr(sim.integrator, "rate_age"):
        if "rate_age" in it:
            sim.integrator.rate_age, sim.integrator.history_age = it["rate_age"], it["history_age"]
            sim.integrator.previous_amax = it["previous_amax"]
        else:
            # written by the predictor-corrector: its rates are the present state's, exact for a first step
            sim.integrator.rate_age, sim.integrator.history_age = 0.0, None
            sim.integrator.previous_amax = sim.integrator.amax
    if sim.inflow is not None and "inflow" in data:
        inflow = json.loads(data["inflow"])
        sim.inflow.states = [InletState(**st) for st in inflow["states"]]
        sim.inflow.next_id = inflow["next_id"]
