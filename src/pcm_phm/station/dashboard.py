"""``fleet dashboard``: one self-contained HTML page of the fleet (inline CSS, JS and SVG).

The page holds the replacement plan for the next inspection, the fleet table (sortable by any
column, RUL and risk included: click a header) and, under each unit's row (click it), its
trend: the monitored dP of every block with the filtered dP and the failure dP above, the RUL
median with its 5-95 % band below, the detection and ``replace_before`` marked. No file beside
it, no network: it opens from a mail attachment. It reads the store only (WAL: while an update
writes).
"""

from __future__ import annotations

import html
import math
from typing import Any

import numpy as np
import pandas as pd

from pcm_phm._version import __version__
from pcm_phm.station.plan import records
from pcm_phm.station.store import now_iso

COLOURS = {
    "replace_now": "#c62828", "replace_at_inspection": "#ef6c00", "monitor": "#f9a825",
    "no_alarm": "#2e7d32", "baseline": "#78909c", "no_data": "#b0bec5",
}  # fmt: skip
LABELS = {
    "replace_now": "replace now", "replace_at_inspection": "replace at inspection",
    "monitor": "alarm, monitor", "no_alarm": "no alarm", "baseline": "learning baseline",
    "no_data": "no data",
}  # fmt: skip
MAX_POINTS = 150  # per trend series (evenly thinned beyond)

CSS = """
body{font:13px/1.4 system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:0;color:#222}
header{background:#263238;color:#fff;padding:14px 24px}
header h1{font-size:20px;margin:0 0 4px}
main{padding:8px 16px 40px}
h2{font-size:17px;margin:22px 0 8px;border-bottom:1px solid #ddd;padding-bottom:4px}
table{border-collapse:collapse;width:100%}
th,td{padding:3px 6px;border-bottom:1px solid #eee;text-align:right;white-space:nowrap}
th{background:#f5f5f5;position:sticky;top:0;cursor:pointer;user-select:none}
th.sorted-asc::after{content:" \\25B2"} th.sorted-desc::after{content:" \\25BC"}
td.l,th.l{text-align:left}
tr.unit:hover{background:#fafafa;cursor:pointer}
tr.trend td{text-align:left;background:#fcfcfc;padding:6px 8px 14px}
.badge{display:inline-block;border-radius:10px;padding:1px 9px;color:#fff;font-size:12px}
.counts .badge{margin-right:6px}
.note{color:#666;font-size:12px}
svg text{font-size:10px;fill:#444}
"""

JS = """
function cellValue(tr, i) {
  const td = tr.children[i];
  const v = td.getAttribute('data-v');
  if (v === null) return td.textContent.trim();
  const x = parseFloat(v);
  return isNaN(x) ? null : x;
}
function sortTable(th) {
  const table = th.closest('table');
  const i = Array.from(th.parentNode.children).indexOf(th);
  const asc = !th.classList.contains('sorted-asc');
  table.querySelectorAll('th').forEach(h => h.classList.remove('sorted-asc', 'sorted-desc'));
  th.classList.add(asc ? 'sorted-asc' : 'sorted-desc');
  const body = table.tBodies[0];
  const units = Array.from(body.querySelectorAll('tr.unit'));
  units.sort((a, b) => {
    const x = cellValue(a, i), y = cellValue(b, i);
    if (x === null && y === null) return 0;
    if (x === null) return 1;  // no value: always last
    if (y === null) return -1;
    const c = (typeof x === 'number' && typeof y === 'number') ? x - y : String(x).localeCompare(String(y));
    return asc ? c : -c;
  });
  units.forEach(tr => { body.appendChild(tr); const t = document.getElementById('trend-' + tr.dataset.unit); if (t) body.appendChild(t); });
}
document.querySelectorAll('th').forEach(th => th.addEventListener('click', () => sortTable(th)));
document.querySelectorAll('tr.unit').forEach(tr => tr.addEventListener('click', () => {
  const t = document.getElementById('trend-' + tr.dataset.unit);
  if (t) t.hidden = !t.hidden;
}));
"""


