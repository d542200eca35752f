#!/usr/bin/env python
"""Write docs/case-reference.md from the case schema (csph/case/schema.py).

    python scripts/gen_case_reference.py          # write the file
    python scripts/gen_case_reference.py --check  # exit 1 if the file is out of date
"""

from __future__ import annotations

import sys
from pathlib import Path

from csph.case.reference import render_reference

TARGET = Path(__file__).resolve().parents[1] / "docs" / "case-reference.md"


def main(argv: list[str]) -> int:
    text = render_reference()
    if "--check" in argv:
        current = TARGET.read_text(encoding="utf-8") if TARGET.exists() else ""
        if current != text:
            print(f"{TARGET} is out of date; run python scripts/gen_case_reference.py", file=sys.stderr)
            return 1
        return 0
    TARGET.write_text(text, encoding="utf-8")
    print(f"wrote {TARGET}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
