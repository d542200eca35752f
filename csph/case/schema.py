"""The case file: one pydantic model per YAML section.

Every quantity is in SI units; the unit of each field is in its description
(and so in `csph schema` and docs/case-reference.md). Models forbid unknown
keys and are frozen once loaded: a run reads its case, it never edits it.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BeforeValidator, Field, field_validator, model_validator

from csph.physics.models import MODELS
from csph.physics.models.base import (  # noqa: F401 (re-exported: the case's number types and section base)
    DENSITY_RANGE, VISCOSITY_RANGE, Float, Int, Section, _not_a_boolean)

from csph.case.geometry import cylinder_bounds

AXES = "xyz"


Vector = Annotated[list[Float], Field(min_length=2, max_length=3)]
"""One number per axis (2 in 2D, 3 in 3D; the count is checked against `dimension` after loading)."""

# Physical ranges: a value outside them is a mistake (a unit, a typo, an exponent), never a material or a
# scene csph can simulate. Each is stated in its field's description and in the error message.
SPACING_RANGE = (1e-8, 1e3)  # m: from a tenth of a micrometre, below which no fluid is a continuum, to 1 km
SOUND_SPEED_MAX = 1e5  # m/s: eight times the fastest sound in any material (diamond, about 12,000 m/s)
PRESSURE_MAX = 1e10  # Pa: 10 GPa, the pressure at 300 km depth in the Earth
TIME_END_MAX = 1e6  # s: 11.6 days of simulated time
BODY_FORCE_MAX = 1e5  # m/s^2: 10,000 g, ten times a casting centrifuge's
SPEED_MAX = SOUND_SPEED_MAX  # m/s: no inflow can outrun the fastest sound speed csph accepts


def _check_corners(lo: list[float], hi: list[float]) -> None:
    """min below max on every axis, with as many entries in both."""
    if len(lo) != len(hi):
        raise ValueError(
            f"min has {len(lo)} entries and max has {len(hi)}; give both one entry per axis (got min={lo}, max={hi})"
        )
    for a, (x0, x1) in enumerate(zip(lo, hi)):
        if x0 >= x1:
            raise ValueError(
                f"min must be below max on every axis, but on {AXES[a]} min = {x0!r} is not below max = {x1!r} "
                f"(got min={lo}, max={hi})"
            )


class Particles(Section):
    """Particle lattice and kernel support."""

    spacing: Float = Field(
        ge=SPACING_RANGE[0], le=SPACING_RANGE[1],
        description="Initial particle spacing d0 [m], 1e-8 to 1e3 (a tenth of a micrometre to a kilometre).",
    )
    smoothing_ratio: Float = Field(
        1.3, ge=1.0, le=2.0, description="Smoothing length over spacing, h/d0 [-]. Kernel support is 2h."
    )


def _newtonian_by_default(value):
    """A fluid section without `model` is Newtonian."""
    if isinstance(value, dict) and "model" not in value:
        return {**value, "model": "newtonian"}
    return value


FluidSection = Annotated[
    Union[tuple(m.Fluid for m in MODELS)], Field(discriminator="model"), BeforeValidator(_newtonian_by_default)
]
"""The fluid section: one of the models' Fluid sections (csph.physics.models), by its `model` (default
newtonian)."""


class EquationOfState(Section):
    """Weakly compressible pressure law p(rho)."""

    form: Literal["linear", "quadratic", "tait"] = Field(
        "linear",
        description=(
            "linear: p = c^2 (rho - rho0) + p_b; quadratic (paper eq. 9): p = c^2 rho^2 / (2 rho0), which "
            "carries a background pressure c^2 rho0 / 2 and suits confined flows only; "
            "tait: p = rho0 c^2 / gamma ((rho/rho0)^gamma - 1) + p_b."
        ),
    )
    sound_speed: Float = Field(
        gt=0, le=SOUND_SPEED_MAX,
        description="Artificial sound speed c [m/s], at most 1e5 (eight times sound in diamond); keep Mach = U/c "
                    "below 0.1.",
    )
    background_pressure: Float = Field(
        0.0, ge=0, le=PRESSURE_MAX,
        description="Background pressure p_b added to linear and tait [Pa], at most 1e10 (10 GPa).",
    )
    tait_exponent: Float = Field(7.0, gt=1, description="Tait exponent gamma [-].")


class DensityDiffusion(Section):
    """Diffusive term in the continuity equation (paper eq. 30)."""

    form: Literal["molteni_colagrossi", "delta_sph", "none"] = Field(
        "molteni_colagrossi",
        description="molteni_colagrossi (the paper's), delta_sph (Antuono et al. 2010, renormalised gradient), none.",
    )
    coefficient: Float = Field(0.1, ge=0, le=1, description="Coefficient zeta [-] (paper: 0 < zeta < 0.1).")


class ArtificialViscosity(Section):
    """Monaghan artificial viscosity (paper eq. 31, sign corrected)."""

    coefficient: Float = Field(0.1, ge=0, le=1, description="Overall factor chi [-] (paper: 0 < chi < 0.2); 0 turns it off.")
    alpha: Float = Field(1.0, ge=0, description="Linear coefficient alpha_I [-].")
    beta: Float = Field(0.0, ge=0, description="Quadratic coefficient beta_I [-].")


class ParticleShifting(Section):
    """Fickian particle shifting after each step (Lind et al. 2012; Sun et al. 2017; docs/method.md)."""

    form: Literal["none", "fickian"] = Field(
        "none",
        description=(
            "none, or fickian: move fluid particles down the concentration gradient, "
            "delta_r = -A h U dt grad C (U the largest fluid speed), to undo the streaks and clumps that "
            "plain WCSPH particles form in shear. Particles at a free surface are not shifted."
        ),
    )
    coefficient: Float = Field(4.0, gt=0, le=20, description="Coefficient A [-] of the shifting diffusivity A h U dt.")
    anticlumping: Float = Field(0.2, ge=0, le=1, description="Anti-clumping weight R [-] (Monaghan 2000) in grad C.")
    max_per_step: Float = Field(
        0.1, gt=0, le=0.5, description="Largest shift of a particle in one step, as a fraction of the spacing d0 [-]."
    )
    free_surface: Literal["auto", "divergence", "none"] = Field(
        "auto",
        description=(
            "Which particles count as at a free surface and are not shifted. divergence: those whose kernel "
            "support is truncated (position divergence below dim - 0.5; Lind et al. 2012). none, for confined "
            "flows: every fluid particle is shifted, since there a truncated support is a void inside the "
            "fluid, such as a clump of particles leaves around itself, which shifting must close (left "
            "unshifted, such a clump stopped an Oldroyd-B cylinder channel at 128 across; docs/method.md). "
            "auto: none where the case has no free surface (no inlet, and the fluid blocks fill their closed "
            "walls and periodic sides), divergence otherwise."
        ),
    )
    correct_fields: bool = Field(
        False,
        description=(
            "Carry velocity, density and polymer stress to each particle's shifted position by the first-order "
            "Taylor increment delta_r . grad(phi), with the renormalised gradient over fluid neighbours (Lind "
            "et al. 2012; Xenakis et al. 2015). Without it a shifted particle keeps its values, an error of "
            "|delta_r| |grad phi| a step that accumulates where particles stay long, as in the stress strand "
            "behind a cylinder (docs/method.md). Costs one more neighbour pass a step."
        ),
    )


class CsphCriterion(Section):
    """The interior/boundary criterion of the corrected schemes (csph.sph.correction)."""

    completeness: Float = Field(
        0.95, ge=0.5, le=0.99,
        description="csph: a particle is interior only if its kernel sum sum_j V_j W_ij (itself included) is at "
                    "least this [-] (about 1 inside the fluid, about 0.5 on a free surface).",
    )
    walls_are_boundary: bool = Field(
        True, description="csph: a particle with a wall particle within its support uses plain SPH."
    )
    conditioning: Float = Field(
        0.1, ge=0, le=0.9,
        description="kgc and csph: the correction is used only if det(A) >= conditioning * prod(diag A) [-]; "
                    "otherwise that particle falls back to plain SPH.",
    )


class Scheme(Section):
    """Discretisation choices."""

    gradient: Literal["tsph", "kgc", "csph"] = Field(
        "tsph",
        description=(
            "Kernel gradient in continuity, momentum and the velocity gradient: tsph (plain SPH), kgc (the "
            "corrected gradient of paper eq. 24 wherever its matrix is well conditioned) or csph (paper eq. 28: "
            "corrected for interior particles, plain near free surfaces and walls; see scheme.csph)."
        ),
    )
    csph: CsphCriterion = Field(
        default_factory=CsphCriterion,
        description="Which particles count as interior for gradient: csph, and when the correction is refused.",
    )
    viscous_form: Literal["morris", "stress", "split"] = Field(
        "morris",
        description=(
            "Solvent viscous force: morris (Laplacian form of Morris, Fox & Zhu 1997), stress (paper eq. 17: "
            "divergence of eta (L + L^T) from the SPH velocity gradient, whose nested first derivatives leave "
            "an odd-even velocity mode undamped in wall-bounded flows) or split (morris for div(eta L) plus the "
            "stress form of div(eta L^T): the stress form's condition at free surfaces with Morris's damping). "
            "morris takes a free surface as one of zero normal velocity gradient instead of zero traction, which "
            "stiffens jets and sheets against bending: use split or stress for free surfaces at low Reynolds "
            "number (csph warns below 10); docs/method.md."
        ),
    )
    precision: Literal["float64", "float32"] = Field(
        "float64",
        description=(
            "Floating-point type of the particle fields. float32 stores velocity, density, pressure, stresses "
            "and the work arrays in single precision (the sums in the pair loops stay double) and keeps "
            "positions in double, so a particle's place is not rounded to 1e-7 of the domain; it saves memory "
            "and costs accuracy (docs/accuracy-vs-cost.md measures both)."
        ),
    )
    polymer_stress_form: Literal["direct", "log_conformation"] = Field(
        "direct",
        description=(
            "Viscoelastic models: what the constitutive update advances. direct: the polymer stress tau of "
            "each mode (paper eq. 18); log_conformation: psi = log(I + tau/G0) (Fattal & Kupferman 2004), "
            "which keeps the conformation positive definite by construction (the usual remedy for the "
            "high-Weissenberg breakdown of grid codes), at the cost of two 3x3 eigenproblems per particle, mode "
            "and half step (docs/models.md, docs/stability.md). "
            "Not used by newtonian."
        ),
    )
    density_diffusion: DensityDiffusion = Field(
        default_factory=DensityDiffusion, description="Diffusive term in the continuity equation."
    )
    fluid_volume: Literal["auto", "held", "free"] = Field(
        "auto",
        description=(
            "held: after each step every fluid density is scaled by one common factor so that the fluid's "
            "volume, the sum of m / rho, keeps its initial value, as it does in a confined flow. The "
            "continuity equation's kernel sums over sheared, disordered particles do not add up to zero, so "
            "without it the mean density, and with it the background pressure, creeps; in the periodic "
            "cylinder array it rose 1.2 % in 555 s and the Darcy velocity fell 13 % (docs/method.md). "
            "free: the densities as the continuity equation gives them. auto: held where the fluid is "
            "confined (no free surface, no inlet, no moving wall), free elsewhere. held is refused for a "
            "case with a free surface."
        ),
    )
    artificial_viscosity: ArtificialViscosity = Field(
        default_factory=ArtificialViscosity, description="Monaghan artificial viscosity."
    )
    particle_shifting: ParticleShifting = Field(
        default_factory=ParticleShifting, description="Particle shifting after each step (off by default)."
    )


class Time(Section):
    """Time span and time step control (paper eq. 34)."""

    end: Float = Field(
        gt=0, le=TIME_END_MAX,
        description="End time [s], at most 1e6 (11.6 days). A run needing more than 1e12 steps to reach it is refused.",
    )
    step: Float | None = Field(
        None,
        gt=0,
        description="Fixed time step [s]; omitted: adaptive step from the limits below. "
        "A fixed step above the limits is refused.",
    )
    acoustic_factor: Float = Field(0.25, gt=0, le=0.5, description="dt <= factor * h / (c + max|u|) [-].")
    viscous_factor: Float = Field(0.125, gt=0, le=0.25, description="dt <= factor * h^2 / nu (the solvent's beta0 nu0 for a viscoelastic fluid) [-].")
    force_factor: Float = Field(0.25, gt=0, le=0.5, description="dt <= factor * sqrt(h / max|a|) [-].")
    integrator: Literal["predictor_corrector", "extrapolated_midpoint"] = Field(
        "predictor_corrector",
        description="predictor_corrector: second-order midpoint predictor-corrector (Monaghan), two "
        "evaluations a step. extrapolated_midpoint: the same midpoint step with one evaluation, its predictor "
        "extrapolating the last two midpoint rates (second order); about half the cost of a step where the "
        "acoustic limit sets it, but its viscous and relaxation limits are a third of the predictor-corrector's "
        "(docs/method.md).",
    )
    max_steps: Int | None = Field(None, gt=0, description="Stop after this many steps even before the end time.")
    viscosity: Literal["explicit", "implicit"] = Field(
        "explicit",
        description="explicit: the solvent's viscous term is a rate like the others, and its limit "
        "viscous_factor h^2 / nu bounds the step. implicit: each step solves it for the new velocity (a "
        "second-order, L-stable implicit-explicit step whose explicit part is the integrator's), matrix-free "
        "with preconditioned conjugate gradients or BiCGSTAB, so the viscous limit does not apply "
        "(docs/method.md, implicit solvent viscosity).",
    )
    viscous_tolerance: Float = Field(
        1e-6, gt=0, lt=0.1,
        description="With viscosity: implicit, the solve stops when its residual is below this fraction of "
        "its right-hand side's norm [-], between 0 and 0.1.",
    )
    viscous_max_iterations: Int = Field(
        300, gt=0, le=100_000,
        description="With viscosity: implicit, a solve that has not reached viscous_tolerance after this many "
        "iterations stops the run (exit code 3) with the step and the residual.",
    )


class Domain(Section):
    """The computational box. Required when an axis is periodic; otherwise derived from walls and fluid."""

    min: Vector = Field(description="Lower corner [m].")
    max: Vector = Field(description="Upper corner [m].")
    periodic: Annotated[list[bool], Field(min_length=2, max_length=3)] | None = Field(
        None, description="Per axis: true where the axis is periodic, e.g. [true, false]; default none periodic."
    )

    @model_validator(mode="after")
    def _ordered(self):
        _check_corners(self.min, self.max)
        if self.periodic is not None and len(self.periodic) != len(self.min):
            raise ValueError(
                f"periodic needs one entry per axis, like min and max (got periodic={self.periodic}, min={self.min})"
            )
        return self


Face = Literal["-x", "+x", "-y", "+y", "-z", "+z"]


def _face(axis: int, side: int) -> str:
    return f"{'-' if side < 0 else '+'}{AXES[axis]}"


class WallEntry(Section):
    """A `walls` entry: one subclass per wall type, its `type` field the discriminator of `Wall`.

    Besides its fields, each answers what the case checks (csph.case.checks) and the estimates
    (csph.case.derived) ask of a wall from the case alone, below; its geometry (particles, solid side,
    cavity) is the module of the same type in csph.scene.walls (docs/adding-a-wall.md). A problem is
    (key path inside the entry, message) or (key path, message, value), the message as csph validate
    prints it after the path."""

    slip: Literal["no_slip", "free_slip"] = Field(
        "no_slip",
        description=(
            "The wall's tangential condition: no_slip (default), or free_slip, no shear stress (a symmetry "
            "plane, a lubricated wall): the ghost velocity keeps the fluid's tangential velocity at the mirror "
            "point and mirrors its normal one. free_slip needs wall_particles.treatment: mirror."
        ),
    )

    def vectors(self) -> list[tuple[tuple, list]]:
        """(key path, vector) of each field that needs one entry per axis (checked before anything else)."""
        return []

    def coordinates(self) -> list[float]:
        """Magnitudes of the entry's coordinates and lengths [m], for the case's length scale."""
        return []

    def shape_problems(self, index: int, dim: int) -> list[tuple]:
        """Problems of the entry's fields in `dim` dimensions (the vectors already have `dim` entries)."""
        return []

    def periodic_problems(self, index: int, periodic: list[int], periodic_text: str) -> list[tuple]:
        """Problems of a wall across a periodic axis (`periodic`: those axes; `periodic_text`: how
        domain.periodic is written in messages)."""
        return []

    def layer_problems(self, index: int, dim: int, layers: int, thickness: float, d0: float) -> list[tuple]:
        """Problems of a solid too thin for the `layers` wall layers (`thickness` [m]) at spacing d0."""
        return []

    def estimated_particles(self, dim: int, d0: float, layers: int) -> float:
        """Roughly and from above, how many wall particles the entry makes (0: bounded by the others)."""
        return 0.0

    @classmethod
    def group_block_problems(cls, walls: list, block_index: int, block, dim: int, tol: float) -> list[tuple]:
        """Problems of fluid block `block_index` against all the case's walls of this type together
        (`walls`: their (index, entry) pairs), as fluid_block_problems'."""
        return []

    def fluid_block_problems(self, index: int, block_index: int, block, dim: int, tol: float) -> list[tuple]:
        """Problems of fluid block `block_index` against this wall alone: (path from the case's root,
        message[, value]). `tol`: the case's length tolerance [m]."""
        return []

    # whether the case has a free surface (csph.case.checks.has_free_surface)
    def container_rank(self) -> int | None:
        """None, or the wall is a container a fluid block can sit in: a block goes to the first container
        of the lowest rank whose `container_bounds` hold it (boxes 0, round containers 1)."""
        return None

    def container_bounds(self, dim: int) -> tuple:
        """(lower, upper) of the container [m]: a block filling them fills the container."""
        raise NotImplementedError

    def open_to_air(self, periodic: list[int]) -> bool:
        """Whether the container has an opening (a free surface above the fluid it holds)."""
        return False

    def domain_bound(self, axis: int, lower: list, upper: list, domain, tol: float, dim: int) -> int | None:
        """Fluid held by the domain: the side (+1: the fluid is above, -1: below) the wall closes along
        `axis`, or None; a wall closing it short of the domain's face moves `lower` or `upper` in place."""
        return None


