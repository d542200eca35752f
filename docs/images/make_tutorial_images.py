"""Make the pictures of docs/tutorial.md by running its case as the tutorial does:

- tutorial_preview.png: `csph preview mould.yaml`, the initial particles;
- tutorial_fill.png: `csph plot` of the coarse run (to 0.05 s, then `csph restart` to 0.1 s) at 0.02, 0.07
  and 0.1 s coloured by the speed, and at 0.1 s by the polymer stress tau_xx;
- tutorial_refined.png: the runs at d0 = 0.5 mm at 0.1 s, with the case's inflow and with the longer one of
  the tutorial's refinement step.

The case is the yaml block that follows the line `<!-- tutorial case: mould.yaml ... -->` in docs/tutorial.md,
so the pictures show the case the page shows. The runs go into a scratch folder (`--work`, default a new
temporary folder) and use the csph of this repository.

Run from anywhere: `python docs/images/make_tutorial_images.py [--work DIR] [--coarse-only]`. It writes the
PNGs beside itself; about 2 minutes on one core with a warm numba cache (NUMBA_NUM_THREADS=1), most of it the
two refined runs, which --coarse-only leaves out (tutorial_refined.png is then not written).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
TUTORIAL = ROOT / "docs" / "tutorial.md"
MARKER = "<!-- tutorial case: mould.yaml"
# the refinement step's longer inflow, as docs/tutorial.md gives it (checked below)
FINE_PROFILE = "inlets.0.profile=[[0, 1], [0.076, 1], [0.091, 0]]"
FINE = ["--set", "particles.spacing=5e-4", "--set", "time.end=0.1"]
DPI = 100


def tutorial_case() -> str:
    """The yaml block after the marker line of docs/tutorial.md."""
    text = TUTORIAL.read_text(encoding="utf-8")
    found = re.search(re.escape(MARKER) + r".*?-->\s*\n```yaml\n(.*?)\n```", text, re.S)
    if not found:
        sys.exit(f"{TUTORIAL}: no yaml block after a line starting {MARKER!r}")
    if FINE_PROFILE not in text:
        sys.exit(f"{TUTORIAL} does not give the refined run's {FINE_PROFILE!r}: update FINE_PROFILE here")
    return found.group(1) + "\n"


def csph(work: Path, *args: str) -> None:
    """One csph command in the scratch folder, with this repository's csph."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    command = [sys.executable, "-m", "csph", *args]
    print("$ csph " + " ".join(args), flush=True)
    subprocess.run(command, cwd=work, env=env, check=True)


def cropped(path: Path) -> np.ndarray:
    """A picture with its white margins cut off."""
    image = mpimg.imread(path)[..., :3]
    ink = np.argwhere(image.min(axis=2) < 0.98)
    (top, left), (bottom, right) = ink.min(axis=0), ink.max(axis=0) + 1
    return image[max(top - 4, 0):bottom + 4, max(left - 4, 0):right + 4]


def panels(rows: list[list[np.ndarray]], out: Path, width: float) -> None:
    """Rows of pictures, each picture scaled to its row's height, into one PNG `width` inches wide, in 256
    colours (a tenth of the size of full colour, and the pictures have few)."""
    ratios = [[p.shape[1] / p.shape[0] for p in row] for row in rows]
    heights = [width / sum(r) for r in ratios]
    fig = plt.figure(figsize=(width, sum(heights)))
    top = 1.0
    for row, row_ratios, height in zip(rows, ratios, heights):
        left = 0.0
        for picture, ratio in zip(row, row_ratios):
            w, h = ratio * height / width, height / sum(heights)
            ax = fig.add_axes((left, top - h, w, h))
            ax.imshow(picture, interpolation="lanczos")
            ax.axis("off")
            left += w
        top -= height / sum(heights)
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    from PIL import Image  # matplotlib's own dependency

    with Image.open(out) as image:
        image.convert("RGB").quantize(colors=256).save(out, optimize=True)
    print(f"wrote {out.relative_to(ROOT)} ({out.stat().st_size / 1024:.0f} KiB)")


def snapshot_picture(run: Path, index: int) -> np.ndarray:
    return cropped(run / "plots" / f"snapshot_{index:06d}.png")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", type=Path, help="scratch folder for the runs (default: a new temporary one)")
    parser.add_argument("--coarse-only", action="store_true", help="leave out the two refined runs")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="csph-tutorial-"))
    work.mkdir(parents=True, exist_ok=True)
    if (work / "runs").exists():
        sys.exit(f"{work / 'runs'} exists: give an empty --work folder")
    (work / "mould.yaml").write_text(tutorial_case(), encoding="utf-8")

    csph(work, "preview", "mould.yaml")
    panels([[cropped(work / "runs" / "mould" / "preview" / "preview.png")]], HERE / "tutorial_preview.png", 6.0)

    run = work / "runs" / "mould"
    csph(work, "run", "mould.yaml", "--no-progress")
    csph(work, "restart", "runs/mould", "--set", "time.end=0.1", "--no-progress")
    csph(work, "plot", "runs/mould")
    speed = [snapshot_picture(run, k) for k in (2, 7, 10)]
    csph(work, "plot", "runs/mould", "--field", "tau_xx")
    panels([speed[:2], [speed[2], snapshot_picture(run, 10)]], HERE / "tutorial_fill.png", 10.0)

    if not args.coarse_only:
        csph(work, "run", "mould.yaml", *FINE, "--output", "runs/mould_fine", "--no-progress")
        csph(work, "run", "mould.yaml", *FINE, "--set", FINE_PROFILE, "--output", "runs/mould_fine2", "--no-progress")
        for name in ("mould_fine", "mould_fine2"):
            csph(work, "plot", f"runs/{name}")
        refined = [snapshot_picture(work / "runs" / name, 10) for name in ("mould_fine", "mould_fine2")]
        panels([refined], HERE / "tutorial_refined.png", 10.0)
    print(f"the runs are in {work}")


if __name__ == "__main__":
    main()
