"""Draw the two diagrams of the package and of a time step:

- package_layers.png: the layers of the csph package, lowest at the bottom, as tests/test_layers.py defines them
  (its LAYERS dict gives each unit its layer, its docstring's table what each layer holds);
- step_passes.png: the passes of one time step, in the order csph/engine/simulation.py (Simulation.step),
  csph/engine/integrator.py (PredictorCorrector._take_step, ExtrapolatedMidpoint._take_step) and
  csph/engine/system.py (System.evaluate) run them.

Run from anywhere: `python docs/images/make_diagrams.py`; it writes both PNGs beside itself.
"""

from __future__ import annotations

import ast
import io
import re
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
LAYERS_TEST = ROOT / "tests" / "test_layers.py"
DPI = 100
FONT = 8.0  # points
LINE = 1.25 * FONT / 72  # a text line [inch]
CHAR = 0.53 * FONT / 72  # an average character's width [inch]

plt.rcParams.update({"font.size": FONT, "font.family": "DejaVu Sans"})


def save(fig, name: str) -> Path:
    """Save as an 8-bit palette PNG (the diagrams have few colours), so that each stays small."""
    from PIL import Image

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI, facecolor="white")
    plt.close(fig)
    buffer.seek(0)
    path = HERE / name
    Image.open(buffer).convert("RGB").quantize(colors=64).save(path, optimize=True)
    return path


# ---------------------------------------------------------------------------------------------
# the package layers


def read_layers() -> list[tuple[int, list[str], str]]:
    """(layer, its units, what they hold), lowest first: the units from LAYERS, the words from the docstring's
    table, which must name the same units."""
    tree = ast.parse(LAYERS_TEST.read_text())
    layers = next(ast.literal_eval(node.value) for node in tree.body
                  if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "LAYERS" for t in node.targets))
    rows = {}
    for line in ast.get_docstring(tree).splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and cells[0].isdigit():
            rows[int(cells[0])] = (cells[1], cells[2].replace("`", ""))
    out = []
    for layer in sorted(set(layers.values())):
        units = [u for u, k in layers.items() if k == layer]
        listed, holds = rows[layer]
        named = set(re.findall(r"`(csph[\w.]*)`", listed))
        assert named == set(units), (layer, named, units)
        out.append((layer, units, holds))
    return out


def draw_layers() -> Path:
    layers = read_layers()
    height, gap, width = 0.42, 0.1, 8.4
    fig_h = len(layers) * (height + gap) + 1.0
    fig = plt.figure(figsize=(width + 1.4, fig_h))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width + 1.4)
    ax.set_ylim(0, fig_h)
    ax.axis("off")
    ax.text(0.2, fig_h - 0.3, "csph package layers", fontsize=11, weight="bold", va="center")
    ax.text(0.2, fig_h - 0.58, "a module imports only from its own package or from a lower layer "
                               "(tests/test_layers.py)", va="center", color="0.3")
    colours = plt.get_cmap("Blues")
    for k, (layer, units, holds) in enumerate(layers):
        y = 0.25 + k * (height + gap)
        shade = colours(0.08 + 0.4 * k / max(1, len(layers) - 1))
        ax.add_patch(FancyBboxPatch((0.2, y), width, height, boxstyle="round,pad=0,rounding_size=0.06",
                                    facecolor=shade, edgecolor="0.25", linewidth=0.8))
        ax.text(0.32, y + height / 2, f"{layer}", weight="bold", va="center", fontsize=10)
        ax.text(0.75, y + height / 2, ", ".join(units), weight="bold", va="center", family="DejaVu Sans Mono")
        ax.text(4.25, y + height / 2, holds, va="center")
    top = 0.25 + len(layers) * (height + gap) - gap
    ax.add_patch(FancyArrowPatch((width + 0.75, top - 0.1), (width + 0.75, 0.35), arrowstyle="-|>",
                                 mutation_scale=16, color="0.35", linewidth=1.6))
    ax.text(width + 0.95, (top + 0.25) / 2, "imports point down", rotation=90, va="center", ha="center",
            color="0.3")
    return save(fig, "package_layers.png")


# ---------------------------------------------------------------------------------------------
# one time step

