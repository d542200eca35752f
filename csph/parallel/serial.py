"""The serial communicator: every call the MPI one answers, for one process that owns every particle. It
has no halos, nothing to reduce and no one to wait for, so each call is a local operation or none."""

from __future__ import annotations

import numpy as np

from csph.parallel.step_plan import LocalStepPlan


class SerialCommunicator:
    rank = 0
    size = 1
    # the time spent waiting for other ranks, by part (csph.parallel.mpi): none
    timers: dict[str, float] = {}
    reductions = 0
    # this process's state is the whole run's, in its own row order: a checkpoint holds it as it is, with
    # the positions the neighbour list was built at (csph.io.checkpoint)
    whole_state = True

    # ---------------------------------------------------------------- reductions and gathers

    def any(self, flag: bool) -> bool:
        return bool(flag)

    def max_values(self, values) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)

    def min_values(self, values) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)

    def sum(self, value):
        return value

    def min(self, value: float) -> float:
        return value

    def max(self, value):
        return value

    def gather(self, value, root: int = 0) -> list:
        return [value]

    def allgather(self, value) -> list:
        return [value]

    def barrier(self) -> None:
        pass

    def bcast(self, value):
        return value

    def on_root(self, action):
        """Run `action`: this process is rank 0."""
        return action()

    # ---------------------------------------------------------------- the scene and ownership

    def build_share(self, case):
        """The whole scene: this process's share."""
        from csph.scene.build import build_scene

        return build_scene(case)

    def distribute_scene(self, build):
        return build()

    def mine(self, position: np.ndarray) -> np.ndarray:
        """Which of these points this rank owns: all of them."""
        return np.ones(len(position), dtype=bool)

    def cut_boxes(self, positions_and_kinds, lower, upper, periodic) -> None:
        """No boxes to cut: every particle is this process's."""

    def decompose(self, position, kind, lower, upper, periodic) -> None:
        """No boxes to cut."""

    def check_particle_count(self, total: int) -> None:
        """Any number of particles suits one process."""

    # ---------------------------------------------------------------- neighbours, halo and the step's plan

    def neighbour_list(self, grid, support: float, skin: float, **options):
        """One process sees every row, so its list may also last while neighbours move together (relative)."""
        from csph.sph.neighbours import NeighbourList

        return NeighbourList(grid, support, skin, relative=True, **options)

    def step_plan(self, system) -> LocalStepPlan:
        return LocalStepPlan()

    def rebuild(self, state, radius: float, period: np.ndarray, spatial_order) -> None:
        """Nothing migrates: only keep neighbours close in memory, the particles sorted by cell."""
        state.permute(spatial_order(state))

    def exchange_halo(self, state, fields, moving_only: bool = False) -> None:
        """Refresh halo copies of `fields`; a single process owns every particle and has none."""

    # ---------------------------------------------------------------- output

    def gathered_state(self, state, names):
        """The whole run's particles for diagnostics and snapshots: the state itself."""
        return state

    def gather_rows(self, state, names) -> dict:
        """The owned rows of `names`: all of them, this process's."""
        n = state.n_owned
        return {name: getattr(state, name)[:n] for name in names if getattr(state, name, None) is not None}

    def open_collective_h5(self, path, **options):
        """`path` opened for writing by the ranks together: by this process alone."""
        import h5py

        return h5py.File(path, "w", **options)

    def rows_in_turn(self, rows: dict):
        """Each rank's owned `rows` (name -> array) in turn: this process's, which are all of them."""
        yield rows

    def count_outside(self, neighbours, count_now) -> int:
        """Particles outside the region: the neighbour list counted them over every particle at its build."""
        return neighbours.outside

    def known_total(self, local_count: int) -> int | None:
        """The whole run's particle count, known without a message: this process's."""
        return local_count

    def rank_label(self) -> str:
        """How a message names this process among the ranks: it needs no name."""
        return ""

    def setup_note(self) -> str | None:
        """A log line on how the run is spread over ranks: it is not."""
        return None

    def summary_note(self, steps: int, builds: int) -> str | None:
        """A log line on the time spent waiting for other ranks: there are none."""
        return None
