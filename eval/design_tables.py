"""The tables of docs/designs.md from a designs run: ``python -m eval.design_tables RUN_DIR``.

Per metric, one row per design and one column per condition: the mean over the starts and,
for a design built on another (``<base>+adaptation``, ``<base>+<rule>``, ``<base>+residual``:
its base is the longest other design its name extends), the range over the starts of the
ratio to its base on the same start. Diverged episodes are counted, never averaged. A design
trained over several seeds is one design per seed (``<name>-s<seed>``, :data:`SEED_SUFFIX`):
a row for each, then a row of their mean (the mean over the seeds of each seed's mean; its
ratios range over every seed and start), so that the spread over the seeds is in the table.
"""

from __future__ import annotations

import argparse
import math
import re
from collections import defaultdict
from pathlib import Path

from eval.records import read_episodes

__all__ = ["SEED_SUFFIX", "design_tables", "main"]

#: the suffix of one training seed's design: ``friction-lc+adaptation+residual-payload-s1``
SEED_SUFFIX = re.compile(r"-s(\d+)$")

#: the metrics of the tables, and whether each is the mean with ratios (else a count or a mean)
_ROWS = (("energy_rmse", True), ("constraint_rmse", True), ("cycle_reached", False), ("floquet_max", False))


def _base(design: str, designs: list[str]) -> str | None:
    bases = [d for d in designs if design.startswith(d + "+")]
    return max(bases, key=len) if bases else None


def _g(value: float) -> str:
    return f"{value:.3g}"


def _cell(metric: str, ratios: bool, members: list[str], condition: str, records: list[dict], value: dict,
          diverged: dict, designs: list[str]) -> str:
    """One cell: a design's, or the mean of its seeds' designs (``members``)."""
    runs = [r for r in records if r["design"] in members and r["condition"] == condition]
    members = [d for d in members if any(r["design"] == d for r in runs)]  # those that ran under it
    per_seed = [value[metric, d, condition] for d in members]
    div = sum(diverged[d, condition] for d in members)
    note = f" ({div} div.)" if div else ""
    if metric == "cycle_reached":
        return _g(sum(sum(own.values()) for own in per_seed) / len(members)) + note
    means = [sum(own.values()) / len(own) for own in per_seed if own]
    if not means:
        return "–" + note
    known = sum(len(own) for own in per_seed)
    text = _g(sum(means) / len(means)) + (f" ({known}/{len(runs)})" if metric == "floquet_max" else "") + note
    base = _base(members[0], designs)
    reference = value[metric, base, condition] if ratios and base else {}
    pairs = [own[s] / reference[s] for own in per_seed for s in own if reference.get(s)]
    if pairs and all(math.isfinite(p) for p in pairs):
        text += f" [{_g(min(pairs))}–{_g(max(pairs))}×]"
    return text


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
    ran = {(r["design"], r["condition"]) for r in records}  # a design may run under some conditions only
    seeded = defaultdict(list)  # a design over seeds -> its seeds' designs
    for design in designs:
        if SEED_SUFFIX.search(design):
            seeded[SEED_SUFFIX.sub("", design)].append(design)
    last_seed = {members[-1]: name for name, members in seeded.items() if len(members) > 1}
    lines = ["| design | " + " | ".join(conditions) + " |", "|---|" + "---|" * len(conditions)]
    for metric, ratios in _ROWS:
        title = {"cycle_reached": "cycle reached (of the starts)",
                 "floquet_max": "floquet_max (mean of those estimated)"}.get(metric, metric)
        lines.append(f"| **{title}** |" + " |" * len(conditions))
        for design in designs:
            rows = [(design, [design])]
            if design in last_seed:
                name = last_seed[design]
                rows.append((f"{name} (mean of {len(seeded[name])} seeds)", seeded[name]))
            for label, members in rows:
                cells = [_cell(metric, ratios, members, c, records, value, diverged, designs)
                         if any((d, c) in ran for d in members) else "–" for c in conditions]
                lines.append(f"| {label} | " + " | ".join(cells) + " |")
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