# (title, text, kind): kind "step" every step, "optional" only where the case uses it, "evaluate" a call of
# System.evaluate (its passes in the right-hand column)
BEFORE = [
    ("Simulation.step: the step size", "the smallest of the step limits (acoustic, with the fastest fluid or "
     "wall; viscous, unless the viscosity is implicit; force; the polymer's relaxation and elastic limits), "
     "or time.step when it is fixed; cut to land on the next output or checkpoint time", "step"),
    ("inlets, moving walls (before_step)", "the reserve particles take the inlet speed at the middle of the "
     "step, a moving wall's particles the wall's velocity there", "optional"),
]
PREDICTOR_CORRECTOR = [
    ("start-of-step copies (save_start)", "x0, u0, rho0 of the stepped rows; in viscoelastic runs the polymer "
     "stress (or its log-conformation) too", "step"),
    ("half step with the rates of X^n (advance, dt/2)", "fluid: x = x0 + dt/2 u, u = u0 + dt/2 a, "
     "rho = rho0 + dt/2 drho/dt; reserves and moving walls at their velocity; tau = tau0 + dt/2 dtau/dt",
     "step"),
    ("evaluate() at the midpoint", "with implicit viscosity the midpoint's solve for U2 is its stage",
     "evaluate"),
    ("implicit viscosity: the last stage's solve", "U3 - dt/3 A U3 = u0 + dt a + dt/3 (A u0 + A U2), "
     "at the midpoint's operator", "optional"),
    ("full step with the midpoint rates (advance, dt)", "from the start copies: x = x0 + dt u, "
     "u = u0 + dt a, rho = rho0 + dt drho/dt; tau = tau0 + dt dtau/dt; implicit viscosity: u = U3", "step"),
    ("particle shifting (shift_particles)", "the neighbour list checked, the Fickian displacement of the "
     "interior fluid, the optional Taylor correction of u, rho and tau, the positions moved", "optional"),
    ("evaluate() at the end", "the rates the next step starts from", "evaluate"),
    ("measures (fluid_extremes)", "max |u|, max |a|, max density error, all finite: the next step's limits "
     "and the guard's checks", "step"),
]
EXTRAPOLATED_MIDPOINT = [
    ("predictor in one pass (predict_extrapolated)", "start copies; the rates extrapolated in time from the "
     "last two midpoint evaluations (the older kept as history); half step dt/2 with them; the polymer's "
     "copy, extrapolate_rates and half step", "step"),
    ("evaluate() at the midpoint", "the step's only evaluation; with implicit viscosity the midpoint's solve "
     "for U2 is its stage", "evaluate"),
    ("full step with the midpoint rates (advance_with_extremes)", "x, u, rho from the start copies as in the "
     "predictor-corrector, the measures taken in the same pass; tau = tau0 + dt dtau/dt; implicit "
     "viscosity: the last stage's solve, advance, u = U3, then fluid_extremes", "step"),
    ("particle shifting (shift_particles)", "as in the predictor-corrector", "optional"),
    ("no evaluation at the end", "the midpoint rates, half a step old, start the next step's extrapolation "
     "(rate_age, history_age)", "step"),
]
AFTER = [
    ("inlets (after_step)", "the layers past the exit become fluid and the reserves are topped up; new rows "
     "drop the neighbour list, which the next evaluation rebuilds", "optional"),
    ("time += dt; the blow-up guard (check_state)", "non-finite state, polymer conformation, particles outside "
     "the region, density error, Mach number", "step"),
    ("the run loop (step_through)", "after each step the progress line, the density warning and the stop "
     "requests; at each output time a diagnostics row (and a snapshot); checkpoints at their times", "step"),
]
EVALUATE = [
    ("neighbour list (refresh_neighbours)", "rebuilt when a particle moved more than half the skin since the "
     "build (unless the relative motion keeps every omitted pair outside the support) or rows were added: "
     "particles sorted by cell, the list built, walls with no fluid neighbour at rest values", "step"),
    ("pressure from the equation of state (update_pressure)", "fluid rows, from their density", "step"),
    ("(MPI) halo exchange", "x, u, rho, p of the halo copies (and the polymer stress, for the walls)",
     "optional"),
    ("wall values, eq. (35) (wall_values)", "walls and reserves: the Shepard average of the fluid's pressure "
     "(hydrostatic correction if on), ghost velocity 2 u_wall - the average, polymer stress", "optional"),
    ("mirror walls (mirror_pass)", "wall_particles.treatment: mirror: the fluid's values fitted at each wall "
     "particle's mirror point, over eq. (35)'s where the fit is well supported", "optional"),
    ("density gradient (delta-SPH)", "density_diffusion: delta_sph with the plain SPH gradient", "optional"),
    ("corrected gradient (correction_matrices)", "scheme.gradient: kgc or csph: the correction matrices, which "
     "fluid takes the corrected branch, and with delta-SPH the density gradient in the same loop",
     "optional"),
    ("stage: implicit viscous solve (midpoint)", "sets the velocity the rates read (U2); the wall values "
     "refreshed for it", "optional"),
    ("rates pair loop (pair_rates)", "Morris's or no explicit solvent term: one fused loop, velocity gradient "
     "(27), density rate (15/25, diffusion 30), momentum (16/26); stress or split form: a gradient pass, then "
     "the momentum pass; viscoelastic: the modes' stresses summed into the extra stress before the momentum",
     "step"),
    ("polymer stress rates (polymer_stress_rates)", "each mode's constitutive law, eq. (18), from the velocity "
     "gradient; or the log-conformation rates", "optional"),
]
STYLE = {"step": dict(facecolor="#eef3fb", edgecolor="#33507a", linestyle="-"),
         "optional": dict(facecolor="#f6f6f6", edgecolor="#666666", linestyle="--"),
         "evaluate": dict(facecolor="#fde7cf", edgecolor="#c0601a", linestyle="-")}
GAP = 0.2  # between boxes [inch]


