"""Print a study's side-by-side tables (method and every baseline, each fleet, PHME20) as Markdown.

python bench/results_tables.py study-output
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from pcm_phm.report.baselines import markdown_tables

if __name__ == "__main__":
    folder = Path(sys.argv[1] if len(sys.argv) > 1 else "study-output")
    print(markdown_tables(json.loads((folder / "metrics.json").read_text(encoding="utf-8"))))
