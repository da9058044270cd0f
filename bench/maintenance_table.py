"""The maintenance study's tables from a study folder: every policy on the evaluation fleet (the
settings chosen on the development fleet) and condition-based replacement against each
comparator, the manual interval and the intervals 2x and 4x more conservative included.

    python bench/maintenance_table.py study-output

Reads ``study-output/maintenance.json`` (``make study``); prints markdown.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any


def _ci(v: Any, ci: Any, fmt: str = ".3f") -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    text = format(v, fmt)
    if ci and all(c is not None for c in ci):
        text += f" [{format(ci[0], fmt)}, {format(ci[1], fmt)}]"
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", type=Path)
    args = ap.parse_args()
    d = json.loads((args.study / "maintenance.json").read_text())
    sel = d["selection"]
    print(
        f"Evaluation fleet ({d['lives']['evaluation']['n']} lives, mean "
        f"{d['lives']['evaluation']['mean_fh']:.0f} fh); chosen on the development fleet: "
        f"scheduled {sel.get('scheduled_interval_fh')} fh, condition-based p = {sel.get('p')}\n"
    )
    print("| policy | parameter | cost [EUR/fh] | in-flight events per 10^5 fh | life used |")
    print("|---|---|---|---|---|")
    for r in d["policies"]:
        par = r["parameter"]
        p = "—" if par is None or (isinstance(par, float) and math.isnan(par)) else f"{par:g}"
        mark = " (manual)" if r.get("manual") else ""
        mark += " **(chosen on dev.)**" if r.get("selected") else ""
        print(
            f"| {r['name']} | {p}{mark} | {_ci(r['cost_per_fh'], r.get('cost_per_fh_ci'))} | "
            f"{_ci(r['in_flight_events_per_1e5_fh'], r.get('in_flight_events_per_1e5_fh_ci'), '.2f')} | "
            f"{_ci(r['life_used_fraction'], r.get('life_used_fraction_ci'))} |"
        )
    print(
        "\n| condition-based against | its interval [fh] | p | saving [EUR/fh] | saving [share] | in-flight difference per 10^5 fh |"
    )
    print("|---|---|---|---|---|---|")
    for s in d["savings"]:
        if s.get("condition_based_p") is None:
            print(f"| {s['against']} | — | — | {s.get('note', '')} | | |")
            continue
        print(
            f"| {s['against']} | {s['against_parameter_fh']:.0f} | {s['condition_based_p']:g} | "
            f"{_ci(s['saving_eur_per_fh'], s['saving_eur_per_fh_ci'])} | "
            f"{_ci(s['saving_fraction'], s['saving_fraction_ci'], '.2f')} | "
            f"{_ci(s['in_flight_difference_per_1e5_fh'], s['in_flight_difference_per_1e5_fh_ci'], '.2f')} |"
        )


if __name__ == "__main__":
    main()
