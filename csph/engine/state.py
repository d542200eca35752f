"""Particle state as a structure of arrays: owned particles first, halo copies after."""

from __future__ import annotations

import numpy as np

from csph.sph.kinds import FLUID, WALL


class ParticleState:
    """Every per-particle array of a run. Rates and work arrays live beside the state."""

    # work arrays that every evaluation writes before it reads them: a permutation need not carry them
    RECOMPUTED = frozenset({"mirror_fell_back", "no_slip_velocity", "velocity_gradient", "extra_stress", "density_rate",
                            "acceleration", "density_gradient", "shift", "polymer_stress_rate", "correction", "corrected"})

    CARRIED_RATES = frozenset({"acceleration", "density_rate", "polymer_stress_rate"})

    # the implicit viscous solve's work rows (enable_viscous_solve): halo-exchanged like the state, never
    # carried by a permutation and never part of a checkpoint
    VISCOUS_SOLVE_ROWS = ("viscous_iterate", "viscous_ghost", "viscous_pressure", "viscous_gradient", "viscous_stress")
    RECOMPUTED = RECOMPUTED | frozenset(VISCOUS_SOLVE_ROWS)

    def __init__(self, position, velocity, density, mass, kind, ids, pressure=None, real=np.float64):
        """`real`: the floating-point type of every per-particle field but the positions and the density
        (and their start-of-step copies), which stay float64 (scheme.precision: float32 is mixed
        precision). The density must: a step changes it by dt rho div(u), which in a slow flow is below
        half a float32 ulp of rho and would be rounded away, freezing the density (measured: a start-up
        channel in float32 density kept its initial density exactly)."""
        n, dim = position.shape
        self.dim = dim
        self.n_owned = n
        self.real = real = np.dtype(real)
        self.position = np.ascontiguousarray(position, dtype=np.float64)
        self.velocity = np.ascontiguousarray(velocity, dtype=real)
        self.density = np.ascontiguousarray(density, dtype=np.float64)
        self.mass = np.ascontiguousarray(mass, dtype=real)
        self.kind = np.ascontiguousarray(kind, dtype=np.int8)
        self.id = np.ascontiguousarray(ids, dtype=np.int64)
        self.pressure = np.zeros(n, dtype=real) if pressure is None else np.ascontiguousarray(pressure, dtype=real)
        nsym = 3 if dim == 2 else 6
        # work arrays, allocated once
        self.no_slip_velocity = np.zeros((n, dim), dtype=real)
        self.velocity_gradient = np.zeros((n, dim * dim), dtype=real)
        self.extra_stress = np.zeros((n, nsym), dtype=real)
        self.density_rate = np.zeros(n, dtype=real)
        self.acceleration = np.zeros((n, dim), dtype=real)
        self.density_gradient = np.zeros((0, dim), dtype=real)
        self.shift = np.zeros((0, dim))  # float64: a displacement of the float64 positions
        self.polymer_stress = None  # viscoelastic runs only (enable_polymer)
        self.correction = np.zeros((0, dim * dim), dtype=real)  # KGC/CSPH runs only (enable_correction)
        self.corrected = np.zeros(0, dtype=np.bool_)
        self.enabled: set[str] = set()  # optional per-particle arrays switched on (enable_*)
        # integrator copies of the state at the start of the step
        self.position_start = np.empty_like(self.position)
        self.velocity_start = np.empty_like(self.velocity)
        self.density_start = np.empty_like(self.density)

    CORE_ROWS = ("position", "velocity", "density", "mass", "kind", "id", "pressure", "no_slip_velocity",
                 "velocity_gradient", "extra_stress", "density_rate", "acceleration", "position_start",
                 "velocity_start", "density_start")

    def row_names(self) -> list[str]:
        """Names of the per-particle arrays this run carries (one row per particle, owned then halo)."""
        names = list(self.CORE_ROWS)
        for name in ("density_gradient", "shift", "correction", "corrected"):
            if name in self.enabled:
                names.append(name)
        if self.polymer_stress is not None:
            names += ["polymer_stress", "polymer_stress_rate"]
            if "log_conformation" in self.enabled:
                names += ["log_conformation", "log_conformation_start"]
            else:
                names.append("polymer_stress_start")
        if "rate_history" in self.enabled:
            names += ["acceleration_previous", "density_rate_previous"]
            if self.polymer_stress is not None:
                names.append("polymer_stress_rate_previous")
        if "viscous_solve" in self.enabled:
            names += [name for name in self.VISCOUS_SOLVE_ROWS if getattr(self, name) is not None]
        if getattr(self, "inlet", None) is not None:
            names.append("inlet")
        if getattr(self, "wall_motion", None) is not None:
            names.append("wall_motion")
        if getattr(self, "mirror_offset", None) is not None:
            names += ["mirror_offset", "free_slip", "mirror_fell_back"]
        return names

    def state_dict(self) -> dict[str, np.ndarray]:
        """Every array of the state, as it is (a checkpoint of one process holds them all), but the
        implicit solve's work rows."""
        return {name: array for name, array in vars(self).items()
                if isinstance(array, np.ndarray) and name not in self.VISCOUS_SOLVE_ROWS}

    def owned_rows(self) -> dict[str, np.ndarray]:
        """The owned rows of every per-particle array this run carries (a rank's share of a checkpoint), but
        the implicit solve's work rows."""
        n = self.n_owned
        return {name: getattr(self, name)[:n] for name in self.row_names() if name not in self.VISCOUS_SOLVE_ROWS}

    def load_state(self, rows: dict[str, np.ndarray]) -> None:
        """Take the per-particle arrays of `rows` (owned rows, as a checkpoint holds them): those this run
        carries that `rows` lacks (the rate history, restarting the extrapolated midpoint from a
        predictor-corrector's checkpoint) start at zero, as at a run's start."""
        count = len(rows["id"])
        for name in self.row_names():
            if name in rows:
                setattr(self, name, np.ascontiguousarray(rows[name]))
            else:
                array = getattr(self, name)
                setattr(self, name, np.zeros((count,) + array.shape[1:], dtype=array.dtype))
        self.n_owned = count

    @property
    def n(self) -> int:
        return self.position.shape[0]

    @property
    def fluid(self) -> np.ndarray:
        return self.kind[: self.n_owned] == FLUID

    @property
    def wall(self) -> np.ndarray:
        return self.kind[: self.n_owned] == WALL

    def permute(self, order):
        """Reorder the owned particles: row k takes the old row order[k] in every per-particle array.

        Global ids travel with their particles, so output stays identifiable by id.
        """
        n_owned = self.n_owned
        # the extrapolated midpoint starts a step from the last evaluation's rates, and a rebuild may come
        # between (the shift's), so with a rate history the rates travel too
        skipped = self.RECOMPUTED - self.CARRIED_RATES if "rate_history" in self.enabled else self.RECOMPUTED
        for name, array in vars(self).items():
            if name in skipped:
                continue
            if isinstance(array, np.ndarray) and array.ndim >= 1 and array.shape[0] == self.n:
                array[:n_owned] = array[order]

    def enable_inlets(self, inlet):
        """The inlet each reserve particle belongs to (-1 for the rest), travelling with the particles."""
        self.inlet = np.ascontiguousarray(inlet, dtype=np.int16)

    def enable_wall_motion(self, wall_motion):
        """The moving wall each wall particle belongs to (-1 for the rest), travelling with the particles."""
        self.wall_motion = np.ascontiguousarray(wall_motion, dtype=np.int16)

    def enable_mirror_walls(self, mirror_offset, free_slip):
        """Each wall particle's offset to its mirror point across the wall surface (wall_particles.treatment:
        mirror) and whether its wall is free-slip, travelling with the particles; zero at fluid and reserve
        rows, never read."""
        self.mirror_offset = np.ascontiguousarray(mirror_offset, dtype=np.float64)
        self.free_slip = np.ascontiguousarray(free_slip, dtype=np.int8)
        self.mirror_fell_back = np.zeros(self.n, dtype=np.int8)

    def append(self, position, velocity, density, mass, kind, ids, inlet=None):
        """Add particles at the end of the owned rows; every per-particle array grows, the new rows of
        work and polymer arrays starting at zero. Halo rows (an MPI run) are dropped: the neighbour
        list must be rebuilt after an append, which builds them again."""
        m = len(position)
        if m == 0:
            return
        n = self.n_owned
        given = {"position": position, "velocity": velocity, "density": density, "mass": mass, "kind": kind,
                 "id": ids}
        if inlet is not None:
            given["inlet"] = inlet
        for name in self.row_names():
            array = getattr(self, name)
            grown = np.zeros((n + m,) + array.shape[1:], dtype=array.dtype)
            grown[:n] = array[:n]
            if name in given:
                grown[n:] = given[name]
            elif name in ("inlet", "wall_motion"):
                grown[n:] = -1
            setattr(self, name, grown)
        self.n_owned = n + m

    def enable_polymer(self, modes: int, components: int, log_conformation: bool = False):
        """Polymer stress per mode, its copy at the start of the step and the rate of what the update
        advances: the stress itself, or (log_conformation) psi = log(I + tau/G0), kept with its own
        start copy while polymer_stress holds the tau it gives."""
        self.polymer_stress = np.zeros((self.n, modes, components), dtype=self.real)
        self.polymer_stress_rate = np.zeros_like(self.polymer_stress)
        if log_conformation:
            self.enabled.add("log_conformation")
            self.log_conformation = np.zeros_like(self.polymer_stress)  # tau = 0 at the start: psi = 0
            self.log_conformation_start = np.zeros_like(self.polymer_stress)
        else:
            self.polymer_stress_start = np.zeros_like(self.polymer_stress)

    def enable_rate_history(self):
        """The rates of the evaluation before the last (time.integrator: extrapolated_midpoint), which the
        next step's predictor extrapolates from; unlike the rates they travel with the particles."""
        self.enabled.add("rate_history")
        self.acceleration_previous = np.zeros_like(self.acceleration)
        self.density_rate_previous = np.zeros_like(self.density_rate)
        if self.polymer_stress is not None:
            self.polymer_stress_rate_previous = np.zeros_like(self.polymer_stress_rate)

    def enable_correction(self):
        self.enabled |= {"correction", "corrected"}
        self.correction = np.zeros((self.n, self.dim * self.dim), dtype=self.real)
        self.corrected = np.zeros(self.n, dtype=np.bool_)

    def enable_shifting(self):
        self.enabled.add("shift")
        self.shift = np.zeros((self.n, self.dim))

    def enable_viscous_solve(self, stress_width: int):
        """The implicit viscous solve's work rows: the vector its operator reads, that vector's ghost
        velocities and wall pressures (a scratch the wall pass writes), and with the stress or split form
        (stress_width > 0) the vector's velocity gradient and solvent stress."""
        self.enabled.add("viscous_solve")
        n, dim = self.n, self.dim
        self.viscous_iterate = np.zeros((n, dim), dtype=self.real)
        self.viscous_ghost = np.zeros((n, dim), dtype=self.real)
        self.viscous_pressure = np.zeros(n, dtype=self.real)
        self.viscous_gradient = np.zeros((n, dim * dim), dtype=self.real) if stress_width else None
        self.viscous_stress = np.zeros((n, stress_width), dtype=self.real) if stress_width else None

    def enable_density_gradient(self):
        self.enabled.add("density_gradient")
        self.density_gradient = np.zeros((self.n, self.dim), dtype=self.real)

    def nbytes(self) -> int:
        return sum(v.nbytes for v in vars(self).values() if isinstance(v, np.ndarray))
