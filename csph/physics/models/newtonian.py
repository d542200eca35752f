"""The Newtonian fluid: no polymer stress; the viscous force alone (eta0 = rho0 nu0)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from csph.physics.models.base import FluidBase

NAME = "newtonian"
CODE = 0  # no polymer stress: the engine allocates none
TITLE = "Newtonian"
A_TITLE = "a Newtonian"
DESCRIPTION = "newtonian"


class Fluid(FluidBase):
    """The fluid's material: a Newtonian fluid (fluid.model newtonian, the default)."""

    model: Literal["newtonian"] = Field(
        "newtonian", description="Constitutive model: newtonian, the default; the viscoelastic models have "
                                 "sections of their own below (docs/models.md).")

    @model_validator(mode="before")
    @classmethod
    def _no_empty_polymer_fields(cls, data):
        # solvent_ratio: null and modes: null or [] say there is no polymer (as a switch to newtonian by --set does)
        if isinstance(data, dict):
            data = {k: v for k, v in data.items()
                    if not (k in ("solvent_ratio", "modes") and (v is None or v == []))}
        return data

    @classmethod
    def unknown_key_message(cls, key: str) -> str | None:
        """The message for a viscoelastic model's key on a Newtonian fluid (the case loader uses it in place of
        'unknown key')."""
        from csph.physics.models.base import _one_of, _owners

        owners = [n for n in _owners(key, "fluid") if n != NAME]
        if not owners:
            return None
        return (f"{key} is a viscoelastic parameter but fluid.model is newtonian; remove it, or set fluid.model to "
                f"{_one_of(owners)}")

    # a Newtonian fluid has no polymer: code that reads these of any fluid finds None
    @property
    def solvent_ratio(self) -> None:
        return None

    @property
    def modes(self) -> None:
        return None


def parameter_rows(fluid) -> list[tuple]:
    """No polymer modes."""
    return []


def summary(fluid, fmt) -> str:
    """The fluid line of the case summary."""
    return f"newtonian, rho0 = {fmt(fluid.density)} kg/m^3, nu0 = {fmt(fluid.kinematic_viscosity)} m^2/s"
