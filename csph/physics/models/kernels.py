"""The models' relaxation terms, compiled, and the one branch on the model code that picks them.

The shared parts of the polymer stress rate (the upper-convected derivative and 2 G0 D in
csph.physics.rheology, the log-conformation algebra in csph.physics.log_conformation) call
`stress_relaxation` and `conformation_relaxation` here; each model's own arithmetic is in its module
(csph.physics.models.<name>), as plain functions compiled and inlined here. A new model adds one
branch to each function below (docs/adding-a-model.md).
"""

from __future__ import annotations

import numba as nb

from csph.physics.models import giesekus, oldroyd_b, xpp


def _compiled(function):
    return nb.njit(cache=True, inline="always")(function)


OLDROYD_B = oldroyd_b.CODE
XPP = xpp.CODE
GIESEKUS = giesekus.CODE

_oldroyd_b_stress = _compiled(oldroyd_b.stress_relaxation)
_oldroyd_b_conformation = _compiled(oldroyd_b.conformation_relaxation)
_xpp_stress = _compiled(xpp.stress_relaxation)
_xpp_conformation = _compiled(xpp.conformation_relaxation)
_giesekus_stress = _compiled(giesekus.stress_relaxation)
_giesekus_conformation = _compiled(giesekus.conformation_relaxation)


@nb.njit(cache=True, inline="always")
def stress_relaxation(model, xx, yy, zz, xy, xz, yz, params):
    """R(tau), the relaxation part of d(tau)/dt of one mode of model `model`, as (xx, yy, zz, xy, xz, yz)."""
    if model == XPP:
        return _xpp_stress(xx, yy, zz, xy, xz, yz, params)
    if model == GIESEKUS:
        return _giesekus_stress(xx, yy, zz, xy, xz, yz, params)
    return _oldroyd_b_stress(xx, yy, zz, xy, xz, yz, params)


@nb.njit(cache=True, inline="always")
def conformation_relaxation(model, l0, l1, l2, params):
    """R_i / (G0 l_i) of one mode on its conformation's eigenvalues l_i (csph.physics.log_conformation)."""
    if model == XPP:
        return _xpp_conformation(l0, l1, l2, params)
    if model == GIESEKUS:
        return _giesekus_conformation(l0, l1, l2, params)
    return _oldroyd_b_conformation(l0, l1, l2, params)