class BoxWall(WallEntry):
    """A box whose inside holds the fluid; walls lie outside its faces."""

    type: Literal["box"] = Field(description="'box'.")
    min: Vector = Field(description="Inner lower corner [m].")
    max: Vector = Field(description="Inner upper corner [m].")
    open: list[Face] = Field(
        default_factory=list,
        description="Faces without a wall, from -x, +x, -y, +y, -z, +z; e.g. ['+z'] for an open top. "
        "Faces normal to a periodic axis must be open.",
    )

    @model_validator(mode="after")
    def _ordered(self):
        _check_corners(self.min, self.max)
        return self

    def vectors(self):
        return [(("min",), self.min), (("max",), self.max)]

    def coordinates(self):
        return [abs(x) for x in (*self.min, *self.max)]

    def shape_problems(self, index, dim):
        valid_faces = [_face(a, s) for a in range(dim) for s in (-1, 1)]
        return [(("open", k), f"face {f} does not exist in {dim}D; expected one of: {', '.join(valid_faces)}", f)
                for k, f in enumerate(self.open) if f not in valid_faces]

    def periodic_problems(self, index, periodic, periodic_text):
        closed = [_face(a, s) for a in periodic for s in (-1, 1) if _face(a, s) not in self.open]
        if not closed:
            return []
        axes = ", ".join(sorted({f[1] for f in closed}, key=AXES.index))
        return [(("open",), f"a wall across a periodic axis: the box closes {', '.join(closed)} but {axes} is "
                 f"periodic (domain.periodic = {periodic_text}); add {', '.join(closed)} to walls.{index}.open, or "
                 f"make the axis non-periodic", list(self.open))]

    def _outside_faces(self, block, dim, tol):
        """(axis, side) of each closed face the fluid block reaches past."""
        out = []
        for a in range(dim):
            if _face(a, -1) not in self.open and block.min[a] < self.min[a] - tol:
                out.append((a, -1))
            if _face(a, 1) not in self.open and block.max[a] > self.max[a] + tol:
                out.append((a, 1))
        return out

    @classmethod
    def group_block_problems(cls, walls, block_index, block, dim, tol):
        """With box walls, the block lies inside one of them (open faces do not bound); touching a face
        is fine, reaching past it overlaps the wall."""
        from csph.case.loader import format_value

        j, b = block_index, block
        if not walls or any(not w._outside_faces(b, dim, tol) for _, w in walls):
            return []
        overlapping = [(i, w) for i, w in walls
                       if all(b.min[a] < w.max[a] - tol and b.max[a] > w.min[a] + tol for a in range(dim))]
        if not overlapping:
            holders = "; ".join(f"walls.{i} holds [{format_value(w.min)}, {format_value(w.max)}]" for i, w in walls)
            span = f"[{format_value(b.min)}, {format_value(b.max)}]"
            return [(("fluid_blocks", j), f"fluid outside its container: the block {span} is inside no box wall "
                     f"({holders}); move it inside a box or add a wall around it")]
        i, w = overlapping[0]
        out = []
        for a, side in w._outside_faces(b, dim, tol):
            key = "min" if side < 0 else "max"
            wall_at = w.min[a] if side < 0 else w.max[a]
            bound = ">=" if side < 0 else "<="
            reach = b.min[a] if side < 0 else b.max[a]
            out.append((("fluid_blocks", j, key), f"fluid overlapping wall walls.{i} (face {_face(a, side)} at "
                        f"{AXES[a]} = {wall_at:.15g}): the block {'starts' if side < 0 else 'ends'} at {AXES[a]} = "
                        f"{reach:.15g}, past the wall surface; set fluid_blocks.{j}.{key}.{a} {bound} {wall_at:.15g}",
                        b.min if side < 0 else b.max))
        return out

    def container_rank(self):
        return 0

    def container_bounds(self, dim):
        return self.min, self.max

    def open_to_air(self, periodic):
        return any(f[1] not in [AXES[a] for a in periodic] for f in self.open)

    def estimated_particles(self, dim, d0, layers):
        extent = [hi - lo + 2 * layers * d0 for lo, hi in zip(self.min, self.max)]
        if dim == 2:
            area = 2 * (extent[0] + extent[1])
        else:
            area = 2 * (extent[0] * extent[1] + extent[1] * extent[2] + extent[0] * extent[2])
        return area * layers / d0 ** (dim - 1)


