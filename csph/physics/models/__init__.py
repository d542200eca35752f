"""The constitutive models, one module each (docs/adding-a-model.md).

A model module declares, without numba:
  NAME, CODE, TITLE, A_TITLE   its fluid.model name, the integer the kernels branch on (0: no polymer), its
                               name in messages
  Fluid (and Mode)             its case fields: a member of the discriminated union on fluid.model
                               (csph.case.schema) and the type of its polymer modes
  parameter_rows(fluid)        the float rows of its modes (csph.case.derived.mode_parameters)
  fastest_relaxation(row)      a mode's shortest relaxation time (the relaxation step limit, the rheometer)
  summary(fluid, fmt)          its line in the case summary (`csph validate`, `csph info`, run.log)
  NORMAL_STRESS_ACROSS_SHEAR   (optional) True where shear has a normal stress across it (tau_yy), so that
                               the quadratic equation of state draws a warning
  stress_relaxation, conformation_relaxation
                               the relaxation part of the stress rate, in stress and log-conformation form,
                               as plain arithmetic that csph.physics.models.kernels compiles with numba
"""

from __future__ import annotations

from csph.physics.models import giesekus, newtonian, oldroyd_b, xpp

MODELS = (newtonian, oldroyd_b, xpp, giesekus)
"""Every model, in the order the documentation gives them."""

BY_NAME = {m.NAME: m for m in MODELS}
BY_CODE = {m.CODE: m for m in MODELS}
MODEL_CODES = {m.NAME: m.CODE for m in MODELS if m.CODE}
"""fluid.model -> the code the kernels branch on, for the viscoelastic models."""


def model_of(fluid):
    """The model module of a fluid section."""
    return BY_NAME[fluid.model]
