"""``lc-train``: train Stable-Baselines3 residual policies (not yet available)."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    print("lc-train: not yet available (residual RL training is a planned feature)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