class PlaneWall(WallEntry):
    """An axis-aligned plane wall; the fluid is on the side its normal points to."""

    type: Literal["plane"] = Field(description="'plane'.")
    point: Vector = Field(description="A point on the wall surface [m].")
    normal: Vector = Field(description="Unit normal along one axis, pointing into the fluid, e.g. [0, 1, 0].")

    @field_validator("normal")
    @classmethod
    def _axis_aligned(cls, v):
        nonzero = [x for x in v if x != 0]
        if len(nonzero) != 1 or abs(nonzero[0]) != 1:
            raise ValueError("normal must be a unit vector along one axis, like [0, 1, 0] or [-1, 0]")
        return v

    def vectors(self):
        return [(("point",), self.point), (("normal",), self.normal)]

    def coordinates(self):
        return [abs(x) for x in self.point]

    def periodic_problems(self, index, periodic, periodic_text):
        a = max(range(len(self.normal)), key=lambda k: abs(self.normal[k]))
        if a not in periodic:
            return []
        return [(("normal",), f"a wall across a periodic axis: the plane is normal to {AXES[a]}, which is periodic "
                 f"(domain.periodic = {periodic_text}); remove the wall or make {AXES[a]} non-periodic",
                 self.normal)]

    def fluid_block_problems(self, index, block_index, block, dim, tol):
        """The block must lie on the side the normal points to (touching the plane is fine)."""
        from csph.case.loader import format_value

        i, j, b = index, block_index, block
        a = max(range(len(self.normal)), key=lambda k: abs(self.normal[k]))
        s = 1 if self.normal[a] > 0 else -1
        p = self.point[a]
        near, far = (b.min[a], b.max[a]) if s > 0 else (b.max[a], b.min[a])
        side = f"{AXES[a]} {'>=' if s > 0 else '<='} {p:.15g}"
        key = "min" if s > 0 else "max"
        if s * (far - p) <= tol:
            span = f"[{format_value(b.min)}, {format_value(b.max)}]"
            return [(("fluid_blocks", j), f"fluid outside its container: the block {span} lies behind plane wall "
                     f"walls.{i}, whose fluid side is {side} (the side its normal {format_value(self.normal)} points "
                     f"to); move the block or flip the normal")]
        if s * (near - p) < -tol:
            return [(("fluid_blocks", j, key), f"fluid overlapping wall walls.{i} (plane {AXES[a]} = {p:.15g}): the "
                     f"block reaches {AXES[a]} = {near:.15g}, past the wall surface; the fluid side is {side}, so set "
                     f"fluid_blocks.{j}.{key}.{a} {'>=' if s > 0 else '<='} {p:.15g}", b.min if s > 0 else b.max)]
        return []

    def domain_bound(self, axis, lower, upper, domain, tol, dim):
        if abs(self.normal[axis]) != 1:
            return None
        return 1 if self.normal[axis] > 0 else -1


