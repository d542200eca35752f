"""`csph rheometry`: the case's fluid model in homogeneous flows (a virtual rheometer).

It integrates `csph.physics.rheology.mode_stress_rate`, the point-wise stress rate the SPH
engine uses, through start-up of simple shear, uniaxial and planar extension at constant rates,
and reports the steady material functions (total: solvent plus polymer)

    shear:     eta = eta_s + tau_xy / gd,  Psi1 = (tau_xx - tau_yy) / gd^2,  Psi2 = (tau_yy - tau_zz) / gd^2
    uniaxial:  eta_E = 3 eta_s + (tau_xx - tau_yy) / ed      (L = diag(ed, -ed/2, -ed/2))
    planar:    eta_P = 4 eta_s + (tau_xx - tau_yy) / ed      (L = diag(ed, -ed, 0))

with tau the sum over modes. A steady value that is not reached (Oldroyd-B beyond lambda ed = 1/2 in
uniaxial extension, where the stress grows without bound) is reported as nan.
Integration: classical RK4 with a step of 1/400 of the fastest time scale (the shortest relaxation
time of the model's modes, lambda0s = r lambda0b for XPP, and the inverse rate), which the tests check against closed
forms to 1e-8 and against scipy's Radau to 1e-6.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from csph.physics.homogeneous import integrate_homogeneous
from csph.case.derived import mode_parameters
from csph.physics.models import BY_CODE, MODEL_CODES
from csph.physics.models.base import P_RELAXATION

FLOWS = ("shear", "uniaxial", "planar")
STEPS_PER_TIME_SCALE = 400


def velocity_gradient(flow: str, rate: float) -> np.ndarray:
    """The 3D velocity gradient grad_u[a * 3 + b] = du_a/dx_b of a homogeneous flow."""
    g = np.zeros(9)
    if flow == "shear":
        g[1] = rate  # u_x = rate * y
    elif flow == "uniaxial":
        g[0], g[4], g[8] = rate, -0.5 * rate, -0.5 * rate
    elif flow == "planar":
        g[0], g[4] = rate, -rate
    else:
        raise ValueError(f"unknown flow {flow!r}")
    return g


@dataclass(frozen=True)
class Material:
    model: int
    params: np.ndarray  # (modes, 5)
    solvent_viscosity: float  # [Pa s]
    log_conformation: bool = False  # advance log(I + tau/G0) as the engine does (scheme.polymer_stress_form)

    @property
    def longest_time(self) -> float:
        return float(self.params[:, P_RELAXATION].max())

    def fastest_time(self, rate: float) -> float:
        model = BY_CODE[self.model]
        t = min(float(model.fastest_relaxation(row)) for row in self.params)
        return min(t, 1.0 / rate) if rate > 0 else t


def material_of(case) -> Material:
    fluid = case.fluid
    if fluid.model == "newtonian":
        raise ValueError("newtonian")
    eta0 = fluid.density * fluid.kinematic_viscosity
    return Material(MODEL_CODES[fluid.model], mode_parameters(fluid), fluid.solvent_ratio * eta0,
                    case.scheme.polymer_stress_form == "log_conformation")


def _integrate(material: Material, flow: str, rate: float, t_end: float, samples: int, tau0=None):
    dt = material.fastest_time(rate) / STEPS_PER_TIME_SCALE
    steps = max(1, int(np.ceil(t_end / dt)))
    every = max(1, steps // samples)
    if tau0 is None:
        tau0 = np.zeros((material.params.shape[0], 6))
    return integrate_homogeneous(material.model, velocity_gradient(flow, rate), material.params, t_end, dt, every,
                                 tau0, material.log_conformation)


def startup(material: Material, flow: str, rate: float, t_end: float, samples: int = 200):
    """(times, total polymer stress (samples, 6) in (xx, yy, zz, xy, xz, yz)) of a start-up flow."""
    times, stress = _integrate(material, flow, rate, t_end, samples)
    return times, stress.sum(axis=1)


def material_function(flow: str, rate: float, tau: np.ndarray, solvent_viscosity: float) -> dict[str, float]:
    """Material functions from the total polymer stress tau (6 components)."""
    xx, yy, zz, xy = tau[0], tau[1], tau[2], tau[3]
    if flow == "shear":
        return {"eta": solvent_viscosity + xy / rate, "psi1": (xx - yy) / rate**2, "psi2": (yy - zz) / rate**2}
    if flow == "uniaxial":
        return {"eta_E": 3 * solvent_viscosity + (xx - yy) / rate}
    return {"eta_P": 4 * solvent_viscosity + (xx - yy) / rate}


def steady(material: Material, flow: str, rate: float, tolerance: float = 1e-10, chunks: int = 25) -> dict[str, float]:
    """Steady material functions at one rate: integrate in chunks of 40 lambda_max until the stress
    changes by less than `tolerance` (relative) over a chunk; nan if that does not happen within
    `chunks` chunks or the stress overflows (no steady state)."""
    chunk = 40.0 * material.longest_time
    tau = np.zeros((material.params.shape[0], 6))
    for _ in range(chunks):
        _, stress = _integrate(material, flow, rate, chunk, 2, tau)
        new = stress[-1]
        if not np.all(np.isfinite(new)):
            break
        total, previous = new.sum(axis=0), tau.sum(axis=0)
        tau = new
        if np.abs(total - previous).max() <= tolerance * max(np.abs(total).max(), 1e-300):
            return material_function(flow, rate, total, material.solvent_viscosity)
    return {k: float("nan") for k in material_function(flow, rate, np.zeros(6), material.solvent_viscosity)}


def sweep(material: Material, rates: np.ndarray) -> dict[str, list[dict[str, float]]]:
    return {flow: [{"rate": float(r), **steady(material, flow, float(r))} for r in rates] for flow in FLOWS}


def _write_csv(path: Path, rows: list[dict], header: list[str]):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{row[h]:.10g}" for h in header])


def run_rheometry(case, out: Path, rates: np.ndarray | None = None, startup_rates: tuple = (0.1, 1.0, 10.0)) -> dict:
    """Write steady sweeps and start-up curves (CSV and PNG) into `out`; return the sweep."""
    material = material_of(case)
    lam = material.longest_time
    if rates is None:
        rates = np.logspace(-2, 2, 17) / lam
    result = sweep(material, rates)
    _write_csv(out / "steady_shear.csv", result["shear"], ["rate", "eta", "psi1", "psi2"])
    _write_csv(out / "steady_uniaxial.csv", result["uniaxial"], ["rate", "eta_E"])
    _write_csv(out / "steady_planar.csv", result["planar"], ["rate", "eta_P"])
    curves = {}
    for flow in FLOWS:
        rows = []
        for wi in startup_rates:
            rate = wi / lam
            times, tau = startup(material, flow, rate, 10 * lam)
            for t, s in zip(times, tau):
                rows.append({"rate": rate, "time": t, "tau_xx": s[0], "tau_yy": s[1], "tau_zz": s[2], "tau_xy": s[3]})
            curves[(flow, rate)] = (times, tau)
        _write_csv(out / f"startup_{flow}.csv", rows, ["rate", "time", "tau_xx", "tau_yy", "tau_zz", "tau_xy"])
    _plot(out, case, result, curves, material)
    return result


def _plot(out: Path, case, result, curves, material):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    shear = result["shear"]
    r = np.array([row["rate"] for row in shear])
    ax = axes[0]
    ax.loglog(r, [row["eta"] for row in shear], "o-", label="eta [Pa s]")
    ax.loglog(r, [row["psi1"] for row in shear], "s-", label="Psi1 [Pa s^2]")
    psi2 = np.array([row["psi2"] for row in shear])
    if np.any(np.abs(psi2) > 0):
        ax.loglog(r, np.abs(psi2), "^-", label="|Psi2| [Pa s^2]")
    ax.set_xlabel("shear rate [1/s]")
    ax.set_title("steady shear")
    ax.legend()
    ax = axes[1]
    for flow, key in (("uniaxial", "eta_E"), ("planar", "eta_P")):
        rows = result[flow]
        ax.loglog([row["rate"] for row in rows], [row[key] for row in rows], "o-", label=f"{key} [Pa s]")
    ax.set_xlabel("extension rate [1/s]")
    ax.set_title("steady extension (nan: unbounded)")
    ax.legend()
    fig.suptitle(f"{case.name}: {case.fluid.model}, {len(material.params)} mode(s), eta_s = {material.solvent_viscosity:.4g} Pa s")
    fig.tight_layout()
    fig.savefig(out / "steady.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, flow in zip(axes, FLOWS):
        for (f, rate), (times, tau) in curves.items():
            if f != flow:
                continue
            if flow == "shear":
                ax.plot(times, tau[:, 3], label=f"tau_xy, rate {rate:.3g}/s")
                ax.plot(times, tau[:, 0] - tau[:, 1], "--", label=f"N1, rate {rate:.3g}/s")
            else:
                ax.plot(times, tau[:, 0] - tau[:, 1], label=f"tau_xx - tau_yy, rate {rate:.3g}/s")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("polymer stress [Pa]")
        ax.set_yscale("symlog")
        ax.set_title(f"start-up {flow}")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "startup.png", dpi=120)
    plt.close(fig)
