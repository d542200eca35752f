"""One frozen description of the numerical method of a run, derived from the validated case.

It is what the kernels are specialised on: everything here is fixed for the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from csph.case.checks import has_free_surface
from csph.case.derived import damped_limit_scale
from csph.case.schema import Case
from csph.physics.eos import EOS_CODES
from csph.physics.rheology import MODEL_CODES, XPP, mode_parameters
from csph.sph.correction import GRADIENT_CODES
from csph.sph.passes import DIFFUSION_CODES
from csph.sph.search import SKIN_FRACTION


@dataclass(frozen=True)
class Options:
    dim: int
    spacing: float
    h: float
    rest_density: float
    kinematic_viscosity: float  # total nu0 (solvent and polymer): the viscous step limit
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
    polymer_model: int  # 0 Newtonian, else rheology.OLDROYD_B or rheology.XPP
    mode_parameters: np.ndarray | None  # (modes, 5) rows (G0, lambda0b, r, nu, alpha)
    float32: bool  # scheme.precision: single-precision fields (positions stay double)
    log_conformation: bool  # advance psi = log(I + tau/G0) instead of tau (csph.physics.log_conformation)
    shifting_coefficient: float  # 0 when shifting is off
    shifting_anticlumping: float
    shifting_max: float  # [m]
    shifting_surface_divergence: float  # below it a particle counts as at a free surface and is not shifted
    shifting_corrects_fields: bool  # Taylor-correct velocity, density and polymer stress to the shifted position
    integrator: str = "predictor_corrector"  # time.integrator

    @property
    def damped_limit_scale(self) -> float:
        """Scale of the limits set by damped modes (viscous diffusion, polymer relaxation): the integrator's
        stability bound on the negative real axis, over the predictor-corrector's (which the factors of
        eq. 34 were set for): 1/3 for the extrapolated midpoint (csph.case.derived)."""
        return damped_limit_scale(self.integrator)

    @property
    def support(self) -> float:
        return 2.0 * self.h

    def relaxation_limit(self) -> float | None:
        """0.25 of the shortest polymer relaxation time (lambda0s = r lambda0b for XPP): the stress
        update is explicit, so a step must resolve the fastest relaxation."""
        if not self.polymer_model:
            return None
        p = self.mode_parameters
        times = p[:, 1] * (p[:, 2] if self.polymer_model == XPP else 1.0)
        return 0.25 * self.damped_limit_scale * float(times.min())

    @property
    def viscoelastic(self) -> bool:
        return self.polymer_model != 0

    @property
    def body_force_array(self) -> np.ndarray:
        return np.asarray(self.body_force, dtype=np.float64)

    def static_step_limits(self) -> dict[str, float]:
        """Time-step limits known before the run (paper eq. 34 plus the body-force limit)."""
        limits = {
            "acoustic": self.acoustic_factor * self.h / self.sound_speed,
            "viscous": self.damped_limit_scale * self.viscous_factor * self.h**2 / self.kinematic_viscosity,
        }
        relaxation = self.relaxation_limit()
        if relaxation is not None:
            limits["relaxation"] = relaxation
        g = float(np.linalg.norm(self.body_force_array))
        if g > 0:
            limits["force"] = self.force_factor * math.sqrt(self.h / g)
        return limits


def shifting_detects_surfaces(case: Case) -> bool:
    """Whether particle shifting leaves particles with a truncated support unshifted, as at a free surface
    (scheme.particle_shifting.free_surface; auto: where the case has a free surface)."""
    mode = case.scheme.particle_shifting.free_surface
    return mode == "divergence" or (mode == "auto" and has_free_surface(case))


def options_from_case(case: Case) -> Options:
    d0 = case.particles.spacing
    h = case.particles.smoothing_ratio * d0
    eos = case.equation_of_state
    sch = case.scheme
    body = case.body_force if case.body_force is not None else [0.0] * case.dimension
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
    )