class CylinderWall(WallEntry):
    """A circular wall: a circle in 2D, a cylinder of any axis in 3D, holding the fluid inside it (a
    container) or keeping it outside (an obstacle). Its wall particles lie on concentric circles d0 apart
    (paper 3.5.1); fluid lattice points closer than d0/2 to it, or on its solid side, are left out."""

    type: Literal["cylinder"] = Field(description="'cylinder'.")
    centre: Vector = Field(
        description="2D: centre of the circle [m]. 3D: centre of the base disc, one end of the axis [m]."
    )
    radius: Float = Field(gt=0, description="Radius of the wall surface, the fluid-side face of the wall [m].")
    fluid: Literal["inside", "outside"] = Field(
        description="inside: a container, the wall particles lie outside the radius; outside: an obstacle "
        "(a solid rod or core), the wall particles fill a shell inside the radius."
    )
    axis: Vector | None = Field(
        None, description="3D only: direction from the base to the top, any direction (normalised) [-]; default [0, 0, 1]."
    )
    height: Float | None = Field(None, gt=0, description="3D only (required there): length along the axis [m].")
    open: list[Literal["base", "top"]] = Field(
        default_factory=list,
        description="3D container only: ends without an end wall, e.g. ['top'] for an open cup. An obstacle "
        "(fluid: outside) has no end walls: let it run from wall to wall, across a periodic axis, or above the fluid.",
    )

    def vectors(self):
        return [(("centre",), self.centre)] + ([(("axis",), self.axis)] if self.axis is not None else [])

    def coordinates(self):
        return [abs(x) + self.radius + (self.height or 0.0) for x in self.centre]

    def shape_problems(self, index, dim):
        out = []
        if dim == 2:
            for key in ("axis", "height"):
                if getattr(self, key) is not None:
                    out.append(((key,), f"a 2D cylinder wall is a circle and takes no {key}; remove "
                                f"walls.{index}.{key}", getattr(self, key)))
            if self.open:
                out.append((("open",), f"a 2D circle has no ends to open; remove walls.{index}.open", list(self.open)))
            return out
        if self.height is None:
            out.append(((), f"a 3D cylinder wall needs its length: add walls.{index}.height [m] (along "
                        f"walls.{index}.axis, default [0, 0, 1])"))
        if self.axis is not None and len(self.axis) == 3 and sum(x * x for x in self.axis) ** 0.5 == 0.0:
            out.append((("axis",), "the axis must be a non-zero vector, like [0, 0, 1]", self.axis))
        if self.fluid == "outside" and self.open:
            out.append((("open",), f"an obstacle (fluid: outside) has no end walls to open; remove walls.{index}.open",
                        list(self.open)))
        return out

    def container_rank(self):
        return 1 if self.fluid == "inside" else None

    def container_bounds(self, dim):
        # a block whose bounding box is the container's fills it (the lattice is cut to the circle)
        return cylinder_bounds(self, dim)

    def open_to_air(self, periodic):
        return bool(self.open)

    def estimated_particles(self, dim, d0, layers):
        rim = 2 * math.pi * (self.radius + layers * d0)
        if dim == 2:
            return rim * layers / d0
        ends = 2 * math.pi * (self.radius + layers * d0) ** 2
        return (rim * (self.height or 0.0) + ends) * layers / d0**2


