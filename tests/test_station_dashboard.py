"""The fleet dashboard in a real headless Chromium (as tests/test_report_browser.py drives it):
self-contained, the plan shown, the table sorted by RUL and by risk on a click, a unit's trend
opened on a click and drawn, the screenshot not blank. Skipped only without a chromium."""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any

import matplotlib.image as mpimg
import numpy as np
import pytest

import pcm_phm
from pcm_phm.features.synthetic import synthetic_test_records, write_database
from pcm_phm.station.fleetsim import flight_files, simulated_fleet, unit_records

_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM = next((found for n in _NAMES if (found := shutil.which(n))), None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium binary on PATH (install Debian's chromium, e.g. `make browser`)",
)
_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--window-size=1280,1600", "--virtual-time-budget=10000",
)  # fmt: skip

_CHECK_SCRIPT = """
<script>
window.addEventListener("load", () => {
  const fleet = document.getElementById("fleet");
  const col = (name) => Array.from(fleet.tHead.rows[0].cells).findIndex(c => c.textContent.startsWith(name));
  const values = (i) => Array.from(fleet.tBodies[0].querySelectorAll("tr.unit")).map(tr => {
    const v = tr.children[i].getAttribute("data-v"); return v === "" ? null : parseFloat(v); });
  const units = () => Array.from(fleet.tBodies[0].querySelectorAll("tr.unit")).map(tr => tr.dataset.unit);
  const header = (name) => fleet.tHead.rows[0].cells[col(name)];
  const out = {};
  out.units = units();
  out.hidden_before = Array.from(document.querySelectorAll("tr.trend")).every(t => t.hidden);
  header("RUL median").click(); out.rul_up = values(col("RUL median"));
  header("RUL median").click(); out.rul_down = values(col("RUL median"));
  header("risk").click(); out.risk_up = values(col("risk"));
  const first = fleet.tBodies[0].querySelector("tr.unit");
  first.click();
  const trend = document.getElementById("trend-" + first.dataset.unit);
  out.opened = !trend.hidden;
  const svg = trend.querySelector("svg");
  out.trend_box = svg ? [svg.getBoundingClientRect().width, svg.getBoundingClientRect().height] : null;
  out.trend_points = Array.from(trend.querySelectorAll("polyline")).map(p => p.points.numberOfItems);
  out.trend_dots = trend.querySelectorAll("circle").length;
  out.plan_rows = document.querySelectorAll("#plan tbody tr").length;
  out.plan_title = document.getElementById("plan-title").textContent;
  out.external = document.querySelectorAll("link[href], script[src], img[src]").length;
  out.text = document.body.innerText;
  const pre = document.createElement("pre"); pre.id = "dash-check";
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});
</script>
"""


def _run(*args: str, profile: Path) -> subprocess.CompletedProcess[str]:
    assert CHROMIUM is not None
    return subprocess.run([CHROMIUM, *_FLAGS, f"--user-data-dir={profile}", *args],
                          capture_output=True, text=True, timeout=120, check=True)  # fmt: skip


@pytest.fixture(scope="module")
def page(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    root = tmp_path_factory.mktemp("dashboard")
    training = synthetic_test_records(8, histories=8, healthy_histories=0, step_fh=25.0,
                                      eol_range_fh=(600.0, 1000.0))  # fmt: skip
    write_database(root / "test-db", training, "testing", seed=8)
    fleet = simulated_fleet(5, 41, eol_range_fh=(600.0, 1400.0))
    store = root / "store"
    pcm_phm.fleet_init(store, 70.0, dp_unit="psid", test_db=root / "test-db",
                       units=[u.unit_id for u in fleet] + ["NEW1"], particles=200)  # fmt: skip
    files = [f for u in fleet for f in flight_files(unit_records(u, 330, 41), root / "in", 110)]
    assert not pcm_phm.fleet_ingest(store, files).rejected
    pcm_phm.fleet_update(store)
    status = pcm_phm.fleet_status(store).to_pandas()
    out = pcm_phm.fleet_dashboard(store, root / "fleet.html", next_inspection=700.0)
    text = out.read_text(encoding="utf-8")
    check_copy = root / "fleet_check.html"
    check_copy.write_text(text.replace("</body>", _CHECK_SCRIPT + "</body>"), encoding="utf-8")
    dom = _run("--dump-dom", check_copy.as_uri(), profile=root / "profile-dom").stdout
    match = re.search(r'<pre id="dash-check">(.*?)</pre>', dom, flags=re.S)
    assert match, "the check script did not run: " + dom[-500:]
    shot = root / "screenshot.png"
    _run(f"--screenshot={shot}", out.as_uri(), profile=root / "profile-shot")
    plan = pcm_phm.fleet_plan(store, 700.0).to_pandas()
    return {"check": json.loads(html.unescape(match.group(1))), "status": status, "plan": plan,
            "shot": shot, "html": text}  # fmt: skip


def _sorted_with_blanks_last(values: list[float | None], reverse: bool = False) -> bool:
    numbers = [v for v in values if v is not None]
    blanks_last = all(v is None for v in values[len(numbers) :])
    return blanks_last and numbers == sorted(numbers, reverse=reverse)


def test_the_page_is_self_contained_and_shows_the_plan(page: dict[str, Any]) -> None:
    check = page["check"]
    assert check["external"] == 0 and "http" not in re.sub(r'xmlns="[^"]+"', "", page["html"])
    assert len(page["plan"]) >= 1 and check["plan_rows"] == len(page["plan"])
    assert f"{len(page['plan'])} filter(s) to replace" in check["plan_title"]
    for unit in page["plan"]["unit_id"]:
        assert unit in check["text"]
    assert sorted(check["units"]) == sorted(page["status"]["unit_id"])
    assert "no data" in check["text"]  # the unit without records


def test_the_fleet_table_sorts_by_rul_and_by_risk(page: dict[str, Any]) -> None:
    check = page["check"]
    assert _sorted_with_blanks_last(check["rul_up"])
    assert _sorted_with_blanks_last(check["rul_down"], reverse=True)
    assert _sorted_with_blanks_last(check["risk_up"])
    assert sum(v is not None for v in check["rul_up"]) >= 3  # something to sort
    assert check["rul_up"] != check["rul_down"]


def test_a_click_opens_the_unit_trend_drawn(page: dict[str, Any]) -> None:
    check = page["check"]
    assert check["hidden_before"] and check["opened"]
    width, height = check["trend_box"]
    assert width > 600 and height > 200
    assert check["trend_dots"] > 5 and min(check["trend_points"]) > 5  # dP line and RUL line


def test_the_screenshot_shows_the_page(page: dict[str, Any]) -> None:
    img = mpimg.imread(page["shot"])[..., :3]
    assert img.shape[1] == 1280
    header = np.median(img[:60, :].reshape(-1, 3), axis=0)
    assert np.all(header < 0.3)  # the dark title bar (#263238)
    body = img[200:800]
    assert body.std() > 0.05 and (body.mean(axis=2) < 0.5).mean() > 0.005  # text drawn
