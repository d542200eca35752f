"""The compile-time options of a run's pair loops: one frozen object, the only key of the kernel factories.

`LoopOptions` holds what changes the work of a pair loop (dimension, periodicity, gradient scheme,
diffusion form, artificial viscosity, the solvent's viscous form, polymer stress). The engine builds it
once from the validated case (csph.engine.system.loop_options); each factory of csph.sph reads the
fields it needs and compiles one kernel per distinct combination of those, with the options as
closure constants, so numba folds every branch on them (and caches each variant on disk).
"""

from __future__ import annotations

from typing import NamedTuple

DIFFUSION_NONE = 0
DIFFUSION_MOLTENI = 1
DIFFUSION_DELTA = 2
DIFFUSION_CODES = {"none": DIFFUSION_NONE, "molteni_colagrossi": DIFFUSION_MOLTENI, "delta_sph": DIFFUSION_DELTA}

# the solvent's viscous form in the pair loops (scheme.viscous_form, or none for an inviscid run)
VISCOSITY_NONE = 0
VISCOSITY_MORRIS = 1  # Morris et al.'s Laplacian in the momentum loop
VISCOSITY_STRESS = 2  # eta (L + L^T) in the extra stress (paper eq. 17): the gradient comes first
VISCOSITY_SPLIT = 3  # Morris's Laplacian plus div(eta L^T) in the stress form
VISCOUS_FORMS = {"morris": VISCOSITY_MORRIS, "stress": VISCOSITY_STRESS, "split": VISCOSITY_SPLIT}


class LoopOptions(NamedTuple):
    """What the compiled pair loops of a run are specialised on."""

    dim: int
    periodic: bool = False  # some axis is periodic
    corrected_gradient: bool = False  # KGC or CSPH (csph.sph.correction)
    diffusion_form: int = DIFFUSION_NONE
    artificial_viscosity: bool = False
    viscosity: int = VISCOSITY_NONE
    polymer: bool = False  # viscoelastic: polymer stress in the momentum, its rate needs the velocity gradient

    def check(self) -> LoopOptions:
        """The options, or ValueError for a combination no loop is written for."""
        if self.dim not in (2, 3):
            raise ValueError(f"dimension must be 2 or 3, not {self.dim}")
        if self.diffusion_form not in (DIFFUSION_NONE, DIFFUSION_MOLTENI, DIFFUSION_DELTA):
            raise ValueError(f"unknown density diffusion form {self.diffusion_form}")
        if self.viscosity not in (VISCOSITY_NONE, VISCOSITY_MORRIS, VISCOSITY_STRESS, VISCOSITY_SPLIT):
            raise ValueError(f"unknown viscous form {self.viscosity}")
        return self

    @property
    def fused(self) -> bool:
        """Whether one loop gives every rate: the momentum then reads only the state at the start of the
        evaluation (no solvent stress from this evaluation's velocity gradient)."""
        return self.viscosity not in (VISCOSITY_STRESS, VISCOSITY_SPLIT)

