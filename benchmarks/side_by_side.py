"""A csph command's figures on this tree beside another commit's, interleaved on the same machine.

    python benchmarks/side_by_side.py --base COMMIT [--rounds R] -- <csph arguments>
    python benchmarks/side_by_side.py --base-tree PATH [--new-tree PATH] [--rounds R] -- <csph arguments>

checks COMMIT out with `git worktree add` into a temporary folder (or takes the checkout at --base-tree),
and compares it with the checkout holding this script (or --new-tree); it
runs `python -m csph <csph arguments>` R times on each tree, the trees taking turns (base, new,
base, new, ...) so that a shared machine's drift enters both alike. Each run has its own tree first on
PYTHONPATH, and PYTHONSAFEPATH keeps the working folder off the path of it and of the processes it starts
(the bench measures in child processes), so that both import their own tree while the relative paths of
the arguments mean the same files for both. Each run must print a JSON line last, as `csph bench` does
(the box, the suite or a case); the figures are matched by their labels (the entry's variant fields and threads),
and for each the median over rounds of the base and the new value and the ratio new/base are printed:
for a rate (`..._per_second`) above 1 is faster, for a time (`..._seconds...`) below 1 is faster.

Each tree keeps its numba cache in its own __pycache__ folders (NUMBA_CACHE_DIR is unset for the runs),
so each compiles once, in its first round: figures that include compilation (start-up) are high there
(the JSON line keeps every round's value, `base_rounds` and `new_rounds`, beside the medians).
The runs record their bench figures into a temporary cache folder, not into the machine's
~/.cache/csph/bench.json that `csph validate` reads. The last line printed is the comparison as JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def git(*args: str, cwd: Path = REPO) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


# the fields that tell the entries of a bench's JSON apart (the suite's variants, a case's name)
LABEL_FIELDS = ("case", "model", "gradient", "viscous_form", "precision", "polymer_stress_form", "integrator")


def label_of(entry: dict, prefix: str) -> str:
    """An entry's label: its identifying text fields and its thread count."""
    words = "/".join(str(entry[k]) for k in LABEL_FIELDS if isinstance(entry.get(k), str))
    threads = f"{entry['threads']} thread(s)" if "threads" in entry else ""
    return " ".join(w for w in (prefix, words, threads) if w) or "result"


def figures_of(result, prefix: str = "") -> dict[str, dict[str, float]]:
    """{label: {figure: value}} of one bench's JSON: a dict of figures, a list of them (one per thread
    count) or a dict of such lists (the suite's box and table1)."""
    if isinstance(result, list):
        out: dict[str, dict[str, float]] = {}
        for entry in result:
            out.update(figures_of(entry, prefix))
        return out
    if isinstance(result, dict) and any(isinstance(v, list) and v and isinstance(v[0], dict) for v in result.values()):
        out = {}
        for key, value in result.items():
            if isinstance(value, list):
                out.update(figures_of(value, f"{prefix} {key}".strip()))
        return out
    if isinstance(result, dict):
        numbers = {k: float(v) for k, v in result.items()
                   if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "threads"}
        return {label_of(result, prefix): numbers}
    raise ValueError(f"unexpected JSON: {result!r:.200}")


def kind_of(figure: str) -> str:
    if "per_second" in figure:
        return "rate"
    if "seconds" in figure:
        return "time"
    return "count"