def box_height(text: str, width: float) -> tuple[float, list[str]]:
    lines = textwrap.wrap(text, int((width - 0.2) / CHAR))
    return 0.3 + len(lines) * LINE + 0.08, lines


def draw_column(ax, x: float, top: float, width: float, items, arrows: bool = True) -> float:
    """Boxes from `top` down, joined by arrows; returns the bottom of the last."""
    y = top
    for k, (title, text, kind) in enumerate(items):
        h, lines = box_height(text, width)
        ax.add_patch(FancyBboxPatch((x, y - h), width, h, boxstyle="round,pad=0,rounding_size=0.06",
                                    linewidth=1.0, **STYLE[kind]))
        ax.text(x + 0.1, y - 0.07, title, weight="bold", va="top")
        ax.text(x + 0.1, y - 0.3, "\n".join(lines), va="top", linespacing=1.25, color="0.15")
        if arrows and k + 1 < len(items):
            arrow(ax, (x + width / 2, y - h), (x + width / 2, y - h - GAP))
        y -= h + GAP
    return y + GAP


def arrow(ax, start, end, **style):
    ax.add_patch(FancyArrowPatch(start, end, arrowstyle="-|>", mutation_scale=10, color="0.3", linewidth=1.0,
                                 shrinkA=0, shrinkB=0, **style))


def column_height(items, width: float) -> float:
    return sum(box_height(text, width)[0] for _, text, _ in items) + GAP * (len(items) - 1)


def draw_steps() -> Path:
    margin, col, between, right = 0.3, 3.9, 0.35, 4.3
    width = margin + 2 * col + between + 0.5 + right + margin
    span = 2 * col + between
    head = 0.75  # the title
    heading = 0.45  # a column's heading
    middle = max(column_height(PREDICTOR_CORRECTOR, col), column_height(EXTRAPOLATED_MIDPOINT, col))
    left = (column_height(BEFORE, span) + 2 * GAP + heading + middle + 2 * GAP + column_height(AFTER, span))
    height = head + max(left, heading + column_height(EVALUATE, right)) + 0.7
    fig = plt.figure(figsize=(width, height))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.axis("off")
    ax.text(margin, height - 0.3, "One time step: its passes in order", fontsize=11, weight="bold", va="center")
    ax.text(margin, height - 0.55, "csph/engine/simulation.py (Simulation.step), csph/engine/integrator.py "
                                   "(_take_step), csph/engine/system.py (System.evaluate)", color="0.3",
            va="center")
    top = height - head
    y = draw_column(ax, margin, top, span, BEFORE)
    split = y - 2 * GAP
    x_pc, x_em = margin, margin + col + between
    for x, name in ((x_pc, "predictor-corrector (time.integrator: predictor_corrector, the default)"),
                    (x_em, "extrapolated midpoint (time.integrator: extrapolated_midpoint)")):
        arrow(ax, (margin + span / 2, y), (x + col / 2, split))
        ax.text(x + col / 2, split - 0.05, "\n".join(textwrap.wrap(name, int(col / CHAR / 1.1))), ha="center",
                va="top", weight="bold", color="#33507a")
    bottoms = [draw_column(ax, x, split - heading, col, items)
               for x, items in ((x_pc, PREDICTOR_CORRECTOR), (x_em, EXTRAPOLATED_MIDPOINT))]
    merge = min(bottoms) - 2 * GAP
    for x, bottom in zip((x_pc, x_em), bottoms):
        # straight down to the longer column's end, then to the common passes
        ax.plot([x + col / 2, x + col / 2], [bottom, min(bottoms)], color="0.3", linewidth=1.0)
        arrow(ax, (x + col / 2, min(bottoms)), (margin + span / 2, merge))
    end = draw_column(ax, margin, merge, span, AFTER)

    x_ev = margin + span + 0.5
    frame_top = top
    ax.text(x_ev + right / 2, frame_top - 0.05, "System.evaluate(): one evaluation of the rates", ha="center",
            va="top", weight="bold", color="#c0601a")
    ev_bottom = draw_column(ax, x_ev, frame_top - heading, right, EVALUATE)
    ax.add_patch(FancyBboxPatch((x_ev - 0.12, ev_bottom - 0.12), right + 0.24, frame_top - ev_bottom + 0.17,
                                boxstyle="round,pad=0,rounding_size=0.1", facecolor="none", edgecolor="#c0601a",
                                linewidth=1.4))
    legend_y = min(end, ev_bottom) - 0.35
    for k, (kind, label) in enumerate((("step", "every step"), ("optional", "only where the case uses it"),
                                       ("evaluate", "a call of System.evaluate (right)"))):
        x = margin + k * 3.0
        ax.add_patch(FancyBboxPatch((x, legend_y - 0.09), 0.35, 0.2, boxstyle="round,pad=0,rounding_size=0.04",
                                    linewidth=1.0, **STYLE[kind]))
        ax.text(x + 0.45, legend_y, label, va="center")
    return save(fig, "step_passes.png")


if __name__ == "__main__":
    for path in (draw_layers(), draw_steps()):
        print(f"wrote {path.relative_to(ROOT)} ({path.stat().st_size / 1024:.0f} KB)")
