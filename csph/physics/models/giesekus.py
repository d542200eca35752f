"""The Giesekus fluid (Giesekus 1982; Bird, Armstrong & Hassager 1987, sec. 7.3): the upper-convected
Maxwell mode with a quadratic, anisotropic drag,

    tau + lambda tau^del + (alpha lambda / eta_p) tau.tau = 2 eta_p D,   eta_p = G0 lambda,

so the relaxation part of the stress rate is R(tau) = -tau/lambda - (alpha / (lambda G0)) tau.tau and, in
conformation form (c = I + tau/G0), lambda c^del + (c - I) + alpha (c - I)^2 = 0. The mobility alpha is
between 0 (Oldroyd-B) and 1/2: it thins the fluid in shear (eta falls as 1/Wi at high rates for alpha
near 1/2), gives a second normal-stress difference Psi2 = -alpha Psi1 / 2 at low rates and bounds the
extensional viscosity.

Parameter row: (G0, lambda, alpha, 0, 0).
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from csph.physics.models.base import P_MODULUS, P_RELAXATION, Float, PolymerMode, ViscoelasticFluid, moduli, \
    padded, viscoelastic_summary

NAME = "giesekus"
CODE = 3
TITLE = "Giesekus"
A_TITLE = "a Giesekus"
# a shear flow has a normal stress across it (tau_yy, a second normal-stress difference), which a pressure
# that does not depend on the density (the quadratic equation of state) cannot balance (csph.case.checks)
NORMAL_STRESS_ACROSS_SHEAR = True
P_MOBILITY = 2  # this model's column of a parameter row


class Mode(PolymerMode):
    """One Giesekus mode: relaxation time, share (or modulus) and mobility."""

    MODEL_NAME: ClassVar[str] = NAME
    MODEL_TITLE: ClassVar[str] = TITLE

    mobility: Float = Field(
        ge=0, le=0.5,
        description="Mobility alpha [-], 0 to 0.5: the weight of the quadratic drag (alpha lambda / eta_p) "
                    "tau.tau; 0 is Oldroyd-B, 0.5 the strongest shear thinning the model allows.",
    )


class Fluid(ViscoelasticFluid):
    """The fluid's material: a Giesekus fluid."""

    model: Literal["giesekus"] = Field(description="Constitutive model: giesekus (docs/models.md).")
    modes: list[Mode] = Field(min_length=1, description="The polymer modes, one or more.")


def parameter_rows(fluid) -> list[tuple]:
    """One row (G0, lambda, alpha, 0, 0) per mode."""
    return [padded((g0, m.relaxation_time, m.mobility)) for g0, m in zip(moduli(fluid), fluid.modes)]


def fastest_relaxation(row) -> float:
    """The mode's shortest relaxation time [s]: lambda (the drag only shortens the stress's decay at large
    stress, where the step limit of the flow binds)."""
    return row[P_RELAXATION]


def mode_text(row, fmt) -> str:
    return f"G0 {fmt(row[P_MODULUS])} Pa, lambda {fmt(row[P_RELAXATION])} s, alpha {fmt(row[P_MOBILITY])}"


def summary(fluid, fmt) -> str:
    """The fluid line of the case summary."""
    return viscoelastic_summary(fluid, parameter_rows(fluid), mode_text, fmt)


# --- the relaxation terms (plain arithmetic; csph.physics.models.kernels compiles them) ---------------------

def stress_relaxation(xx, yy, zz, xy, xz, yz, params):
    """R(tau) = -tau/lambda - (alpha/(lambda G0)) tau.tau, as (xx, yy, zz, xy, xz, yz)."""
    lam = params[P_RELAXATION]
    k = 1.0 / lam
    a = params[P_MOBILITY] / (lam * params[P_MODULUS])
    return (-k * xx - a * (xx * xx + xy * xy + xz * xz),
            -k * yy - a * (xy * xy + yy * yy + yz * yz),
            -k * zz - a * (xz * xz + yz * yz + zz * zz),
            -k * xy - a * (xx * xy + xy * yy + xz * yz),
            -k * xz - a * (xx * xz + xy * yz + xz * zz),
            -k * yz - a * (xy * xz + yy * yz + yz * zz))


def conformation_relaxation(l0, l1, l2, params):
    """R_i / (G0 l_i) on the conformation's eigenvalues l_i: -((l_i - 1) + alpha (l_i - 1)^2) / (lambda l_i)."""
    lam = params[P_RELAXATION]
    alpha = params[P_MOBILITY]
    c0 = l0 - 1.0
    c1 = l1 - 1.0
    c2 = l2 - 1.0
    return (-(c0 + alpha * c0 * c0) / (lam * l0),
            -(c1 + alpha * c1 * c1) / (lam * l1),
            -(c2 + alpha * c2 * c2) / (lam * l2))
