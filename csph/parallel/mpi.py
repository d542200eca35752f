"""Domain decomposition over MPI (mpi4py): owned particles first, halo copies after.

Each rank owns the particles in its box of a recursive coordinate bisection (csph.parallel.decomposition).
The neighbour list is a Verlet list with a skin, so the set of particles a rank needs from the others
changes only when the list is rebuilt. At each rebuild (the decision is global: one rank's drift
rebuilds them all):

1. the halo rows are dropped and the particles that left a rank's box migrate to their new owner with
   every per-particle array (ids, start-of-step copies and polymer stress included);
2. the boxes are recomputed when the largest rank holds more than `imbalance` times the mean;
3. each rank sends the particles within the list radius (support plus skin) of each other rank's box,
   periodic images included, and receives theirs as halo rows after its owned ones.

Between rebuilds, `exchange_halo(state, fields)` refreshes exactly the fields a pass reads, with
non-blocking point-to-point messages to the ranks that share a halo. Time spent in each part is kept in
`timers` for `benchmarks/mpi_scaling.py`.
"""

from __future__ import annotations

import time

import numpy as np

from csph.parallel.decomposition import Decomposition, bisect
from csph.parallel.step_plan import MpiStepPlan
from csph.sph.kinds import WALL

# fewer particles than this per rank leaves the ranks waiting on each other more than computing
MIN_PARTICLES_PER_RANK = 100

# a rebalance sample of at most this many positions in all, gathered to every rank
SAMPLE = 200_000

# cost of a particle by kind, relative to a fluid particle (measured on a 3D dam break: a wall particle
# costs 1.6 % of a fluid one): a wall particle takes part in one light
# pair loop (its pressure and ghost velocity) and is never advanced, an inlet reserve in none. Cutting
# by particle count instead put nearly all the fluid of a dam break on one of two ranks.
KIND_WEIGHT = np.array([1.0, 0.05, 0.02])


def particle_weights(kind: np.ndarray) -> np.ndarray:
    return KIND_WEIGHT[np.asarray(kind, dtype=np.int64)]


