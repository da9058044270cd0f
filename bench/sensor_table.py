"""Print a study's sensor design table (development fleet) and its recommended sensors on the
evaluation fleet as Markdown (``sensor_study.json``, ``sensor_evaluation.json``).

python bench/sensor_table.py study-output
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def _ci(row: dict[str, Any], key: str) -> str:
    v, ci = row.get(key), row.get(f"{key}_ci")
    if not isinstance(v, int | float):
        return "—"
    return f"{v:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else f"{v:.3f}"


def table(rows: list[dict[str, Any]]) -> str:
    head = (
        "| feature | sensor | range [bar] | procedure | TEB [% FS] | detection [of critical] "
        "| RA at the λ points | false alarms (upper 95 %) | 90 % coverage |\n"
        "|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    order = sorted(rows, key=lambda r: (r["feature"] != "F_co", r["teb_fs"], r["procedure"]))
    for r in order:
        fa, up = r.get("false_alarm_rate"), r.get("false_alarm_rate_upper95")
        lines.append(
            f"| {r['feature']} | {r['sensor']} | {r['range_bar']:g} | {r['procedure']} "
            f"| {r['teb_pct_fs']:.3g} | {_ci(r, 'detection_degradation_median')} "
            f"| {_ci(r, 'ra_lambda')} | {fa:.3f} ({up:.3f}) | {r['coverage_90']:.3f} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "study-output")
    study = json.loads((folder / "sensor_study.json").read_text(encoding="utf-8"))
    print(f"Development fleet, {study['particles']} particles\n")
    print(table(study["rows"]))
    for rec in study["recommendations"]:
        verdict = "meets the goals" if rec["meets_goals"] else f"nearest, misses {rec['missed_by']}"
        print(f"\n{rec['feature']}: {rec['sensor']} 0-{rec['range_pa'] / 1e5:g} bar "
              f"{rec['procedure']} ({verdict})")  # fmt: skip
    held = folder / "sensor_evaluation.json"
    if held.is_file():
        print("\nEvaluation fleet (the recommendations, read once)\n")
        print(table(json.loads(held.read_text(encoding="utf-8"))["rows"]))
