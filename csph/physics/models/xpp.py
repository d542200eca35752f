"""The eXtended Pom-Pom fluid (Verbeeten, Peters & Baaijens 2001; paper eqs. 18-20, docs/models.md):

    tau^del + (f/lambda0b) tau + (G0/lambda0b)(f - 1) I + (alpha/(lambda0b G0)) tau.tau = 2 G0 D,
    f = (2/r) exp(nu (Lam - 1)) (1 - 1/Lam) + (1/Lam^2) (1 - alpha tr(tau.tau) / (3 G0^2)),
    Lam = sqrt(1 + |tr tau| / (3 G0)),  r = lambda0s / lambda0b,  nu = 2 / q.

(Eq. 19 as printed squares the 3; the form above is the model's.) The isotropic term drives tau_zz even in
plane flow, which is why 2D storage keeps it.

Parameter row: (G0, lambda0b, r, nu, alpha).
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

from pydantic import Field

from csph.physics.models.base import P_MODULUS, P_RELAXATION, Float, PolymerMode, ViscoelasticFluid, moduli, \
    padded, viscoelastic_summary

NAME = "xpp"
CODE = 2
TITLE = "XPP"
A_TITLE = "an XPP"
# a shear flow has a normal stress across it (tau_yy, a second normal-stress difference), which a pressure
# that does not depend on the density (the quadratic equation of state) cannot balance (csph.case.checks)
NORMAL_STRESS_ACROSS_SHEAR = True

# q arms at each end of the pom-pom backbone (docs/models.md)
ARMS_RANGE = (1.0, 100.0)
P_RATIO, P_NU, P_ALPHA = 2, 3, 4  # this model's columns of a parameter row


class Mode(PolymerMode):
    """One XPP mode: backbone relaxation time, share (or modulus), stretch ratio, arms and anisotropy."""

    MODEL_NAME: ClassVar[str] = NAME
    MODEL_TITLE: ClassVar[str] = TITLE

    relaxation_time: Float = Field(gt=0, description="Backbone (orientation) relaxation time lambda0b [s].")
    stretch_ratio: Float = Field(
        gt=0, le=1, description="r = lambda0s / lambda0b, stretch over orientation relaxation time [-]."
    )
    arms: Float = Field(
        ge=ARMS_RANGE[0], le=ARMS_RANGE[1],
        description="Number of arms q at each end of the pom-pom molecule's backbone [-], 1 to 100; "
                    "nu = 2/q. q = 1 is a linear chain; fewer than one arm has no meaning (nu above 2, a "
                    "branch-point withdrawal exp(nu (Lam - 1)) steeper than any molecule's); above 100 (nu below "
                    "0.02) the withdrawal hardly bounds the backbone stretch, and no branched melt the model "
                    "describes has that many arms per branch point (docs/models.md).",
    )
    anisotropy: Float = Field(
        ge=0, le=1, description="Anisotropy parameter alpha [-] (0 <= alpha <= 1; typically 0.1 to 0.3)."
    )


class Fluid(ViscoelasticFluid):
    """The fluid's material: an XPP (eXtended Pom-Pom) fluid."""

    model: Literal["xpp"] = Field(description="Constitutive model: xpp (docs/models.md).")
    modes: list[Mode] = Field(min_length=1, description="The polymer modes, one or more.")


def parameter_rows(fluid) -> list[tuple]:
    """One row (G0, lambda0b, r, nu = 2/q, alpha) per mode."""
    return [padded((g0, m.relaxation_time, m.stretch_ratio, 2.0 / m.arms, m.anisotropy))
            for g0, m in zip(moduli(fluid), fluid.modes)]


def fastest_relaxation(row) -> float:
    """The mode's shortest relaxation time [s]: the stretch time lambda0s = r lambda0b."""
    return row[P_RELAXATION] * row[P_RATIO]


def mode_text(row, fmt) -> str:
    return (f"G0 {fmt(row[P_MODULUS])} Pa, lambda0b {fmt(row[P_RELAXATION])} s, r {fmt(row[P_RATIO])}, "
            f"q {fmt(2 / row[P_NU])}, alpha {fmt(row[P_ALPHA])}")


def summary(fluid, fmt) -> str:
    """The fluid line of the case summary."""
    return viscoelastic_summary(fluid, parameter_rows(fluid), mode_text, fmt)


# --- the relaxation terms (plain arithmetic; csph.physics.models.kernels compiles them) ---------------------

def stress_relaxation(xx, yy, zz, xy, xz, yz, params):
    """R(tau) = -(f/lambda0b) tau - (G0/lambda0b)(f - 1) I - (alpha/(lambda0b G0)) tau.tau, as
    (xx, yy, zz, xy, xz, yz)."""
    modulus = params[P_MODULUS]
    lam = params[P_RELAXATION]
    alpha = params[P_ALPHA]
    trace = xx + yy + zz
    lam_b = math.sqrt(1.0 + abs(trace) / (3.0 * modulus))  # backbone stretch Lam
    tau_tau = xx * xx + yy * yy + zz * zz + 2.0 * (xy * xy + xz * xz + yz * yz)  # tr(tau . tau)
    f = (2.0 / params[P_RATIO]) * math.exp(params[P_NU] * (lam_b - 1.0)) * (1.0 - 1.0 / lam_b) \
        + (1.0 - alpha * tau_tau / (3.0 * modulus * modulus)) / (lam_b * lam_b)
    k = f / lam
    iso = modulus / lam * (f - 1.0)
    a = alpha / (lam * modulus)
    # (tau . tau) components
    tt_xx = xx * xx + xy * xy + xz * xz
    tt_yy = xy * xy + yy * yy + yz * yz
    tt_zz = xz * xz + yz * yz + zz * zz
    tt_xy = xx * xy + xy * yy + xz * yz
    tt_xz = xx * xz + xy * yz + xz * zz
    tt_yz = xy * xz + yy * yz + yz * zz
    return (-k * xx - iso - a * tt_xx, -k * yy - iso - a * tt_yy, -k * zz - iso - a * tt_zz,
            -k * xy - a * tt_xy, -k * xz - a * tt_xz, -k * yz - a * tt_yz)


def conformation_relaxation(l0, l1, l2, params):
    """R_i / (G0 l_i) on the conformation's eigenvalues l_i: R at the principal stresses t_i = G0 (l_i - 1)."""
    modulus = params[P_MODULUS]
    lam = params[P_RELAXATION]
    alpha = params[P_ALPHA]
    t0 = modulus * (l0 - 1.0)
    t1 = modulus * (l1 - 1.0)
    t2 = modulus * (l2 - 1.0)
    # f, k, iso and a as in stress_relaxation, at tau = diag(t0, t1, t2)
    trace = t0 + t1 + t2
    lam_b = math.sqrt(1.0 + abs(trace) / (3.0 * modulus))
    tau_tau = t0 * t0 + t1 * t1 + t2 * t2 + 2.0 * (0.0 * 0.0 + 0.0 * 0.0 + 0.0 * 0.0)
    f = (2.0 / params[P_RATIO]) * math.exp(params[P_NU] * (lam_b - 1.0)) * (1.0 - 1.0 / lam_b) \
        + (1.0 - alpha * tau_tau / (3.0 * modulus * modulus)) / (lam_b * lam_b)
    k = f / lam
    iso = modulus / lam * (f - 1.0)
    a = alpha / (lam * modulus)
    return ((-k * t0 - iso - a * t0 * t0) / (modulus * l0),
            (-k * t1 - iso - a * t1 * t1) / (modulus * l1),
            (-k * t2 - iso - a * t2 * t2) / (modulus * l2))