class MpiCommunicator:
    # each rank owns a share of the particles, followed by halo copies of other ranks' (csph.io.checkpoint
    # writes the shares in turn, without the neighbour lists)
    whole_state = False

    def __init__(self, comm=None, imbalance: float = 1.25):
        from mpi4py import MPI

        self.MPI = MPI
        self.comm = comm or MPI.COMM_WORLD
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        self.imbalance = imbalance
        self.decomposition: Decomposition | None = None
        self.region = None  # (lower, upper, periodic) of the simulation region
        self.send: dict[int, np.ndarray] = {}
        self.recv: dict[int, tuple[int, int]] = {}
        self.recv_rows: dict[int, np.ndarray] = {}
        self.timers = {"halo": 0.0, "migration": 0.0, "reduction": 0.0}
        self.reductions = 0  # collective reductions made (any, max_values, sum, min), for the tests and the bench
        self.rebalances = 0
        # the window over which each rank's compute time is measured for rebalancing
        self._window_start = time.perf_counter()
        self._window_waited = 0.0
        self._window_builds = 0

    # ---------------------------------------------------------------- reductions

    def any(self, flag: bool) -> bool:
        self.reductions += 1
        t = time.perf_counter()
        out = bool(self.comm.allreduce(1 if flag else 0, op=self.MPI.MAX))
        self.timers["reduction"] += time.perf_counter() - t
        return out

    def max_values(self, values) -> np.ndarray:
        self.reductions += 1
        t = time.perf_counter()
        local = np.asarray(values, dtype=np.float64)
        out = np.empty_like(local)
        self.comm.Allreduce(local, out, op=self.MPI.MAX)
        self.timers["reduction"] += time.perf_counter() - t
        return out

    def sum(self, value):
        self.reductions += 1
        return self.comm.allreduce(value, op=self.MPI.SUM)

    def min_values(self, values) -> np.ndarray:
        """Element-wise minimum over the ranks."""
        self.reductions += 1
        local = np.asarray(values, dtype=np.float64)
        out = np.empty_like(local)
        self.comm.Allreduce(local, out, op=self.MPI.MIN)
        return out

    def min(self, value: float) -> float:
        self.reductions += 1
        return self.comm.allreduce(value, op=self.MPI.MIN)

    def max(self, value):
        """The largest value over the ranks (set-up only: not counted among the step's reductions)."""
        return self.comm.allreduce(value, op=self.MPI.MAX)

    def gather(self, value, root: int = 0) -> list | None:
        return self.comm.gather(value, root=root)

    def allgather(self, value) -> list:
        return self.comm.allgather(value)

    def barrier(self) -> None:
        self.comm.Barrier()

    def bcast(self, value):
        return self.comm.bcast(value, root=0)

    def on_root(self, action):
        """Run `action` on rank 0 only and give every rank its result; what it raises (a CsphError, an
        OSError) is raised on every rank alike, so that no rank goes on waiting for one that has stopped."""
        from csph.errors import CsphError, OutputError

        failure = None
        result = None
        if self.rank == 0:
            try:
                result = action()
            except CsphError as e:
                failure = ("csph", e.message, e.exit_code)
            except OSError as e:
                failure = ("os", e.errno, e.strerror, e.filename)
        failure = self.bcast(failure)
        if failure is not None:
            if failure[0] == "os":
                raise OSError(failure[1], failure[2], failure[3])
            error = OutputError(failure[1])
            error.exit_code, error.collective = failure[2], True
            raise error
        return self.bcast(result)

    def check_particle_count(self, total: int) -> None:
        """Refuse a case with too few particles for the ranks (every rank alike: `total` is global)."""
        from csph.errors import CaseError

        if total < MIN_PARTICLES_PER_RANK * self.size:
            raise CaseError([f"mpiexec -n {self.size}: the case has {total} particles, fewer than "
                             f"{MIN_PARTICLES_PER_RANK} per rank, so most of the ranks' time would go into waiting "
                             f"for each other; use at most {max(1, total // MIN_PARTICLES_PER_RANK)} ranks"])

    # ---------------------------------------------------------------- neighbours and the step's plan

    def neighbour_list(self, grid, support: float, skin: float, **options):
        """A rank sees only its rows and its halo, which is rebuilt with the list: the list holds while no
        particle has moved half the skin (not relative to its neighbours)."""
        from csph.sph.neighbours import NeighbourList

        return NeighbourList(grid, support, skin, relative=False, **options)

    def step_plan(self, system) -> MpiStepPlan:
        return MpiStepPlan(self, system)

    # ---------------------------------------------------------------- what the run loop reports

    def count_outside(self, neighbours, count_now) -> int:
        """Particles outside the region, all ranks: each counts its own now (count_now())."""
        return int(self.sum(count_now()))

    def known_total(self, local_count: int) -> int | None:
        """The whole run's particle count needs a reduction: None."""
        return None

    def rank_label(self) -> str:
        return f" on rank {self.rank}"

    def setup_note(self) -> str | None:
        import numba

        return f"{self.size} MPI ranks, {numba.get_num_threads()} numba thread(s) each"

    def summary_note(self, steps: int, builds: int) -> str | None:
        timers = ", ".join(f"{k} {v:.3g} s" for k, v in self.timers.items())
        return (f"MPI rank {self.rank}: {self.reductions} reductions in {steps} steps, {builds} neighbour-list "
                f"builds; {timers}")

    # ---------------------------------------------------------------- checkpoints

    def open_collective_h5(self, path, **options):
        """`path` opened for writing by every rank together (the mpio driver)."""
        import h5py

        return h5py.File(path, "w", driver="mpio", comm=self.comm, **options)

    def cut_boxes(self, positions_and_kinds, lower, upper, periodic) -> None:
        """Rank 0 cuts the boxes from the particles positions_and_kinds() gives (called there only, so
        that only rank 0 reads every particle's position) and every rank gets them."""
        cut = None
        if self.rank == 0:
            position, kind = positions_and_kinds()
            self.decompose(position, kind, lower, upper, periodic)
            cut = (self.decomposition, self.region)
        self.decomposition, self.region = self.bcast(cut)

    # ---------------------------------------------------------------- ownership

    def decompose(self, position: np.ndarray, kind: np.ndarray, lower, upper, periodic) -> None:
        """Boxes from the full set of particles (the initial scene, the same on every rank)."""
        self.region = (np.asarray(lower, float), np.asarray(upper, float), np.asarray(periodic, bool))
        self.decomposition = bisect(position, particle_weights(kind), self.size, *self.region)

    # the scene's per-particle arrays, as distribute_scene sends them
    SCENE_ROWS = ("position", "velocity", "density", "mass", "kind", "inlet", "wall_motion")

    # fluid particles of the scene sample that places the first cut (every k-th by global id)
    CUT_SAMPLE = 200_000

    def build_share(self, case):
        """Every rank builds its own share of the case's scene (csph.scene.build.build_scene with a
        `share`), so none holds the whole scene, at set-up or after. Two passes over the lattice, the
        same on every rank: the first keeps the walls, the reserves and every k-th fluid particle, which
        give the boxes (each sampled fluid particle weighing k); the second keeps the particles in this
        rank's box. Returns a Scene as distribute_scene does.

        A case error is raised on every rank with the lowest failing rank's messages (the build is the
        same everywhere, so all fail alike; the exchange only guards against a rank left waiting)."""
        from csph.errors import CaseError
        from csph.scene.build import build_scene
        from csph.sph.kinds import FLUID

        failure, scene = None, None
        try:
            d0 = case.particles.spacing
            lattice = sum(float(np.prod([(b.max[a] - b.min[a]) / d0 for a in range(case.dimension)]))
                          for b in case.fluid_blocks)
            stride = max(1, int(lattice // self.CUT_SAMPLE))
            sample = build_scene(case, share=lambda pos, kind, ids: (kind != FLUID) | (ids % stride == 0))
            weights = particle_weights(sample.kind) * np.where(sample.kind == FLUID, float(stride), 1.0)
            self.region = (np.asarray(sample.lower, float), np.asarray(sample.upper, float),
                           np.asarray(sample.periodic, bool))
            self.decomposition = bisect(sample.position, weights, self.size, *self.region)
            del sample
            scene = build_scene(case, share=lambda pos, kind, ids: self.decomposition.owner(pos) == self.rank)
        except CaseError as e:
            failure = e.messages
        failures = self.comm.allgather(failure)
        first = next((f for f in failures if f is not None), None)
        if first is not None:
            raise CaseError(first)
        return scene

    def distribute_scene(self, build):
        """Rank 0 builds the scene (`build()`), cuts the boxes from it and sends each rank the particles in
        its box; every rank returns a Scene holding only its share, with `ids` (their global ids, the
        index in the whole scene) and `global_count` (the whole scene's particles); its `counts` are the
        whole scene's too, as the log reports them. So the whole scene is held once, on rank 0 and during
        set-up, not on every rank.

        A case error on rank 0 (the scene cannot be built) is raised on every rank."""
        from csph.errors import CaseError
        from csph.scene.build import Scene

        scene = None
        description = None
        if self.rank == 0:
            try:
                scene = build()
            except CaseError as e:
                description = ("error", e.messages)
            else:
                self.decompose(scene.position, scene.kind, scene.lower, scene.upper, scene.periodic)
                owner = self.decomposition.owner(scene.position)
                order = np.argsort(owner, kind="stable")
                bounds = np.searchsorted(owner[order], np.arange(self.size + 1))
                rows = {name: (getattr(scene, name).dtype, getattr(scene, name).shape[1:])
                        for name in self.SCENE_ROWS if getattr(scene, name) is not None}
                rows["ids"] = (np.dtype(np.int64), ())
                description = ("scene", {
                    "decomposition": self.decomposition, "region": self.region, "bounds": bounds, "rows": rows,
                    "lower": scene.lower, "upper": scene.upper, "periodic": scene.periodic, "notes": scene.notes,
                    "inlet_geometries": scene.inlet_geometries, "surfaces": scene.surfaces,
                    "motions": scene.motions, "counts": scene.counts, "count": len(scene.kind)})
        status, info = self.comm.bcast(description, root=0)
        if status == "error":
            raise CaseError(info)
        self.decomposition, self.region = info["decomposition"], info["region"]
        bounds = info["bounds"]
        lo, hi = int(bounds[self.rank]), int(bounds[self.rank + 1])
        share = {}
        if self.rank == 0:
            # the global ids travel as one more row: only rank 0 knows the order
            arrays = {name: getattr(scene, name) for name in info["rows"] if name != "ids"}
            arrays["ids"] = np.arange(len(scene.kind), dtype=np.int64)
            requests, buffers = [], []
            for tag, name in enumerate(info["rows"]):
                for q in range(1, self.size):
                    part = np.ascontiguousarray(arrays[name][order[bounds[q]: bounds[q + 1]]])
                    buffers.append(part)
                    requests.append(self.comm.Isend(part, dest=q, tag=tag))
                share[name] = arrays[name][order[lo:hi]]
            self.MPI.Request.Waitall(requests)
        else:
            for tag, (name, (dtype, tail)) in enumerate(info["rows"].items()):
                share[name] = np.empty((hi - lo,) + tuple(tail), dtype=dtype)
                self.comm.Recv(share[name], source=0, tag=tag)
        ids = share.pop("ids")
        del scene
        local = Scene(**share, lower=info["lower"], upper=info["upper"], periodic=info["periodic"],
                      notes=info["notes"], inlet_geometries=info["inlet_geometries"], surfaces=info["surfaces"],
                      motions=info["motions"])
        local.ids = ids
        local.counts = info["counts"]
        local.global_count = info["count"]
        return local

    def mine(self, position: np.ndarray) -> np.ndarray:
        return self.decomposition.owner(position) == self.rank

    def _rebalance_if_needed(self, state) -> None:
        """New boxes when the ranks' loads differ by more than `imbalance` (largest over mean).

        The load is each rank's measured compute time since the last cut (wall time less the time in
        halo exchanges, migration and reductions, where a rank waits for the others), once a few
        rebuilds have been timed; before that, the particle count weighted by kind. The new cut weights
        each particle by its kind times the measured cost per unit weight of the rank it comes from.
        """
        n = state.n_owned
        weights = particle_weights(state.kind[:n])
        now = time.perf_counter()
        waited = sum(self.timers.values())
        busy = (now - self._window_start) - (waited - self._window_waited)
        self._window_builds += 1
        timed = self._window_builds > 3
        measures = np.array(self.comm.allgather((busy, float(weights.sum()))))
        loads = measures[:, 0] if timed else measures[:, 1]
        if loads.max() <= self.imbalance * max(loads.mean(), 1e-300):
            return
        cost = measures[:, 0] / np.maximum(measures[:, 1], 1e-300) if timed else np.ones(self.size)
        counts = self.comm.allgather(n)
        stride = max(1, int(np.ceil(sum(counts) / SAMPLE)))
        gathered = self.comm.allgather((state.position[:n:stride], state.kind[:n:stride]))
        points = np.concatenate([g[0] for g in gathered])
        sample_weights = np.concatenate([particle_weights(g[1]) * cost[r] for r, g in enumerate(gathered)])
        self.decomposition = bisect(points, sample_weights, self.size, *self.region)
        self.rebalances += 1
        self._window_start, self._window_waited, self._window_builds = now, waited, 0

    # ---------------------------------------------------------------- migration and halo

    def rebuild(self, state, radius: float, period: np.ndarray, spatial_order) -> None:
        """Drop halos, migrate, rebalance if needed, sort the owned rows (spatial_order(state) gives the
        permutation) and build the halo rows."""
        t = time.perf_counter()
        _drop_halo(state)
        self._rebalance_if_needed(state)
        self._migrate(state)
        self.timers["migration"] += time.perf_counter() - t
        state.permute(spatial_order(state))
        t = time.perf_counter()
        self._build_halo(state, radius, period)
        self.timers["halo"] += time.perf_counter() - t

    def _counts_from(self, send: dict) -> np.ndarray:
        """How many rows each rank sends this one, given the rows this one sends each rank (one Alltoall
        of integers, no pickling)."""
        out = np.zeros(self.size, dtype=np.int64)
        for q, rows in send.items():
            out[q] = len(rows)
        counts = np.empty(self.size, dtype=np.int64)
        self.comm.Alltoall(out, counts)
        return counts

    def _migrate(self, state) -> None:
        """Particles whose position lies in another rank's box move there with every per-particle array:
        one message per array and destination, sent from contiguous buffers (no pickling), so the cost is
        the bytes moved."""
        n = state.n_owned
        owner = self.decomposition.owner(state.position[:n])
        send = {}
        for q in range(self.size):
            if q != self.rank:
                rows = np.flatnonzero(owner == q)
                if len(rows):
                    send[q] = rows
        counts = self._counts_from(send)
        keep = np.flatnonzero(owner == self.rank)
        if not send and not counts.any():
            return
        names = state.row_names()
        requests, buffers = [], []
        arrivals = {q: {} for q in range(self.size) if counts[q]}
        for tag, name in enumerate(names):
            array = getattr(state, name)
            for q, rows in send.items():
                buf = np.ascontiguousarray(array[rows])
                buffers.append(buf)
                requests.append(self.comm.Isend(buf, dest=q, tag=tag))
            for q, part in arrivals.items():
                part[name] = np.empty((int(counts[q]),) + array.shape[1:], dtype=array.dtype)
                requests.append(self.comm.Irecv(part[name], source=q, tag=tag))
        self.MPI.Request.Waitall(requests)
        _set_rows(state, names, keep, [arrivals[q] for q in sorted(arrivals)], n_halo=0)

    def _build_halo(self, state, radius: float, period: np.ndarray) -> None:
        n = state.n_owned
        position = state.position[:n]
        send = {}
        # only the ranks whose boxes come within the radius of this one can need its particles
        for q in self.decomposition.neighbours_of(self.rank, radius, period):
            rows = np.flatnonzero(self.decomposition.distance_to_box(position, q, period) < radius)
            if len(rows):
                send[q] = rows
        counts = self._counts_from(send)
        recv = {}
        offset = n
        for q in range(self.size):
            if counts[q]:
                recv[q] = (offset, int(counts[q]))
                offset += int(counts[q])
        self.send, self.recv = send, recv
        _grow_halo(state, offset - n)
        self.recv_rows = {q: np.arange(offset, offset + count) for q, (offset, count) in recv.items()}
        self.send_moving, self.recv_moving = None, None
        self._exchange(state, ("position", "velocity", "density", "pressure", "mass", "kind", "id"))
        # wall particles never move and keep their density and velocity: the exchanges of what moves
        # (moving_only) skip their rows, which are most of a halo in a wall-heavy case (where some walls
        # move, every row is exchanged)
        if getattr(state, "wall_motion", None) is None:
            self.send_moving = {q: rows[state.kind[rows] != WALL] for q, rows in send.items()}
            self.recv_moving = {q: offset + np.flatnonzero(state.kind[offset: offset + count] != WALL)
                                for q, (offset, count) in recv.items()}

    def exchange_halo(self, state, fields, moving_only: bool = False) -> None:
        t = time.perf_counter()
        self._exchange(state, fields, moving_only)
        self.timers["halo"] += time.perf_counter() - t

    def _exchange(self, state, fields, moving_only: bool = False) -> None:
        """Refresh the halo rows of `fields`: the floating-point fields go packed side by side, one
        message per neighbour rank and floating-point type (float64; float32 fields of a single-precision
        run), however many fields; other types one by one.
        `moving_only`: only the rows of fluid particles and inlet reserves (walls' values do not change)."""
        if moving_only and self.send_moving is not None:
            send, recv_rows = self.send_moving, self.recv_moving
        else:
            send, recv_rows = self.send, self.recv_rows
        names = set(state.row_names())
        packed: dict = {}  # dtype -> arrays
        single = []
        for name in fields:
            array = getattr(state, name, None)
            if array is None or name not in names or array.shape[0] != state.n:
                continue
            if array.dtype in (np.float64, np.float32):
                packed.setdefault(array.dtype, []).append(array)
            else:
                single.append(array)
        requests = []
        keep = []  # send buffers must live until the sends complete
        received = {}
        groups = []
        for tag, (dtype, arrays) in enumerate(packed.items()):
            widths = [int(np.prod(a.shape[1:])) for a in arrays]
            total = sum(widths)
            groups.append((tag, arrays, widths))
            for q, rows in send.items():
                buf = np.empty((len(rows), total), dtype=dtype)
                col = 0
                for array, width in zip(arrays, widths):
                    buf[:, col: col + width] = array[rows].reshape(len(rows), width)
                    col += width
                keep.append(buf)
                requests.append(self.comm.Isend(buf, dest=q, tag=tag))
            for q, rows in recv_rows.items():
                received[(tag, q)] = np.empty((len(rows), total), dtype=dtype)
                requests.append(self.comm.Irecv(received[(tag, q)], source=q, tag=tag))
        singles = {}
        for tag, array in enumerate(single, start=len(groups)):
            for q, rows in send.items():
                buf = np.ascontiguousarray(array[rows])
                keep.append(buf)
                requests.append(self.comm.Isend(buf, dest=q, tag=tag))
            for q, rows in recv_rows.items():
                singles[(tag, q)] = np.empty((len(rows),) + array.shape[1:], dtype=array.dtype)
                requests.append(self.comm.Irecv(singles[(tag, q)], source=q, tag=tag))
        self.MPI.Request.Waitall(requests)
        for tag, arrays, widths in groups:
            for q, rows in recv_rows.items():
                buf = received[(tag, q)]
                col = 0
                for array, width in zip(arrays, widths):
                    array[rows] = buf[:, col: col + width].reshape((len(rows),) + array.shape[1:])
                    col += width
        for tag, array in enumerate(single, start=len(groups)):
            for q, rows in recv_rows.items():
                array[rows] = singles[(tag, q)]

    # ---------------------------------------------------------------- gathering for output

    def gathered_state(self, state, names):
        """The owned rows of `names` of every rank on rank 0, as a GatheredState (None elsewhere)."""
        rows = self.gather_rows(state, names)
        return GatheredState(rows, state.dim) if rows is not None else None

    def gather_rows(self, state, names) -> dict | None:
        """The owned rows of `names` from every rank, concatenated on rank 0 (None elsewhere)."""
        n = state.n_owned
        local = {name: getattr(state, name)[:n] for name in names if getattr(state, name, None) is not None}
        parts = self.comm.gather(local, root=0)
        if self.rank != 0:
            return None
        return {name: np.concatenate([p[name] for p in parts]) for name in local}

    def rows_in_turn(self, rows: dict):
        """On rank 0, yield each rank's owned `rows` (name -> array) in turn (rank order), one rank's share
        in memory at a time; on the other ranks, send theirs and yield nothing."""
        local = rows
        if self.rank != 0:
            for q in range(1, self.size):
                if q == self.rank:
                    self.comm.send(local, dest=0, tag=77)
            return
        yield local
        for q in range(1, self.size):
            yield self.comm.recv(source=q, tag=77)


class GatheredState:
    """The owned particles of every rank, gathered on rank 0, with the attributes the diagnostics and
    snapshot writers read from a state."""

    def __init__(self, rows: dict, dim: int):
        for name, array in rows.items():
            setattr(self, name, array)
        self.dim = dim
        self.n_owned = len(rows["id"])
        self.polymer_stress = rows.get("polymer_stress")
        if "corrected" not in rows:
            self.corrected = np.zeros(0, dtype=np.bool_)


def _drop_halo(state) -> None:
    n = state.n_owned
    if state.n == n:
        return
    for name in state.row_names():
        setattr(state, name, np.ascontiguousarray(getattr(state, name)[:n]))


def _grow_halo(state, n_halo: int) -> None:
    n = state.n_owned
    for name in state.row_names():
        array = getattr(state, name)
        grown = np.zeros((n + n_halo,) + array.shape[1:], dtype=array.dtype)
        grown[:n] = array[:n]
        setattr(state, name, grown)


def _set_rows(state, names, keep: np.ndarray, arrivals: list[dict], n_halo: int) -> None:
    """Owned rows become the kept rows followed by the arrivals, for every per-particle array."""
    added = sum(len(part["id"]) for part in arrivals)
    n_new = len(keep) + added
    for name in names:
        array = getattr(state, name)
        grown = np.zeros((n_new + n_halo,) + array.shape[1:], dtype=array.dtype)
        grown[: len(keep)] = array[keep]
        offset = len(keep)
        for part in arrivals:
            m = len(part["id"])
            grown[offset: offset + m] = part[name]
            offset += m
        setattr(state, name, grown)
    state.n_owned = n_new
