"""Inflow from reserved particles (paper 3.5.2), between time steps.

Each inlet's reservoir moves rigidly at the inlet velocity (the integrator advances reserve particles
with their prescribed velocity). The work here is event-driven, so it costs nothing on most steps:

- before a step, when the inlet's speed changes (a profile, start or stop), the reserves of that
  inlet get the speed at the middle of the step;
- after a step, the distance the reservoir has advanced is accumulated; each time it passes another
  d0 (the first time d0/2, the front layer starting d0/2 behind the exit), the reserves that have
  crossed the exit plane become fluid and a new layer is added d0 behind the rearmost one, so the
  reservoir keeps its depth and the inflow never runs dry.

The injected volume is counted from the converted particles' masses over rho0 (each stands for its
share of the exit area times d0), and compared with the integral of U A over time in the diagnostics.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from csph.parallel.serial import SerialCommunicator
from csph.scene.inlets import InletGeometry, base_speed, speed_factor
from csph.sph.kinds import FLUID, RESERVE


def lateral_kick(perturbation, inlet: int, layer: int, speed: float, axes) -> np.ndarray:
    """The lateral velocity of one released layer (Inlet.perturbation): uniform in the disc (2D: the
    segment) of radius amplitude x speed spanned by the exit plane's axes, drawn from a generator seeded by
    (seed, inlet, layer), so it does not depend on the ranks or on a restart."""
    rng = np.random.default_rng([perturbation.seed, inlet, layer])
    radius = perturbation.amplitude * speed
    if len(axes) == 1:
        return radius * rng.uniform(-1.0, 1.0) * axes[0]
    r = radius * np.sqrt(rng.uniform())
    angle = rng.uniform(0.0, 2.0 * np.pi)
    return r * (np.cos(angle) * axes[0] + np.sin(angle) * axes[1])


@dataclass
class InletState:
    """What an inlet carries from step to step (and into a checkpoint)."""

    advanced: float = 0.0  # distance the reservoir has moved since the start [m]
    next_release: float = 0.0  # value of `advanced` at which the next layer crosses the exit [m]
    injected_mass: float = 0.0  # mass of the reserve particles released as fluid [kg]
    expected_volume: float = 0.0  # integral of U A dt [m^3; 2D m^2]
    speed: float = 0.0  # speed the reserves move at now [m/s]
    released_layers: int = 0

    def to_dict(self) -> dict:
        return dict(vars(self))


@dataclass
class Inflow:
    """The inlets of a run and their state."""

    case: object
    geometries: list[InletGeometry]
    states: list[InletState] = field(default_factory=list)
    # reserves are spread over the ranks of an MPI run: the released mass and the rear are reduced
    comm: object = field(default_factory=SerialCommunicator)

    def __post_init__(self):
        d0 = self.case.particles.spacing
        self.d0 = d0
        self.rho0 = self.case.fluid.density
        self.dim = self.case.dimension
        self.base = [base_speed(inlet, self.dim) for inlet in self.case.inlets]
        if not self.states:
            self.states = [InletState(next_release=0.5 * d0,
                                      speed=b * speed_factor(inlet, 0.0))
                           for inlet, b in zip(self.case.inlets, self.base)]
        self.next_id = None

    def state_dict(self) -> dict:
        """Each inlet's state and the next global id, as scalars."""
        return {"states": [st.to_dict() for st in self.states], "next_id": self.next_id}

    def load_state(self, state: dict) -> None:
        self.states = [InletState(**st) for st in state["states"]]
        self.next_id = state["next_id"]

    def before_step(self, state, t: float, dt: float) -> None:
        """Give each inlet's reserves the speed at the middle of the coming step (when it changed)."""
        for k, (inlet, st) in enumerate(zip(self.case.inlets, self.states)):
            speed = self.base[k] * speed_factor(inlet, t + 0.5 * dt)
            if speed != st.speed:
                mine = self._reserves(state, k)
                state.velocity[mine] = speed * self.geometries[k].normal
                st.speed = speed

    def after_step(self, state, t: float, dt: float) -> bool:
        """Release the layers that crossed their exit during the step [t - dt, t] and top the reservoirs up;
        True when particles were added (the neighbour list then rebuilds by itself)."""
        added = False
        for k, (inlet, g, st) in enumerate(zip(self.case.inlets, self.geometries, self.states)):
            st.advanced += st.speed * dt
            st.expected_volume += st.speed * dt * g.area
            if st.advanced < st.next_release - 1e-9 * self.d0:
                continue
            mine = self._reserves(state, k)
            s = g.signed_distance(state.position[mine])
            crossed = mine[s >= -1e-9 * self.d0]
            state.kind[crossed] = FLUID
            state.inlet[crossed] = -1
            if inlet.perturbation is not None and len(crossed):
                state.velocity[crossed] += lateral_kick(inlet.perturbation, k, st.released_layers, st.speed, g.axes)
            st.injected_mass += float(self.comm.sum(float(state.mass[crossed].sum())))
            while st.advanced >= st.next_release - 1e-9 * self.d0:
                st.next_release += self.d0
                st.released_layers += 1
            # top up: new layers d0 behind the rearmost remaining one, until the reservoir is deep again
            # the reservoir spans [-layers d0, 0) behind the exit
            remaining = s[s < -1e-9 * self.d0]
            rear = float(self.comm.min(float(remaining.min()) if len(remaining) else np.inf))
            if not np.isfinite(rear):
                rear = 0.0
            new_layers = int(np.floor((rear + g.layers * self.d0) / self.d0 + 1e-6))
            if new_layers > 0:
                self._add_layers(state, k, g, rear, new_layers, st.speed)
                added = True
        return added

    def _reserves(self, state, k: int) -> np.ndarray:
        n = state.n_owned
        return np.flatnonzero((state.kind[:n] == RESERVE) & (state.inlet[:n] == k))

    def _add_layers(self, state, k, g: InletGeometry, rear: float, count: int, speed: float):
        if self.next_id is None:
            self.next_id = int(state.id.max()) + 1 if state.n else 0
        pos = np.concatenate([g.layer(rear - (j + 1) * self.d0) for j in range(count)])
        m = len(pos)
        # every rank computes the whole layer and its ids, and keeps the particles in its box
        mine = self.comm.mine(pos)
        ids = np.arange(self.next_id, self.next_id + m, dtype=np.int64)
        mass = np.tile(self.rho0 * g.areas * self.d0, count)
        kept = int(mine.sum())
        state.append(pos[mine], np.tile(speed * g.normal, (kept, 1)), np.full(kept, self.rho0), mass[mine],
                     np.full(kept, RESERVE, np.int8), ids[mine], np.full(kept, k, np.int16))
        self.next_id += m

    def largest_speed(self) -> float:
        """The fastest a reserve, or a layer released at the end of the last step, moves now [m/s] (the same on
        every rank): the inlet's speed, and with a perturbation its lateral kick on top (at most
        amplitude x speed), which the step's measured fluid speed predates."""
        return max((abs(st.speed) * (1.0 + (inlet.perturbation.amplitude if inlet.perturbation is not None else 0.0))
                    for inlet, st in zip(self.case.inlets, self.states)), default=0.0)

    def injected_volumes(self) -> list[float]:
        return [st.injected_mass / self.rho0 for st in self.states]

    def expected_volumes(self) -> list[float]:
        return [st.expected_volume for st in self.states]
