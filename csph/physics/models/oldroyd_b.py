"""The Oldroyd-B fluid (UCM when the solvent share beta0 = 0): upper-convected derivative and linear relaxation,

    tau + lambda tau^del = 2 eta_p D,   eta_p = G0 lambda,

so the relaxation part of the stress rate is R(tau) = -tau / lambda and, in conformation form
(c = I + tau/G0), lambda c^del + (c - I) = 0.

Parameter row: (G0, lambda, 1, 0, 0).
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from csph.physics.models.base import P_MODULUS, P_RELAXATION, PolymerMode, ViscoelasticFluid, padded, moduli, \
    viscoelastic_summary

NAME = "oldroyd_b"
CODE = 1
TITLE = "Oldroyd-B"
A_TITLE = "an Oldroyd-B"


class Mode(PolymerMode):
    """One Oldroyd-B mode: a relaxation time and its share of eta_p (or its modulus)."""

    MODEL_NAME: ClassVar[str] = NAME
    MODEL_TITLE: ClassVar[str] = TITLE


class Fluid(ViscoelasticFluid):
    """The fluid's material: an Oldroyd-B fluid (UCM with solvent_ratio 0)."""

    model: Literal["oldroyd_b"] = Field(description="Constitutive model: oldroyd_b (docs/models.md).")
    modes: list[Mode] = Field(min_length=1, description="The polymer modes, one or more.")


def parameter_rows(fluid) -> list[tuple]:
    """One row (G0, lambda, 1, 0, 0) per mode."""
    return [padded((g0, m.relaxation_time, 1.0)) for g0, m in zip(moduli(fluid), fluid.modes)]


def fastest_relaxation(row) -> float:
    """The mode's shortest relaxation time [s]: lambda."""
    return row[P_RELAXATION]


def mode_text(row, fmt) -> str:
    return f"G0 {fmt(row[P_MODULUS])} Pa, lambda0b {fmt(row[P_RELAXATION])} s"


def summary(fluid, fmt) -> str:
    """The fluid line of the case summary."""
    return viscoelastic_summary(fluid, parameter_rows(fluid), mode_text, fmt)


# --- the relaxation terms (plain arithmetic; csph.physics.models.kernels compiles them) ---------------------

def stress_relaxation(xx, yy, zz, xy, xz, yz, params):
    """R(tau) = -tau / lambda, the relaxation part of d(tau)/dt, as (xx, yy, zz, xy, xz, yz)."""
    k = 1.0 / params[P_RELAXATION]
    return -k * xx, -k * yy, -k * zz, -k * xy, -k * xz, -k * yz


def conformation_relaxation(l0, l1, l2, params):
    """R_i / (G0 l_i) on the conformation's eigenvalues l_i: -(1 - 1/l_i) / lambda."""
    lam = params[P_RELAXATION]
    return -(1.0 - 1.0 / l0) / lam, -(1.0 - 1.0 / l1) / lam, -(1.0 - 1.0 / l2) / lam
