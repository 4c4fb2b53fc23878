"""``lc-eval``: evaluate limit-cycle controllers (not yet available)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print("lc-eval: not yet available (the evaluation runner is a planned feature)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
