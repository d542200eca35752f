"""What the constitutive models share, numba-free: the case file's number types and section base, the
fluid fields every model has, the polymer modes' common fields and parameter rows, and the summary line.

A model module (csph/physics/models/<name>.py, docs/adding-a-model.md) builds on these. `csph validate`
imports this module and the model modules without numba; the numba part of a model is its two plain
relaxation functions, which csph.physics.models.kernels compiles.
"""

from __future__ import annotations

from typing import Annotated, ClassVar

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field


def _not_a_boolean(value):
    """YAML's true and false are booleans; pydantic would read them as the numbers 1 and 0."""
    if isinstance(value, bool):
        raise ValueError("must be a number, not a boolean: write the number itself (true and false are not "
                         "read as 1 and 0)")
    return value


Float = Annotated[float, BeforeValidator(_not_a_boolean)]
"""A number; every numeric field of the schema is one (or an Int), so that `spacing: true` is an error."""
Int = Annotated[int, BeforeValidator(_not_a_boolean)]
"""An integer, refusing booleans like Float."""

DENSITY_RANGE = (1e-3, 1e5)  # kg/m^3: from a rarefied gas to four times the densest element (osmium, 22,590)
VISCOSITY_RANGE = (1e-9, 1e9)  # m^2/s: below any liquid's (liquid metals, about 1e-7) to above pitch's

# columns of a mode's parameter row that every model shares; a model's own parameters follow them
P_MODULUS, P_RELAXATION = 0, 1
PARAMETER_COLUMNS = 5  # width of a parameter row (the widest model's, XPP: G0, lambda0b, r, nu, alpha)


class Section(BaseModel):
    # inf and nan are refused for every number: no physical input needs them
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class FluidBase(Section):
    """The fields of every fluid section."""

    model: str = Field(description="Constitutive model (each model's section names its own).")
    density: Float = Field(
        ge=DENSITY_RANGE[0], le=DENSITY_RANGE[1],
        description="Reference density rho0 [kg/m^3], 1e-3 to 1e5 (a rarefied gas to four times osmium's).",
    )
    kinematic_viscosity: Float = Field(
        ge=VISCOSITY_RANGE[0], le=VISCOSITY_RANGE[1],
        description="Total (zero-shear) kinematic viscosity nu0 = eta0/rho0, solvent and polymer [m^2/s], 1e-9 "
                    "to 1e9 (below liquid metals' to above pitch's).",
    )


def _owners(key: str, field_set: str) -> list[str]:
    """Names of the models whose fluid (field_set 'fluid') or mode ('mode') section has the field `key`."""
    from csph.physics.models import MODELS

    owners = []
    for m in MODELS:
        section = m.Fluid if field_set == "fluid" else getattr(m, "Mode", None)
        if section is not None and key in section.model_fields:
            owners.append(m.NAME)
    return owners


def _one_of(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


class PolymerMode(Section):
    """One relaxation mode of the polymer stress (docs/models.md); a model's Mode adds its parameters."""

    # the model the mode belongs to: its fluid.model name and its name in messages ("an XPP parameter")
    MODEL_NAME: ClassVar[str] = ""
    MODEL_TITLE: ClassVar[str] = ""

    relaxation_time: Float = Field(gt=0, description="Relaxation time lambda [s].")
    share: Float | None = Field(
        None, gt=0, le=1,
        description="Share of the polymer viscosity eta_p = (1 - beta0) rho0 nu0 carried by this mode [-]; "
                    "give share or modulus, the same for every mode; shares sum to 1.",
    )
    modulus: Float | None = Field(
        None, gt=0, description="Modulus G0 [Pa]; the mode's viscosity is G0 lambda; give share or modulus."
    )

    @classmethod
    def unknown_key_message(cls, key: str) -> str | None:
        """The message for a key this mode does not have but another model's modes do (the case loader
        uses it in place of 'unknown key')."""
        owners = [name for name in _owners(key, "mode") if name != cls.MODEL_NAME]
        if not owners:
            return None
        from csph.physics.models import BY_NAME

        title = BY_NAME[owners[0]].A_TITLE if len(owners) == 1 else "a " + _one_of(owners)
        return (f"{key} is {title} parameter but fluid.model is {cls.MODEL_NAME}; remove it, or set fluid.model to "
                f"{_one_of(owners)}")


class ViscoelasticFluid(FluidBase):
    """The fields of every viscoelastic fluid; a model's Fluid adds `model` and `modes`, a list of its Mode."""

    solvent_ratio: Float = Field(
        ge=0, lt=1, description="Solvent share beta0 = eta_s / eta0 [-] (0: no solvent, e.g. UCM)."
    )


def moduli(fluid) -> list[float]:
    """G0 [Pa] of each mode of a viscoelastic fluid section, given or from its share of eta_p."""
    eta0 = fluid.density * fluid.kinematic_viscosity
    eta_p = (1.0 - fluid.solvent_ratio) * eta0
    return [m.modulus if m.modulus is not None else m.share * eta_p / m.relaxation_time for m in fluid.modes]


def padded(row) -> tuple:
    """A parameter row filled with zeros to PARAMETER_COLUMNS."""
    row = tuple(float(x) for x in row)
    return row + (0.0,) * (PARAMETER_COLUMNS - len(row))


def viscoelastic_summary(fluid, rows, mode_text, fmt) -> str:
    """The fluid line of the case summary (`csph validate`, `csph info`, run.log) of a viscoelastic model:
    its name, rho0, nu0, beta0 and each mode's parameters as `mode_text(row, fmt)` gives them."""
    modes = "; ".join(mode_text(p, fmt) for p in rows)
    return (f"{fluid.model}, rho0 = {fmt(fluid.density)} kg/m^3, nu0 = {fmt(fluid.kinematic_viscosity)} m^2/s, "
            f"beta0 = {fmt(fluid.solvent_ratio)}; {len(rows)} mode(s): {modes}")
