"""`python -m experiments.docs` (= `make docs`): rewrite the generated tables of README.md and docs/,
and the index of every committed result (docs/results-index.md).

`--check` rewrites nothing and exits 1 naming each block that differs from the results files.
"""

import argparse
import sys

from experiments.campaign.__main__ import pending_pieces
from experiments.common import results_index
from experiments.docs.blocks import BLOCKS, labels
from experiments.docs.render import run


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m experiments.docs", description=__doc__)
    parser.add_argument("--check", action="store_true", help="compare only; exit 1 if a block is out of date")
    args = parser.parse_args(argv)
    status = run(BLOCKS, labels(), check=args.check)
    code = results_index.today()
    for path in results_index.write(check=args.check, pending=pending_pieces(code=code), code=code):
        print(("out of date: " if args.check else "rewrote: ") + path)
        status = 1 if args.check else status
    return status


if __name__ == "__main__":
    sys.exit(main())
