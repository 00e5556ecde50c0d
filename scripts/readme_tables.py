"""Rewrite the README's results tables (Table I, Table II) from the committed tables' csv files.

Each table sits between ``<!-- table1 -->`` and ``<!-- /table1 -->`` (``table2`` likewise) in README.md; its
numbers come from ``results/tables/<table>/table_methods.csv`` (written by ``quasinav-aggregate``). Run it after
regenerating a table; ``--check`` changes nothing and exits 1 if the README is out of date (a test runs it).

    python scripts/readme_tables.py
    python scripts/readme_tables.py --check
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from quasinav.analysis.readme_tables import BLOCKS, replace_blocks

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--readme", type=Path, default=ROOT / "README.md")
    parser.add_argument("--check", action="store_true", help="exit 1 if the README differs; write nothing")
    args = parser.parse_args(argv)
    text = args.readme.read_text()
    blocks = [b for b in BLOCKS if (ROOT / b.csv).is_file()]
    for b in BLOCKS:
        if b not in blocks:
            print(f"{b.name}: left as it is ({b.csv} does not exist yet)")
    updated = replace_blocks(text, blocks, ROOT)
    if args.check:
        stale = updated != text
        print(f"{args.readme}: {'out of date: run python scripts/readme_tables.py' if stale else 'up to date'}")
        return int(stale)
    args.readme.write_text(updated)
    print(f"rewrote {', '.join(b.name for b in blocks)} in {args.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