class StlWall(WallEntry):
    """A mould (or an obstacle) from a closed triangulated surface, 3D only: an STL file, or any surface
    meshio reads. Its wall particles are built on the d0 lattice aligned with the surface's lower corner
    (csph.scene.stl); fluid blocks are cut to its fluid side."""

    type: Literal["stl"] = Field(description="'stl'.")
    file: str = Field(description="Path of the surface file, absolute or relative to the case file.")
    scale: Float = Field(1.0, gt=0, description="Factor from the file's units to metres, e.g. 0.001 for millimetres [-].")
    translate: Vector | None = Field(None, description="Shift applied after scaling [m]; default none.")
    fluid: Literal["inside", "outside"] = Field(
        "inside", description="inside: the surface encloses the cavity (a mould); outside: a solid obstacle."
    )

    def vectors(self):
        return [(("translate",), self.translate)] if self.translate is not None else []

    def coordinates(self):
        return [abs(x) for x in (self.translate or [])]

    def shape_problems(self, index, dim):
        if dim == 2:
            return [(("type",), "an STL mould is 3D: use dimension: 3, or box, plane and cylinder walls in 2D",
                     self.type)]
        return []


class WallMotion(Section):
    """A prescribed rigid translation: the wall moves at `velocity` from `start` to `end` and rests
    before and after. The velocity changes at once (an impulse); the wall pressure (eq. 35) leaves the
    wall's acceleration out, which is zero while it moves."""

    velocity: Vector = Field(description="Velocity of the wall while it moves [m/s], e.g. [0, 1.5] to lift a gate.")
    start: Float = Field(0.0, ge=0, description="Time the motion starts [s]; default 0.")
    end: Float | None = Field(None, gt=0, description="Time the motion ends [s]; default the end of the run.")

    @model_validator(mode="after")
    def _ordered(self):
        if self.end is not None and self.end <= self.start:
            raise ValueError(f"end must be after start (got start={self.start!r}, end={self.end!r})")
        return self