def _fmt(v: Any, digits: int = 0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "–"
    return f"{v:,.{digits}f}" if isinstance(v, float | int) else html.escape(str(v))


def _cell(v: Any, digits: int = 0, left: bool = False) -> str:
    num = isinstance(v, float | int) and not isinstance(v, bool)
    data = f' data-v="{v!r}"' if num and math.isfinite(float(v)) else (' data-v=""' if num else "")
    return f"<td{' class=l' if left else ''}{data}>{_fmt(v, digits)}</td>"


def _badge(decision: str) -> str:
    return (f'<span class="badge" style="background:{COLOURS.get(decision, "#999")}">'
            f"{html.escape(LABELS.get(decision, decision))}</span>")  # fmt: skip


def _thin(*arrays: Any) -> list[Any]:
    n = len(arrays[0])
    if n <= MAX_POINTS:
        return list(arrays)
    idx = np.unique(np.linspace(0, n - 1, MAX_POINTS).round().astype(int))
    return [np.asarray(a)[idx] for a in arrays]


def _poly(x: Any, y: Any, sx: Any, sy: Any) -> str:
    return " ".join(f"{sx(a):.1f},{sy(b):.1f}" for a, b in zip(x, y, strict=True)
                    if math.isfinite(a) and math.isfinite(b))  # fmt: skip


def trend_svg(unit: str, blocks: pd.DataFrame, rows: pd.DataFrame, failure_dp_pa: float,
              status: Any) -> str:  # fmt: skip
    """The unit's trend on one flight-hour axis: the monitored dP of every block (dots), the
    filtered dP (line) and the failure dP [kPa, log scale] above; the RUL median and its 5-95 %
    band [fh] below; the alarm and ``replace_before`` marked."""
    w, h, left, gap = 720, 250, 56, 22
    top_h = bot_h = (h - 3 * gap) / 2
    t_all = np.r_[blocks["time_fh"].to_numpy(float), rows["time_fh"].to_numpy(float)]
    if t_all.size == 0:
        return '<p class="note">no block yet</p>'
    t0, t1 = float(t_all.min()), float(t_all.max())
    before = float(status["replace_before_fh"])
    t1 = max(t1, before) if math.isfinite(before) and before < t1 + 0.5 * (t1 - t0) else t1
    t1 = t1 if t1 > t0 else t0 + 1.0

    def sx(t: float) -> float:
        return left + (t - t0) / (t1 - t0) * (w - left - 10)

    bt, bz, bh = _thin(blocks["time_fh"].to_numpy(float), blocks["dp_pa"].to_numpy(float) / 1e3,
                       blocks["hi_pa"].to_numpy(float) / 1e3)  # fmt: skip
    seen = [v for v in bz if math.isfinite(v) and v > 0]
    zmax = max([failure_dp_pa / 1e3 * 1.1, *seen])
    zmin = max(min([*seen, zmax / 10.0]) * 0.8, zmax / 1e3)

    def sy1(z: float) -> float:
        frac = math.log(min(max(z, zmin), zmax) / zmin) / math.log(zmax / zmin)
        return gap + top_h - frac * top_h

    rt, rm, r5, r95 = _thin(*(rows[c].to_numpy(float) for c in
                              ("time_fh", "rul_median_fh", "rul_p05_fh", "rul_p95_fh")))  # fmt: skip
    finite = [v for v in r95 if math.isfinite(v)]
    rmax = max(finite) * 1.05 if finite else 1.0

    def sy2(r: float) -> float:
        return 2 * gap + top_h + bot_h - min(r, rmax) / rmax * bot_h

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
           f'role="img" aria-label="trend of {html.escape(unit)}">']  # fmt: skip
    y_fail = sy1(failure_dp_pa / 1e3)
    out.append(f'<line x1="{left}" x2="{w - 10}" y1="{y_fail:.1f}" y2="{y_fail:.1f}" '
               'stroke="#c62828" stroke-dasharray="4 3"/>')  # fmt: skip
    out.append(
        f'<text x="{left + 4}" y="{y_fail - 3:.1f}">failure dP {failure_dp_pa / 1e3:.0f} kPa</text>'
    )
    out += [f'<circle cx="{sx(a):.1f}" cy="{sy1(b):.1f}" r="1.6" fill="#546e7a"/>'
            for a, b in zip(bt, bz, strict=True) if math.isfinite(b)]  # fmt: skip
    out.append(
        f'<polyline fill="none" stroke="#1565c0" stroke-width="1.5" points="{_poly(bt, bh, sx, sy1)}"/>'
    )
    ok = [i for i in range(len(rt)) if math.isfinite(r5[i]) and math.isfinite(r95[i])]
    if ok:
        band = [(sx(rt[i]), sy2(r95[i])) for i in ok] + [(sx(rt[i]), sy2(r5[i])) for i in ok[::-1]]
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in band)
        out.append(f'<polygon points="{pts}" fill="#90caf9" fill-opacity="0.5" stroke="none"/>')
        out.append(
            f'<polyline fill="none" stroke="#0d47a1" stroke-width="1.5" points="{_poly(rt, rm, sx, sy2)}"/>'
        )
    det = float(status["detection_time_fh"])
    if math.isfinite(det):
        out.append(f'<line x1="{sx(det):.1f}" x2="{sx(det):.1f}" y1="{gap}" y2="{h - gap}" '
                   'stroke="#ef6c00" stroke-dasharray="2 2"/>')  # fmt: skip
        out.append(f'<text x="{sx(det) + 3:.1f}" y="{gap + 10}">alarm {det:,.0f} fh</text>')
    if math.isfinite(before) and before <= t1:
        y0 = 2 * gap + top_h
        out.append(f'<line x1="{sx(before):.1f}" x2="{sx(before):.1f}" y1="{y0}" y2="{h - gap}" '
                   'stroke="#c62828" stroke-width="1.5"/>')  # fmt: skip
        out.append(f'<text x="{sx(before) - 120:.1f}" y="{y0 + 10}">replace before '
                   f"{before:,.0f} fh</text>")  # fmt: skip
    for label, y0, y1, top, bottom in (
        ("dP [kPa]", gap, gap + top_h, zmax, zmin),
        ("RUL [fh]", 2 * gap + top_h, h - gap, rmax, 0.0),
    ):
        out.append(f'<rect x="{left}" y="{y0}" width="{w - left - 10}" height="{y1 - y0:.1f}" '
                   'fill="none" stroke="#bbb"/>')  # fmt: skip
        out.append(f'<text x="4" y="{y0 + 10}">{label}</text><text x="4" y="{y0 + 22}">{top:,.0f}</text>'
                   f'<text x="4" y="{y1:.1f}">{bottom:,.0f}</text>')  # fmt: skip
    out.append(f'<text x="{left}" y="{h - 4}">{t0:,.0f} fh</text>'
               f'<text x="{w - 60}" y="{h - 4}">{t1:,.0f} fh</text></svg>')  # fmt: skip
    return "".join(out)


