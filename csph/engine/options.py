"""One frozen description of the numerical method of a run, derived from the validated case.

It is what the kernels are specialised on: everything here is fixed for the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from csph.case.checks import holds_fluid_volume, shifting_detects_surfaces
from csph.case.derived import (
    elastic_limit,
    mode_parameters,
    relaxation_limit,
    solvent_kinematic_viscosity,
    viscous_limit,
)
from csph.case.schema import Case
from csph.physics.eos import EOS_CODES
from csph.physics.models import MODEL_CODES
from csph.sph.correction import GRADIENT_CODES
from csph.sph.passes import DIFFUSION_CODES
from csph.sph.search import SKIN_FRACTION


@dataclass(frozen=True)
class Options:
    dim: int
    spacing: float
    h: float
    rest_density: float
    kinematic_viscosity: float  # total nu0 (solvent and polymer)
    dynamic_viscosity: float  # the solvent's: rho0 nu0 for Newtonian, beta0 rho0 nu0 for viscoelastic
    eos_form: int
    sound_speed: float
    background_pressure: float
    tait_exponent: float
    diffusion_form: int
    diffusion_coefficient: float
    viscous_form: str
    av_coefficient: float
    av_alpha: float
    av_beta: float
    body_force: tuple
    hydrostatic_wall: bool
    mirror_walls: bool  # wall_particles.treatment: mirror (csph.sph.mirror_walls)
    fixed_step: float | None
    acoustic_factor: float
    viscous_factor: float
    force_factor: float
    end_time: float
    max_steps: int | None
    skin: float
    gradient_mode: int  # csph.sph.correction.GRADIENT_*
    csph_completeness: float
    csph_walls_are_boundary: bool
    csph_conditioning: float
    polymer_model: int  # 0 Newtonian, else the model's code (csph.physics.models)
    mode_parameters: np.ndarray | None  # (modes, 5) rows (G0, lambda, the model's parameters)
    float32: bool  # scheme.precision: single-precision fields (positions stay double)
    log_conformation: bool  # advance psi = log(I + tau/G0) instead of tau (csph.physics.log_conformation)
    shifting_coefficient: float  # 0 when shifting is off
    shifting_anticlumping: float
    shifting_max: float  # [m]
    shifting_surface_divergence: float  # below it a particle counts as at a free surface and is not shifted
    shifting_corrects_fields: bool  # Taylor-correct velocity, density and polymer stress to the shifted position
    integrator: str = "predictor_corrector"  # time.integrator
    viscous_limit: float = math.inf  # [s] (csph.case.derived.viscous_limit)
    relaxation_limit: float | None = None  # [s]; None for Newtonian (csph.case.derived.relaxation_limit)
    elastic_limit: float | None = None  # [s]; None for Newtonian (csph.case.derived.elastic_limit)
    # time.viscosity: implicit, with a solvent viscosity to solve for (csph.engine.viscous_solve)
    implicit_viscosity: bool = False
    viscous_tolerance: float = 1e-6
    viscous_max_iterations: int = 300
    # scheme.fluid_volume held: each step scales the fluid's densities to keep sum m / rho (csph.engine.integrator)
    hold_fluid_volume: bool = False

    @property
    def support(self) -> float:
        return 2.0 * self.h

    @property
    def viscoelastic(self) -> bool:
        return self.polymer_model != 0

    @property
    def body_force_array(self) -> np.ndarray:
        return np.asarray(self.body_force, dtype=np.float64)


def options_from_case(case: Case) -> Options:
    d0 = case.particles.spacing
    h = case.particles.smoothing_ratio * d0
    eos = case.equation_of_state
    sch = case.scheme
    body = case.body_force if case.body_force is not None else [0.0] * case.dimension
    # with no solvent viscosity there is nothing to solve (csph validate warns), and the run is explicit
    implicit = case.time.viscosity == "implicit" and solvent_kinematic_viscosity(case.fluid) > 0.0
    return Options(
        dim=case.dimension,
        spacing=d0,
        h=h,
        rest_density=case.fluid.density,
        kinematic_viscosity=case.fluid.kinematic_viscosity,
        dynamic_viscosity=case.fluid.density * case.fluid.kinematic_viscosity
        * (1.0 if case.fluid.model == "newtonian" else case.fluid.solvent_ratio),
        eos_form=EOS_CODES[eos.form],
        sound_speed=eos.sound_speed,
        background_pressure=eos.background_pressure,
        tait_exponent=eos.tait_exponent,
        diffusion_form=DIFFUSION_CODES[sch.density_diffusion.form],
        diffusion_coefficient=sch.density_diffusion.coefficient,
        viscous_form=sch.viscous_form,
        av_coefficient=sch.artificial_viscosity.coefficient,
        av_alpha=sch.artificial_viscosity.alpha,
        av_beta=sch.artificial_viscosity.beta,
        body_force=tuple(float(x) for x in body),
        hydrostatic_wall=case.wall_particles.hydrostatic_correction,
        mirror_walls=case.wall_particles.treatment == "mirror",
        fixed_step=case.time.step,
        acoustic_factor=case.time.acoustic_factor,
        viscous_factor=case.time.viscous_factor,
        force_factor=case.time.force_factor,
        end_time=case.time.end,
        max_steps=case.time.max_steps,
        skin=SKIN_FRACTION * 2.0 * h,
        gradient_mode=GRADIENT_CODES[sch.gradient],
        csph_completeness=sch.csph.completeness,
        csph_walls_are_boundary=sch.csph.walls_are_boundary,
        csph_conditioning=sch.csph.conditioning,
        polymer_model=MODEL_CODES.get(case.fluid.model, 0),
        mode_parameters=None if case.fluid.model == "newtonian" else mode_parameters(case.fluid),
        float32=sch.precision == "float32",
        log_conformation=case.fluid.model != "newtonian" and sch.polymer_stress_form == "log_conformation",
        shifting_coefficient=sch.particle_shifting.coefficient if sch.particle_shifting.form == "fickian" else 0.0,
        shifting_anticlumping=sch.particle_shifting.anticlumping,
        shifting_max=sch.particle_shifting.max_per_step * d0,
        shifting_surface_divergence=case.dimension - 0.5 if shifting_detects_surfaces(case) else -math.inf,
        shifting_corrects_fields=sch.particle_shifting.form == "fickian" and sch.particle_shifting.correct_fields,
        integrator=case.time.integrator,
        viscous_limit=viscous_limit(case.time.viscous_factor, h, solvent_kinematic_viscosity(case.fluid),
                                    case.time.integrator),
        relaxation_limit=relaxation_limit(case.fluid, case.time.integrator),
        elastic_limit=elastic_limit(case.fluid, case.time.viscous_factor, h, case.time.integrator, implicit),
        implicit_viscosity=implicit,
        viscous_tolerance=case.time.viscous_tolerance,
        viscous_max_iterations=case.time.viscous_max_iterations,
        hold_fluid_volume=holds_fluid_volume(case),
    )