class BlockWall(WallEntry):
    """A solid axis-aligned block filled with wall particles, the fluid outside it: a gate, a plate, a
    piston or a step. Its particles fill [min, max] on the d0 lattice from min. A fluid block may touch
    it but not reach into it: fluid lattice points inside it or nearer than d0/2 to it are an error. It
    may move (`motion`)."""

    type: Literal["block"] = Field(description="'block'.")
    min: Vector = Field(description="Lower corner of the solid [m].")
    max: Vector = Field(
        description="Upper corner of the solid [m]. Each extent the fluid can reach from one side only must "
        "hold the wall layers (wall_particles.layers x d0)."
    )
    motion: WallMotion | None = Field(None, description="Prescribed translation; default none (the block stays).")

    @model_validator(mode="after")
    def _ordered(self):
        _check_corners(self.min, self.max)
        return self

    def vectors(self):
        out = [(("min",), self.min), (("max",), self.max)]
        if self.motion is not None:
            out.append((("motion", "velocity"), self.motion.velocity))
        return out

    def coordinates(self):
        return [abs(x) for x in (*self.min, *self.max)]

    def layer_problems(self, index, dim, layers, thickness, d0):
        out = []
        for a in range(dim):
            extent = self.max[a] - self.min[a]
            if extent < thickness * (1 - 1e-9):
                out.append((("max",), f"the block is {extent:.4g} m thick along {AXES[a]}, thinner than the {layers} "
                            f"wall layers ({thickness:.4g} m at d0 = {d0:.4g} m) that fill the kernel support of the "
                            f"fluid beside it; make walls.{index}.max.{a} at least walls.{index}.min.{a} + "
                            f"{thickness:.4g}", self.max))
        return out

    def estimated_particles(self, dim, d0, layers):
        return math.prod(hi - lo for lo, hi in zip(self.min, self.max)) / d0**dim

    def domain_bound(self, axis, lower, upper, domain, tol, dim):
        """A block spanning the domain across `axis` bounds it along `axis` like a plane (a sliding plate)."""
        a = axis
        if not all(self.min[b] <= lower[b] + tol and self.max[b] >= upper[b] - tol for b in range(dim) if b != a):
            return None
        if self.max[a] >= domain.max[a] - tol and self.min[a] > lower[a] + tol:
            upper[a] = min(upper[a], self.min[a])
            return -1
        if self.min[a] <= domain.min[a] + tol and self.max[a] < upper[a] - tol:
            lower[a] = max(lower[a], self.max[a])
            return 1
        return None


class SphereWall(WallEntry):
    """A solid sphere in the flow, 3D only, the fluid outside it: an obstacle, e.g. `{type: sphere,
    centre: [0.14, 0.04, 0.035], radius: 0.035}`. Its wall particles lie on concentric spherical shells
    inward from the surface, wall_particles.spacing_across x d0 apart, each shell on rings of latitude at
    most spacing_along_curved x d0 apart (csph.scene.walls.sphere); fluid lattice points closer than d0/2
    to it, or inside it, are left out."""

    type: Literal["sphere"] = Field(description="'sphere'.")
    centre: Vector = Field(description="Centre of the sphere [m].")
    radius: Float = Field(gt=0, description="Radius of the sphere's surface, the fluid-side face of the wall [m].")

    def vectors(self):
        return [(("centre",), self.centre)]

    def coordinates(self):
        return [abs(x) + self.radius for x in self.centre]

    def shape_problems(self, index, dim):
        if dim == 2:
            return [(("type",), "a sphere is 3D: in 2D use a cylinder wall (a circle) with fluid: outside", self.type)]
        return []

    def estimated_particles(self, dim, d0, layers):
        return 4 * math.pi * self.radius**2 * layers / d0**2


Wall = Annotated[Union[BoxWall, PlaneWall, CylinderWall, StlWall, BlockWall, SphereWall], Field(discriminator="type")]


class WallParticles(Section):
    """Virtual wall particles (paper 3.5.1)."""

    layers: Int | Literal["auto"] = Field(
        "auto",
        description="Layers of wall particles; the paper uses 2. 'auto' (default) uses enough layers to fill the kernel support of the first fluid layer.",
    )
    spacing_along_curved: Float = Field(
        1.0,
        gt=0,
        le=1,
        description=(
            "Largest spacing along each circle of a curved wall, in units of d0 [-]; the paper uses below 0.5. "
            "Each wall particle carries the volume of its share of the ring, so finer spacing only costs particles."
        ),
    )
    spacing_across: Float = Field(
        1.0,
        gt=0,
        le=1,
        description=(
            "Spacing between layers, in units of d0 [-]. The paper's 0.5 breaks the lattice symmetry of the "
            "kernel sums at the wall, which pushes fluid through the wall under load (docs/walls.md); 1.0 "
            "continues the fluid lattice into the wall."
        ),
    )
    hydrostatic_correction: bool = Field(
        False, description="Add rho_f g.(x_w - x_f) to the extrapolated wall pressure (Adami et al. 2012)."
    )
    treatment: Literal["paper", "mirror"] = Field(
        "paper",
        description=(
            "How a wall particle takes its values from the fluid. 'paper' (default): eq. (35), the Shepard "
            "average of the fluid within its support, with the ghost velocity 2 u_wall minus that average. "
            "'mirror': the fluid's values at the particle's mirror point across the wall surface, fitted by "
            "moving least squares with quadratic consistency: the ghost velocity continues the fluid's profile "
            "into the wall (the odd mirror 2 u_wall - u(mirror) with the stress form), the pressure continues "
            "linearly (hydrostatic at rest); a thin support, or fluid moving onto the wall, keeps eq. (35), "
            "counted in diagnostics.csv (mirror_linear_share, mirror_fallback_share). Served by every wall type (moving "
            "blocks too); docs/walls.md, 'Mirror walls'."
        ),
    )

    @field_validator("layers")
    @classmethod
    def _positive(cls, v):
        if v != "auto" and v < 1:
            raise ValueError("layers must be an integer of at least 1, or 'auto'")
        return v


class UniformVelocity(Section):
    """u = value everywhere in the block."""

    type: Literal["uniform"] = Field(description="'uniform'.")
    value: Vector = Field(description="Velocity [m/s].")


class LinearVelocity(Section):
    """u = value + gradient . (x - origin)."""

    type: Literal["linear"] = Field(description="'linear'.")
    gradient: list[Vector] = Field(
        description="Velocity gradient du_a/dx_b as rows a [1/s], one row per axis, e.g. [[0, 1], [0, 0]] for shear."
    )
    origin: Vector | None = Field(None, description="Point where u = value [m]; default the origin.")
    value: Vector | None = Field(None, description="Velocity at the origin [m/s]; default zero.")


class TaylorGreenVelocity(Section):
    """2D Taylor-Green vortex u = U sin(kx) cos(ky), v = -U cos(kx) sin(ky), k = 2 pi / L (domain length)."""

    type: Literal["taylor_green"] = Field(description="'taylor_green'.")
    amplitude: Float = Field(description="U [m/s].")


class RotationVelocity(Section):
    """Rigid rotation u = Omega x (x - centre), started with the centrifugal pressure rho0 |Omega|^2 r^2 / 2
    (r the distance from the rotation axis, zero pressure excess on the axis), so no acoustic wave starts."""

    type: Literal["rotation"] = Field(description="'rotation'.")
    angular_velocity: Float | list[Float] = Field(
        description="2D: Omega [rad/s], counter-clockwise positive. 3D: the vector Omega [rad/s]."
    )
    centre: Vector = Field(description="A point on the rotation axis [m].")