def sparkline(blocks: pd.DataFrame, failure_dp_pa: float, colour: str) -> str:
    """A 120 x 24 px line of the monitored dP (log scale, a tenth of the failure dP to it)."""
    (t, z) = _thin(blocks["time_fh"].to_numpy(float), blocks["dp_pa"].to_numpy(float))
    if len(t) < 2:
        return ""
    t0, t1 = float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0
    lo = failure_dp_pa / 10.0

    def y(b: float) -> float:
        return 23 - math.log10(min(max(b, lo), failure_dp_pa) / lo) * 22

    pts = _poly(t, z, lambda a: 1 + (a - t0) / (t1 - t0) * 118, y)
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="120" height="24">'
            f'<polyline fill="none" stroke="{colour}" stroke-width="1.3" points="{pts}"/></svg>')  # fmt: skip


def render(
    title: str,
    fleet: pd.DataFrame,
    plan: pd.DataFrame,
    risks: list[float],
    rows: pd.DataFrame,
    blocks: pd.DataFrame,
    failure_dp_pa: float,
    inspection_note: str,
) -> str:
    """The page (:mod:`module docstring <pcm_phm.station.dashboard>`)."""
    counts = fleet["decision"].value_counts()
    badges = "".join(f"{_badge(d)} {int(counts.get(d, 0))} " for d in COLOURS if counts.get(d, 0))
    data_until = fleet["data_until_fh"].max() if len(fleet) else math.nan
    parts = [
        "<!DOCTYPE html><html lang=en><head><meta charset=utf-8>",
        f"<title>{html.escape(title)}</title><style>{CSS}</style></head><body>",
        f"<header><h1>{html.escape(title)}</h1><div>{len(fleet)} units · records up to "
        f"{_fmt(float(data_until))} fh · generated {now_iso()} by pcm-phm {__version__}</div></header>",
        f'<main><div class="counts" id="counts">{badges}</div>',
        f'<h2 id="plan-title">Replacement plan: {len(plan)} filter(s) to replace</h2>',
        f'<p class="note">{html.escape(inspection_note)} A filter is due when its replace-before '
        "time (time + the RUL's 5th percentile: a 5 % risk of reaching the failure dP first) falls "
        "before the inspection; its risk is P(end of life before the inspection) if it is not "
        "replaced sooner.</p>",
    ]  # fmt: skip
    if len(plan):
        parts.append('<table id="plan"><thead><tr><th class=l>unit</th><th>next inspection [fh]</th>'
                     "<th>replace before [fh]</th><th>RUL p05 [fh]</th><th>RUL median [fh]</th>"
                     "<th>risk before inspection</th><th class=l>decision</th></tr></thead><tbody>")  # fmt: skip
        for p in records(plan):
            parts.append(
                f"<tr>{_cell(str(p['unit_id']), left=True)}{_cell(p['next_inspection_fh'])}"
                f"{_cell(p['replace_before_fh'])}{_cell(p['rul_p05_fh'])}"
                f"{_cell(p['rul_median_fh'])}{_cell(p['risk_before_inspection'], 3)}"
                f"<td class=l>{_badge(str(p['decision']))}</td></tr>"
            )
        parts.append("</tbody></table>")
    else:
        parts.append('<p id="plan">No filter is due before the next inspection.</p>')
    parts.append(
        '<h2>Fleet</h2><p class="note">Click a column to sort, a unit to show its trend.</p>'
        '<table id="fleet"><thead><tr><th class=l>unit</th><th>element</th>'
        "<th>records up to [fh]</th><th class=l>decision</th><th>RUL median [fh]</th>"
        "<th>RUL p05 [fh]</th><th>replace before [fh]</th><th>risk before inspection</th>"
        "<th>detected at [fh]</th><th class=l>dP trend</th></tr></thead><tbody>"
    )
    by_unit_rows = dict(tuple(rows.groupby("unit_id"))) if len(rows) else {}
    by_unit_blocks = dict(tuple(blocks.groupby("unit_id"))) if len(blocks) else {}
    empty_r, empty_b = rows.iloc[:0], blocks.iloc[:0]
    for s, risk in zip(records(fleet), risks, strict=True):
        unit, element, decision = str(s["unit_id"]), int(s["element"]), str(s["decision"])
        r = by_unit_rows.get(unit, empty_r)
        b = by_unit_blocks.get(unit, empty_b)
        r, b = r[r["element"] == element], b[b["element"] == element]
        uid = html.escape(unit)
        parts.append(
            f'<tr class="unit" data-unit="{uid}">{_cell(unit, left=True)}{_cell(element)}'
            f"{_cell(s['data_until_fh'])}<td class=l>{_badge(decision)}</td>"
            f"{_cell(s['rul_median_fh'])}{_cell(s['rul_p05_fh'])}{_cell(s['replace_before_fh'])}"
            f"{_cell(float(risk), 3)}{_cell(s['detection_time_fh'])}"
            f"<td class=l>{sparkline(b, failure_dp_pa, COLOURS.get(decision, '#999'))}</td></tr>"
            f'<tr class="trend" id="trend-{uid}" hidden><td colspan="10">'
            f"{trend_svg(unit, b, r, failure_dp_pa, s)}</td></tr>"
        )
    parts.append(f"</tbody></table></main><script>{JS}</script></body></html>")
    return "".join(parts)