def run_once(tree: Path, args: list[str], env: dict) -> dict:
    env = dict(env, PYTHONPATH=os.pathsep.join([str(tree), *filter(None, [os.environ.get("PYTHONPATH")])]))
    out = subprocess.run([sys.executable, "-m", "csph", *args], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        tail = "\n".join((out.stderr or out.stdout).strip().splitlines()[-15:])
        raise SystemExit(f"side_by_side: `csph {' '.join(args)}` on {tree} exited {out.returncode}:\n{tail}")
    lines = out.stdout.strip().splitlines()
    try:
        return figures_of(json.loads(lines[-1]))
    except (IndexError, ValueError) as e:
        raise SystemExit(f"side_by_side: `csph {' '.join(args)}` on {tree} did not print a JSON line last ({e}); "
                         f"give a command that does, such as csph bench") from None


def check_tree(tree: Path, env: dict) -> None:
    """That csph imports from `tree` with it first on PYTHONPATH (not from an installed copy, nor from the
    working folder), as the bench's child processes (`python -c`) import it."""
    env = dict(env, PYTHONPATH=str(tree))
    where = subprocess.run([sys.executable, "-c", "import csph; print(csph.__file__)"], env=env,
                           capture_output=True, text=True)
    if where.returncode != 0 or not Path(where.stdout.strip()).resolve().is_relative_to(tree.resolve()):
        raise SystemExit(f"side_by_side: csph does not import from {tree} ({where.stdout.strip() or where.stderr})")


def describe(tree: Path) -> str:
    """The tree's path and commit, and whether it has uncommitted changes to tracked files."""
    try:
        head = git("rev-parse", "--short", "HEAD", cwd=tree)
        dirty = git("status", "--porcelain", "--untracked-files=no", cwd=tree)
    except (subprocess.CalledProcessError, OSError):
        return str(tree)
    return f"{tree} ({head}{', with uncommitted changes' if dirty else ''})"


def compare(base: list[dict], new: list[dict]) -> list[dict]:
    rows = []
    for label in base[0]:
        if label not in new[0]:
            continue
        for figure in base[0][label]:
            if figure not in new[0][label]:
                continue
            base_rounds = [r[label][figure] for r in base if figure in r.get(label, {})]
            new_rounds = [r[label][figure] for r in new if figure in r.get(label, {})]
            b, n = statistics.median(base_rounds), statistics.median(new_rounds)
            rows.append(dict(label=label, figure=figure, kind=kind_of(figure), base=b, new=n,
                             ratio=n / b if b else None, base_rounds=base_rounds, new_rounds=new_rounds))
    return rows


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--" not in argv:
        raise SystemExit("side_by_side: give the csph arguments after --, e.g. "
                         "python benchmarks/side_by_side.py --base main -- bench --suite --threads 1")
    split = argv.index("--")
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", help="The commit to compare with (checked out with git worktree add).")
    parser.add_argument("--base-tree", type=Path, help="A checkout of the base to use instead.")
    parser.add_argument("--new-tree", type=Path, default=REPO,
                        help="The checkout to compare (default: the one holding this script).")
    parser.add_argument("--rounds", type=int, default=3, help="Runs on each tree (default 3).")
    opts = parser.parse_args(argv[:split])
    args = argv[split + 1:]
    if not args:
        raise SystemExit("side_by_side: no csph arguments after --")
    if opts.rounds < 1:
        raise SystemExit(f"side_by_side: --rounds must be at least 1 (got {opts.rounds})")
    if (opts.base is None) == (opts.base_tree is None):
        raise SystemExit("side_by_side: give one of --base COMMIT or --base-tree PATH")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["PYTHONSAFEPATH"] = "1"
    # a stop by SIGTERM runs the clean-up below (the base's worktree is removed)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    with tempfile.TemporaryDirectory(prefix="csph-side-by-side-") as scratch:
        env["XDG_CACHE_HOME"] = str(Path(scratch) / "cache")
        worktree = None
        if opts.base_tree is not None:
            base_tree = opts.base_tree.resolve()
            base_name = str(base_tree)
        else:
            commit = git("rev-parse", "--verify", f"{opts.base}^{{commit}}")
            worktree = Path(scratch) / "base"
            git("worktree", "add", "--detach", str(worktree), commit)
            base_tree, base_name = worktree, f"{opts.base} ({commit[:10]})"
        try:
            check_tree(base_tree, env)
            new_tree = opts.new_tree.resolve()
            check_tree(new_tree, env)
            new_name = describe(new_tree)
            print(f"base: {base_name}\nnew:  {new_name}\ncommand: csph {' '.join(args)}; {opts.rounds} round(s), "
                  f"base first", flush=True)
            base_runs, new_runs = [], []
            for k in range(opts.rounds):
                for name, tree, runs in (("base", base_tree, base_runs), ("new", new_tree, new_runs)):
                    print(f"round {k + 1}/{opts.rounds}: {name} ...", flush=True)
                    runs.append(run_once(tree, args, env))
        finally:
            if worktree is not None:
                subprocess.run(["git", "worktree", "remove", "--force", str(worktree)], cwd=REPO, capture_output=True)
    rows = compare(base_runs, new_runs)
    missing = sorted(set(base_runs[0]) ^ set(new_runs[0]))
    print(f"\nmedian over {opts.rounds} round(s); ratio = new / base (rate: above 1 is faster; time: below 1 is "
          f"faster; count: the same figure on both)")
    width = max((len(r["label"]) for r in rows), default=10)
    fwidth = max((len(r["figure"]) for r in rows), default=10)
    print(f"{'entry':<{width}}  {'figure':<{fwidth}}  {'kind':<5}  {'base':>11}  {'new':>11}  {'ratio':>7}")
    for r in rows:
        ratio = f"{r['ratio']:.3f}" if r["ratio"] is not None else "-"
        print(f"{r['label']:<{width}}  {r['figure']:<{fwidth}}  {r['kind']:<5}  {r['base']:>11.4g}  {r['new']:>11.4g}  "
              f"{ratio:>7}")
    for label in missing:
        print(f"only on {'base' if label in base_runs[0] else 'new'}: {label}")
    print(json.dumps({"base": base_name, "new": new_name, "rounds": opts.rounds, "arguments": args, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