InitialVelocity = Annotated[
    Union[UniformVelocity, LinearVelocity, TaylorGreenVelocity, RotationVelocity], Field(discriminator="type")
]


class FluidBlock(Section):
    """A block of fluid particles on a lattice."""

    type: Literal["box", "ellipsoid", "cylinder"] = Field(
        "box",
        description="box: the lattice fills [min, max]; ellipsoid: only the lattice points inside the ellipse "
                    "(2D) or ellipsoid (3D) inscribed in [min, max] (a disc or sphere when the box is a square or "
                    "cube); cylinder: the disc (2D) or the cylinder along `axis` (3D) inscribed in [min, max], "
                    "whose cross-section must be a square, less a core of `inner_radius`.",
    )
    axis: Literal["x", "y", "z"] = Field("z", description="cylinder in 3D: the axis it runs along.")
    inner_radius: Float = Field(
        0.0, ge=0, description="cylinder: radius of an empty core, for an annulus (a ring) of fluid [m]; default none."
    )
    lattice: Literal["cartesian", "rings"] = Field(
        "cartesian",
        description="cartesian: particles on the square (cubic) lattice of spacing d0; rings (cylinder only): on "
        "concentric circles about the axis, d0 apart across and about d0 along, the outermost d0/2 inside the "
        "radius, each particle carrying its share of the ring's area, which fits a circular container without "
        "the staircase of a square lattice (paper 4.1, spin-down).",
    )
    min: Vector = Field(description="Lower corner [m] (of the bounding box for an ellipsoid).")
    max: Vector = Field(description="Upper corner [m] (of the bounding box for an ellipsoid).")
    velocity: InitialVelocity | None = Field(None, description="Initial velocity field; default at rest.")
    drop_pressure: bool = Field(
        False,
        description=(
            "ellipsoid with a linear velocity u_i = A_i (x_i - c_i) (diagonal gradient, trace 0, origin at the "
            "centre c): start with the pressure that keeps that field an exact solution of the free drop, "
            "p = rho0 Lam / 2 (1 - sum_i (x_i - c_i)^2 / a_i^2), Lam = sum A_i^2 / sum a_i^-2 (Monaghan 1994), "
            "which vanishes on the surface."
        ),
    )
    hydrostatic: bool = Field(
        False,
        description="Start at rest in hydrostatic balance: the density of each depth below `surface` that carries "
                    "the weight of the fluid above it, dp/d(depth) = rho |g| with the equation of state (about "
                    "rho0 |g| depth in pressure, more by the fraction |g| depth / (2 c^2)).",
    )
    surface: Float | None = Field(
        None, description="Free-surface height for the hydrostatic start [m]; default the top of the cells the block's "
                    "lattice fills (the block's top when its height is a whole number of spacings)."
    )

    @model_validator(mode="after")
    def _ordered(self):
        _check_corners(self.min, self.max)
        return self


class InletPerturbation(Section):
    """A seeded lateral kick to the inflow, to break the symmetry an instability needs (a jet that should
    buckle and coil does not in a run symmetric about its axis): each layer that leaves the exit gets one
    lateral velocity, the same for all its particles, drawn uniformly from the disc (in 2D the segment)
    of radius `amplitude` times the inlet speed in the exit plane, from a generator seeded by `seed` and
    the layer's number, so a run, its restart and its MPI twin get the same kicks."""

    amplitude: Float = Field(gt=0, le=0.5, description="Largest lateral speed over the inlet speed [-], e.g. 0.01.")
    seed: Int = Field(0, ge=0, description="Seed of the kicks' generator [-]; default 0.")


class Inlet(Section):
    """A nozzle or gate that injects fluid for as long as it is open (paper 3.5.2). Behind its exit plane
    sits a reservoir of inlet particles, several layers deep, moving at the inlet velocity and acting as
    neighbours of the fluid near the exit (pressure from the fluid, their own velocity); a layer that
    crosses the exit plane becomes fluid and a new layer is added at the back, so the inflow never runs
    dry. Each particle carries its share of the exit area times d0, so the injected volume is U A t."""

    shape: Literal["circle", "rectangle"] = Field(
        "circle",
        description="circle: a round nozzle of `diameter` (in 2D a slot of that width); rectangle: a gate of "
        "`size` (3D only).",
    )
    centre: Vector = Field(
        description="Centre of the exit plane [m]. It must lie in the container the walls enclose or on its "
                    "surface (an open face, or a wall, where the inlet cuts its opening), not in a solid."
    )
    direction: Vector = Field(description="Direction of the inflow, normal to the exit plane, e.g. [0, 0, -1] "
                                          "(normalised) [-]; it must point into the container, not out of it "
                                          "nor along the surface the exit lies on.")
    diameter: Float | None = Field(None, gt=0, description="circle: nozzle diameter (2D: slot width) [m].")
    size: list[Float] | None = Field(
        None, min_length=2, max_length=2,
        description="rectangle: extents [a, b] of the gate along `orientation` and along direction x "
                    "orientation [m].",
    )
    orientation: Vector | None = Field(
        None, description="rectangle: an in-plane axis for size[0], normal to `direction` [-]; default the "
                          "coordinate axis most normal to it.",
    )
    velocity: Float | None = Field(
        None, gt=0, le=SPEED_MAX, description="Inflow speed U [m/s], at most 1e5; give this or flow_rate."
    )
    flow_rate: Float | None = Field(
        None, gt=0, description="Volume flow rate Q [m^3/s; in 2D m^2/s]; the speed is Q / A.")
    profile: list[list[Float]] | None = Field(
        None,
        description="A time profile [[t0, f0], [t1, f1], ...] [s, -] that multiplies the speed, linear between "
                    "points and constant beyond them, e.g. [[0, 0], [0.01, 1]] for a 10 ms ramp; default 1.",
    )
    start: Float = Field(0.0, ge=0, description="Time the inlet opens [s].")
    stop: Float | None = Field(None, gt=0, description="Time it closes [s]; default never.")
    layers: Int | Literal["auto"] = Field(
        "auto", description="Reservoir depth in layers of d0; 'auto' covers the kernel support, ceil(2h / d0) + 1.",
    )
    perturbation: InletPerturbation | None = Field(
        None, description="A seeded lateral kick per released layer (breaks the symmetry of a jet); default none."
    )

    @model_validator(mode="after")
    def _shape_and_rate(self):
        if self.shape == "circle" and self.diameter is None:
            raise ValueError("a circle inlet needs its diameter [m]")
        if self.shape == "rectangle" and self.size is None:
            raise ValueError("a rectangle inlet needs its size [a, b] [m]")
        if (self.velocity is None) == (self.flow_rate is None):
            raise ValueError("give exactly one of velocity [m/s] and flow_rate [m^3/s]")
        if self.profile is not None:
            times = [p[0] for p in self.profile]
            if any(len(p) != 2 for p in self.profile) or times != sorted(times) or len(set(times)) != len(times):
                raise ValueError("profile must be [[time, factor], ...] pairs with increasing times")
            if any(p[1] < 0 for p in self.profile):
                raise ValueError("profile factors must not be negative (an inlet does not suck)")
        if self.stop is not None and self.stop <= self.start:
            raise ValueError(f"stop ({self.stop}) must be after start ({self.start})")
        if self.layers != "auto" and self.layers < 1:
            raise ValueError("layers must be an integer of at least 1, or 'auto'")
        return self


