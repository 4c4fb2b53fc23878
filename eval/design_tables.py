"""The tables of docs/designs.md from a designs run: ``python -m eval.design_tables RUN_DIR``.

Per metric, one row per design and one column per condition: the mean over the starts and,
for a design built on another (``<base>+adaptation``, ``<base>+<rule>``, ``<base>+residual``:
its base is the longest other design its name extends), the range over the starts of the
ratio to its base on the same start. Diverged episodes are counted, never averaged.
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from pathlib import Path

from eval.records import read_episodes

__all__ = ["design_tables", "main"]

#: the metrics of the tables, and whether each is the mean with ratios (else a count or a mean)
_ROWS = (("energy_rmse", True), ("constraint_rmse", True), ("cycle_reached", False), ("floquet_max", False))


def _base(design: str, designs: list[str]) -> str | None:
    bases = [d for d in designs if design.startswith(d + "+")]
    return max(bases, key=len) if bases else None


def _g(value: float) -> str:
    return f"{value:.3g}"


def design_tables(out_dir: Path, plant: str | None = None) -> str:
    """The markdown table of the run in ``out_dir`` (its ``episodes.jsonl``), of one plant's
    designs (its plant and residual ids) if ``plant`` is given."""
    from lc_envs.registration import plant_id

    records = [r for r in read_episodes(Path(out_dir) / "episodes.jsonl") if r.get("design") and r.get("condition")
               and (plant is None or plant_id(r["env"]) == plant)]
    if not records:
        raise ValueError(f"{out_dir} holds no episode of a design comparison (records with design and condition)"
                         + ("" if plant is None else f" of {plant}"))
    designs = list(dict.fromkeys(r["design"] for r in records))
    conditions = list(dict.fromkeys(r["condition"] for r in records))
    value = defaultdict(dict)  # (metric, design, condition) -> {seed: value}
    diverged = defaultdict(int)
    for r in records:
        m = r["metrics"]
        if m.get("diverged"):
            diverged[r["design"], r["condition"]] += 1
            continue
        for metric, _ in _ROWS:
            if m.get(metric) is not None:
                value[metric, r["design"], r["condition"]][r["seed"]] = float(m[metric])
    lines = ["| design | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for metric, ratios in _ROWS:
        title = {"cycle_reached": "cycle reached (of the starts)",
                 "floquet_max": "floquet_max (mean of those estimated)"}.get(metric, metric)
        lines.append(f"| **{title}** |" + " |" * len(conditions))
        for design in designs:
            base = _base(design, designs)
            cells = []
            for condition in conditions:
                own = value[metric, design, condition]
                runs = sum(1 for r in records if r["design"] == design and r["condition"] == condition)
                note = f" ({diverged[design, condition]} div.)" if diverged[design, condition] else ""
                if metric == "cycle_reached":
                    cells.append(f"{int(sum(own.values()))}{note}")
                    continue
                if not own:
                    cells.append("–" + note)
                    continue
                mean = sum(own.values()) / len(own)
                cell = _g(mean) + (f" ({len(own)}/{runs})" if metric == "floquet_max" else "") + note
                reference = value[metric, base, condition] if ratios and base else {}
                pairs = [own[s] / reference[s] for s in own if reference.get(s)]
                if pairs and all(math.isfinite(p) for p in pairs):
                    cell += f" [{_g(min(pairs))}–{_g(max(pairs))}×]"
                cells.append(cell)
            lines.append(f"| {design} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.design_tables", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="the output directory of lc-eval --scenario designs-...")
    parser.add_argument("--plant", default=None, help="only this plant id's designs (designs-robots holds two)")
    args = parser.parse_args(argv)
    try:
        print(design_tables(args.run_dir, args.plant))
    except ValueError as err:
        parser.error(str(err))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