class Output(Section):
    """What the run writes."""

    every: Float = Field(gt=0, description="Interval between snapshots [s].")
    diagnostics_every: Float | None = Field(
        None, gt=0, description="Interval between rows of diagnostics.csv [s]; default the snapshot interval."
    )
    checkpoint_every: Float | None = Field(
        None, gt=0, description="Interval of simulated time between checkpoints [s]; default none but the one at "
                                "the end of the run. `csph restart RUN` continues from the latest."
    )
    checkpoint_wall_every: Float | None = Field(
        None, gt=0, description="Interval of wall-clock time between checkpoints [s], e.g. 3600; default none."
    )
    checkpoints_kept: Int = Field(2, ge=1, description="How many of the latest checkpoints to keep [-].")


class Guard(Section):
    """Blow-up checks made after every step (docs/restart.md). Non-finite values, particles leaving the
    simulation region and, with polymer stress, a conformation that is no longer positive definite always
    stop the run; the two thresholds below can be moved or switched off. A tripped check writes a crash
    snapshot, keeps the checkpoints and ends the run with exit code 3."""

    density_error: Float | None = Field(
        0.1, gt=0, description="Largest |rho - rho0| / rho0 of a fluid particle before the run stops [-]; "
                               "weakly compressible SPH is meant to stay near 0.01; null: no check."
    )
    mach: Float | None = Field(
        1.0, gt=0, description="Largest fluid speed as a multiple of the sound speed c0 before the run stops [-]; "
                               "null: no check."
    )
    density_warning: Float | None = Field(
        0.03, gt=0, description="Density error |rho - rho0| / rho0 above which the run warns, once, in run.log "
                                "and on stderr, and goes on [-]: beyond it the flow is more compressible than "
                                "weakly compressible SPH intends; null: no warning."
    )


class Reference(Section):
    """Scales for Reynolds and Mach numbers; derived from the case when omitted."""

    velocity: Float | None = Field(
        None,
        gt=0,
        description="Reference velocity U [m/s]; default the larger of the largest initial speed and "
        "sqrt(2 |g| H), H the tallest fluid block along the body force.",
    )
    length: Float | None = Field(
        None, gt=0, description="Reference length L [m]; default the smallest extent of the largest fluid block."
    )


class Case(Section):
    """A csph case."""

    name: str = Field(description="Case name, a plain file name; the default output folder is runs/<name>.")
    description: str | None = Field(None, description="Free text.")
    dimension: Literal[2, 3] = Field(description="Number of space dimensions, 2 or 3; every vector has this many entries.")
    particles: Particles = Field(description="Particle spacing and smoothing length.")
    fluid: FluidSection = Field(
        description="The fluid's material; `model` picks the constitutive model (default newtonian), docs/models.md."
    )
    equation_of_state: EquationOfState = Field(description="Pressure law.")
    scheme: Scheme = Field(default_factory=Scheme, description="Discretisation choices.")
    time: Time = Field(description="End time and time step control.")
    body_force: Vector | None = Field(
        None, description="Body force per unit mass, e.g. gravity [0, 0, -9.81] [m/s^2]; default none. Its "
                          "magnitude is at most 1e5 (10,000 g).",
    )
    domain: Domain | None = Field(
        None, description="Computational box; needed for periodic axes. Every fluid block must lie inside it."
    )
    walls: list[Wall] = Field(
        default_factory=list,
        description="Walls; each entry has a type: box, plane, cylinder, stl, block (a solid that may move) or "
                    "sphere (a solid sphere in the flow).",
    )
    wall_particles: WallParticles = Field(default_factory=WallParticles, description="How walls are discretised.")
    fluid_blocks: list[FluidBlock] = Field(
        default_factory=list,
        description="Where the fluid starts: boxes, ellipsoids or cylinders inside the walls and the domain; "
                    "none when inlets bring all of it.",
    )
    inlets: list[Inlet] = Field(default_factory=list, description="Nozzles and gates that inject fluid.")
    output: Output = Field(description="What the run writes and how often.")
    reference: Reference = Field(default_factory=Reference, description="Scales for Re and Mach.")
    guard: Guard = Field(default_factory=Guard, description="Blow-up checks made after every step.")

    @field_validator("body_force")
    @classmethod
    def _physical_body_force(cls, v):
        if v is not None:
            magnitude = sum(x * x for x in v) ** 0.5
            if not magnitude <= BODY_FORCE_MAX:
                raise ValueError(
                    f"the body force's magnitude {magnitude:.3g} m/s^2 is outside the physical range 0 to "
                    f"{BODY_FORCE_MAX:g} m/s^2 (10,000 g); give it in m/s^2, e.g. [0, -9.81] for gravity"
                )
        return v

    @field_validator("name")
    @classmethod
    def _safe_name(cls, v):
        if not v or any(c in v for c in "/\\\0") or v.startswith("."):
            raise ValueError("name must be a plain file name: not empty, no slashes, not starting with a dot")
        return v


def json_schema() -> dict:
    """JSON schema of a case file, for editors (what `csph schema` prints)."""
    schema = Case.model_json_schema()
    schema["title"] = "csph case"
    return schema
