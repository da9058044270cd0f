"""The HTML report: reading a study folder, goals, formatting, missing figures, escaping."""

from __future__ import annotations

import json
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from pcm_phm.errors import InputError
from pcm_phm.report import REPORT_FIGURES, REQUIRED_FEATURE_KEYS, render_report
from pcm_phm.report.figures import make_report_figures
from pcm_phm.report.html import (
    FEATURES,
    GOALS,
    Goal,
    flatten_config,
    format_interval,
    format_seconds,
    format_value,
    format_with_interval,
    goal_summary,
    load_study,
    metric_spec,
    phme20_tables,
    png_size,
    timing_rows,
)
from pcm_phm.report.sample import OWN_FIGURES, STAGE_FIGURES, sample_metrics, write_sample_study


class _Images(HTMLParser):
    """Collects the ``src`` of every ``<img>`` and the text of the page."""

    def __init__(self) -> None:
        super().__init__()
        self.srcs: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "img":
            self.srcs.append(dict(attrs)["src"] or "")

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _parse(path: Path) -> _Images:
    parser = _Images()
    parser.feed(path.read_text(encoding="utf-8"))
    return parser


def _write_metrics(study: Path, metrics: dict) -> None:
    (study / "metrics.json").write_text(json.dumps(metrics), encoding="utf-8")


@pytest.fixture(scope="module")
def sample_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    study = tmp_path_factory.mktemp("study")
    write_sample_study(study, seed=3, omit_figures=["ra_F_AS", "prognosis_F_co"])
    render_report(study)
    return study


def test_report_figure_names_are_unique_pngs() -> None:
    names = list(REPORT_FIGURES.values())
    assert len(set(names)) == len(names)
    assert all(re.fullmatch(r"[A-Za-z0-9_]+\.png", n) for n in names)
    for feature in FEATURES:  # each per-feature figure exists for both features
        for stem in ("detection", "prognosis", "ra", "alpha_lambda"):
            assert f"{stem}_{feature}" in REPORT_FIGURES


def test_every_image_points_to_an_existing_png(sample_study: Path) -> None:
    page = _parse(sample_study / "report.html")
    present = {k for k in STAGE_FIGURES if k not in ("ra_F_AS", "prognosis_F_co")}
    present |= set(OWN_FIGURES)
    assert sorted(page.srcs) == sorted(f"figures/{REPORT_FIGURES[k]}" for k in present)
    for src in page.srcs:
        assert not src.startswith(("/", "file:"))  # relative paths only
        assert png_size(sample_study / src) is not None


def test_missing_figures_are_listed_not_broken(sample_study: Path) -> None:
    html = (sample_study / "report.html").read_text(encoding="utf-8")
    page = _parse(sample_study / "report.html")
    for key in ("ra_F_AS", "prognosis_F_co"):
        name = REPORT_FIGURES[key]
        assert f"figures/{name}" not in page.srcs
        assert f'id="fig-{key}"' in html and f"<code>figures/{name}</code>" in html
    assert "2 figures missing" in " ".join(" ".join(page.text).split())


def test_key_text_and_paper_values_present(sample_study: Path) -> None:
    text = " ".join(" ".join(_parse(sample_study / "report.html").text).split())
    metrics = json.loads((sample_study / "metrics.json").read_text())
    for feature in FEATURES:
        ra = metrics["features"][feature]["ra_mean"]
        assert f"{100 * ra:.1f} %" in text
    for needle in (
        "78.2 %",
        "75.1 %",
        "< 40 % of critical",
        "Filter characteristic (Fig. 2)",
        "Feature ranking",
        "PHME20",
        "Timings",
        "Configuration",
        "Versions",
        "dp_over_mu_q",
        "Synthetic sample data",
    ):
        assert needle in text, needle


def test_ranking_rows_ordered_by_score(sample_study: Path) -> None:
    html = (sample_study / "report.html").read_text(encoding="utf-8")
    ranking = json.loads((sample_study / "ranking.json").read_text())
    table = html[html.index('<table class="ranking">') :]
    table = table[: table.index("</table>")]
    shown = re.findall(r"<td><strong>([^<]+)</strong></td>", table)
    expected = [r["feature"] for r in sorted(ranking, key=lambda r: r["score"], reverse=True)]
    assert shown == expected
    # one precision per column: the criteria with 3 decimals, the Fisher ratio with 1
    best = max(ranking, key=lambda r: r["score"])
    assert f'<td class="num">{best["monotonicity"]:.3f}</td>' in table
    assert f'<td class="num">{best["fisher"]:.1f}</td>' in table


def test_atomic_write_leaves_no_temporary_and_overwrites(tmp_path: Path) -> None:
    write_sample_study(tmp_path, seed=1, phme20=False)
    first = render_report(tmp_path, own_figures=False)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    metrics["features"]["F_co"]["ra_mean"] = 0.6123
    _write_metrics(tmp_path, metrics)
    second = render_report(tmp_path, own_figures=False)
    assert first == second == tmp_path / "report.html"
    assert "61.2 %" in second.read_text(encoding="utf-8")
    assert not [p.name for p in tmp_path.rglob("*.tmp")]
    assert "PHME20 filter clogging" not in second.read_text(encoding="utf-8")
    # own figures not requested: none written
    assert not (tmp_path / "figures" / REPORT_FIGURES["results_vs_paper"]).exists()


def test_missing_metrics_is_a_clear_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError) as info:
        render_report(tmp_path)
    assert info.value.field == "metrics.json"
    assert "pcm-phm study" in str(info.value)
    assert not (tmp_path / "report.html").exists()
    with pytest.raises(InputError) as info:
        render_report(tmp_path / "nowhere")
    assert info.value.field == "study_dir"


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda m: m.pop("features"), "metrics.json:features"),
        (lambda m: m["features"].pop("F_AS"), "metrics.json:features.F_AS"),
        (
            lambda m: m["features"]["F_co"].pop("coverage_90"),
            "metrics.json:features.F_co.coverage_90",
        ),
        (
            lambda m: m["features"]["F_co"].update(coverage_90=91.0),
            "metrics.json:features.F_co.coverage_90",
        ),
        (
            lambda m: m["features"]["F_AS"].update(ra_mean=78.2),
            "metrics.json:features.F_AS.ra_mean",
        ),
        (
            lambda m: m["features"]["F_AS"].update(false_alarm_rate="low"),
            "metrics.json:features.F_AS.false_alarm_rate",
        ),
    ],
)
def test_malformed_metrics_name_the_field(tmp_path: Path, mutate, field: str) -> None:
    metrics = sample_metrics(0)
    mutate(metrics)
    _write_metrics(tmp_path, metrics)
    with pytest.raises(InputError) as info:
        render_report(tmp_path)
    assert info.value.field == field
    assert not (tmp_path / "report.html").exists()


def test_invalid_json_and_ranking_are_input_errors(tmp_path: Path) -> None:
    (tmp_path / "metrics.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(InputError, match="line 1"):
        load_study(tmp_path)
    _write_metrics(tmp_path, sample_metrics(0))
    (tmp_path / "ranking.json").write_text('{"feature": "F_co"}', encoding="utf-8")
    with pytest.raises(InputError) as info:
        load_study(tmp_path)
    assert info.value.field == "ranking.json"


def test_minimal_study_renders_with_nulls_and_without_optional_files(tmp_path: Path) -> None:
    features = {f: dict.fromkeys(REQUIRED_FEATURE_KEYS) for f in FEATURES}
    features["F_co"]["ra_lambda"] = 0.93
    _write_metrics(tmp_path, {"features": features, "config": {"quick": True}})
    out = render_report(tmp_path)
    text = " ".join(" ".join(_parse(out).text).split())
    assert "Quick run." in text and "Synthetic sample data" not in text
    assert "1 of 10 goals met, 9 not available" in text
    assert "Ranking missing" in text
    assert "No timings recorded" in text
    page = _parse(out)
    assert page.srcs == ["figures/report_results_vs_paper.png"]  # only the report's own figure


def test_autoescape_of_user_strings(tmp_path: Path) -> None:
    metrics = sample_metrics(0)
    metrics["config"]["note"] = "<script>alert(1)</script>"
    metrics["versions"]["<b>pkg</b>"] = "1 & 2"
    _write_metrics(tmp_path, metrics)
    html = render_report(tmp_path, own_figures=False).read_text(encoding="utf-8")
    assert "<script>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "&lt;b&gt;pkg&lt;/b&gt;" in html and "1 &amp; 2" in html


def test_goal_marks_follow_the_bounds() -> None:
    co = GOALS["F_co"]
    assert co["ra_lambda"].check(0.92) is True and co["ra_lambda"].check(0.9199) is False
    assert GOALS["F_AS"]["ra_lambda"].check(0.92) is True
    assert "ra_mean" not in co  # unbounded below as r* -> 0: shown, never a goal
    det = co["detection_degradation_median"]
    assert det.check(0.2999) is True and det.check(0.30) is False  # strictly below 30 %
    far = co["false_alarm_rate_upper95"]  # issue 9: the one-sided 95 % upper bound ≤ 5 %
    assert far.check(0.0495) is True and far.check(0.0501) is False
    # the headline also needs the lower end of its interval at 88 % (when the interval is known)
    ra = co["ra_lambda"]
    assert ra.check(0.93, [0.88, 0.95]) is True and ra.check(0.93, [0.879, 0.95]) is False
    assert ra.check(0.91, [0.89, 0.95]) is False and ra.check(0.93, None) is True
    assert GOALS["F_AS"]["ra_lambda"].check(0.93, [0.87, 0.95]) is False
    assert ra.text == "≥ 92 %, lower end ≥ 88 %"
    cov = co["coverage_90"]
    assert [cov.check(v) for v in (0.849, 0.85, 0.9, 0.95, 0.951)] == [
        False,
        True,
        True,
        True,
        False,
    ]
    assert cov.check(None) is None and cov.check(float("nan")) is None
    assert cov.text == "85–95 %" and det.text == "< 30 %" and Goal(lower=0.9).text == "≥ 90 %"


def test_goal_summary_counts_by_hand() -> None:
    features = {
        "F_co": {
            "ra_lambda": 0.93,
            "detection_degradation_median": 0.35,
            "false_alarm_rate_upper95": 0.049,
            "alpha_lambda_pass_rate": None,
            "coverage_90": 0.9,
        },
        "F_AS": {
            "ra_lambda": 0.91,
            "detection_degradation_median": 0.1,
            "false_alarm_rate_upper95": 0.06,
            "alpha_lambda_pass_rate": 0.95,
            "coverage_90": 0.96,
        },
    }
    # F_co: ra ✔, det ✘, far ✔, α-λ n/a, cov ✔; F_AS: ra ✘, det ✔, far ✘, α-λ ✔, cov ✘
    assert goal_summary(features) == {"met": 5, "missed": 4, "unavailable": 1, "total": 10}
    # an RA interval whose lower end misses 88 % turns F_co's RA into a miss
    features["F_co"]["ra_lambda_ci"] = [0.87, 0.95]
    assert goal_summary(features) == {"met": 4, "missed": 5, "unavailable": 1, "total": 10}


def test_number_formatting_with_units() -> None:
    assert format_value(0.782, "percent") == "78.2 %"
    assert format_value(0.0, "percent") == "0.0 %"
    assert format_value(0.35, "percent_critical") == "35.0 % of critical"
    assert format_value(875.4, "fh") == "875 FH"
    assert format_value(float("nan"), "percent") == "—"
    assert format_value(12345.6, "pa") == "12 346 Pa"
    assert format_value(2.5e-4, "m3s") == "2.50e-04 m³/s"
    assert format_value(0.00125, "plain") == "0.00125"
    assert format_seconds(0.123) == "0.12 s" and format_seconds(59.94) == "59.9 s"
    assert format_seconds(61.0) == "1 min 01 s" and format_seconds(7260.0) == "2 h 01 min"
    assert metric_spec("prognostic_horizon_fh").kind == "fh"
    assert metric_spec("mae_s").higher_is_better is False
    assert metric_spec("growth_rate").kind == "plain"  # not every rate is a fraction
    assert metric_spec("n_windows", 12).kind == "count"


def test_timings_shares_sum_to_one() -> None:
    rows, total = timing_rows({"a": 30.0, "b": 90.0, "c": None})
    assert [r["share"] for r in rows] == ["25.0 %", "75.0 %", "—"]
    assert total == "2 min 00 s"
    assert sum(r["bar_pct"] for r in rows) == pytest.approx(100.0)


def test_flatten_config_and_phme20_tables() -> None:
    assert flatten_config({"x": {"y": {"z": 1}}, "k": True}) == [("x.y.z", "1"), ("k", "true")]
    tables = phme20_tables(
        {
            "validation": {"method": {"ra_lambda": 0.93}, "baselines": {
                "exponential": {"ra_lambda": 0.6}}},
            "loco": {"method": {"ra_lambda": 0.7}, "baselines": {
                "exponential": {"ra_lambda": 0.75}}},
        }
    )  # fmt: skip
    assert [t["title"] for t in tables] == ["PHME20 · validation", "PHME20 · loco"]
    assert tables[0]["columns"] == ["method", "exponential"]
    assert [c.ok for c in tables[0]["rows"][0]["cells"]] == [True, None]
    assert [c.ok for c in tables[1]["rows"][0]["cells"]] == [False, None]
    # above 92 % but not above a baseline: the goal is missed
    beaten = phme20_tables({"method": {"ra_lambda": 0.93}, "similarity": {"ra_lambda": 0.94}})
    assert beaten[0]["rows"][0]["cells"][0].ok is False


def test_phme20_tables_show_intervals_and_check_every_baseline() -> None:
    summary = {
        "n_runs": 8,
        "undetected": [],
        "method": {"ra_lambda_0.5": 0.83, "ra_lambda_0.5_ci": [0.79, 0.86]},
        "exponential": {"ra_lambda_0.5": -7.6, "ra_lambda_0.5_ci": [-8.5, -6.7]},
        "similarity": {"ra_lambda_0.5": 0.87, "ra_lambda_0.5_ci": [0.83, 0.91]},
    }
    (table,) = phme20_tables({"validation": summary})
    assert table["columns"] == ["method", "exponential", "similarity"]
    assert len(table["rows"]) == 1  # the _ci keys are shown in their cells, not as rows
    cells = table["rows"][0]["cells"]
    assert cells[0].ci == "[79.0, 86.0]" and cells[2].ci == "[83.0, 91.0]"
    assert cells[0].ok is False  # above the exponential baseline, below the similarity
    summary["similarity"]["ra_lambda_0.5"] = 0.80
    assert phme20_tables({"validation": summary})[0]["rows"][0]["cells"][0].ok is True


def test_phme20_from_metrics_takes_precedence(tmp_path: Path) -> None:
    write_sample_study(tmp_path, seed=0)
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    metrics["phme20"] = {"method": {"ra_lambda_0.5": 0.4242}, "baseline": {"ra_lambda_0.5": 0.3}}
    _write_metrics(tmp_path, metrics)
    context = load_study(tmp_path)
    assert context["phme20_source"] == "metrics.json"
    html = render_report(tmp_path, own_figures=False).read_text(encoding="utf-8")
    assert "42.4 %" in html


def test_own_figures_are_pngs_sized_like_figures(tmp_path: Path) -> None:
    write_sample_study(tmp_path, seed=2)
    written = make_report_figures(tmp_path)
    assert [p.name for p in written] == [
        REPORT_FIGURES["results_vs_paper"],
        REPORT_FIGURES["baselines"],
        REPORT_FIGURES["ranking_scores"],
    ]
    for path in written:
        size = png_size(path)
        assert size is not None and size[0] > 300 and size[1] > 150
    (tmp_path / "figures" / "broken.png").write_bytes(b"not a png")
    assert png_size(tmp_path / "figures" / "broken.png") is None


def test_intervals_are_shown_as_value_lo_hi() -> None:
    assert format_interval([0.8412, 0.881], "percent") == "[84.1, 88.1]"
    assert format_interval([0.17, 0.215], "percent_critical") == "[17.0, 21.5]"
    assert format_interval([1010.2, 1150.0], "fh") == "[1 010, 1 150]"
    assert format_interval(None, "percent") == "" and format_interval([0.1], "percent") == ""
    assert format_interval([None, 0.2], "percent") == ""
    assert format_with_interval(0.863, [0.8412, 0.881], "percent") == "86.3 % [84.1, 88.1]"
    assert format_with_interval(None, [0.8, 0.9], "percent") == "—"


def test_report_shows_both_fleets_with_intervals(sample_study: Path) -> None:
    metrics = json.loads((sample_study / "metrics.json").read_text())
    text = " ".join(" ".join(_parse(sample_study / "report.html").text).split())
    assert "Two fleets." in text and "evaluation fleet" in text
    assert f"seed {metrics['fleets']['evaluation']['seed']}, eval-db/" in text
    assert f"seed {metrics['fleets']['development']['seed']}, test-db/" in text
    for fleet in (metrics["features"], metrics["development"]["features"]):
        for feature in FEATURES:
            ra, (lo, hi) = fleet[feature]["ra_mean"], fleet[feature]["ra_mean_ci"]
            assert f"{100 * ra:.1f} %" in text
            assert f"[{100 * lo:.1f}, {100 * hi:.1f}]" in text
    context = load_study(sample_study)
    row = next(r for r in context["results"] if r["key"] == "ra_mean")
    cell = row["features"][0]
    assert cell["run"].text == f"{100 * metrics['features']['F_co']['ra_mean']:.1f} %"
    dev = metrics["development"]["features"]["F_co"]
    assert cell["development"].text == f"{100 * dev['ra_mean']:.1f} %"
    assert not any(r["key"].endswith("_ci") for r in context["extra_metrics"])


def test_malformed_development_metrics_name_the_field(tmp_path: Path) -> None:
    metrics = sample_metrics(0)
    metrics["development"]["features"]["F_co"]["coverage_90"] = 90.0
    _write_metrics(tmp_path, metrics)
    with pytest.raises(InputError) as info:
        render_report(tmp_path)
    assert info.value.field == "metrics.json:development.features.F_co.coverage_90"


def test_ranking_rows_list_truth_features_as_references_without_a_rank() -> None:
    from pcm_phm.report.html import ranking_rows

    ranking = [
        {"feature": "F_true_flow", "score": 0.95, "uses_truth": True},
        {"feature": "F_co", "score": 0.9, "uses_truth": False},
        {"feature": "dp_raw", "score": 0.4, "uses_truth": False},
    ]
    _, rows = ranking_rows(ranking)
    assert [r["rank"] for r in rows] == [1, 2, "ref."]
    assert rows[0]["feature"] == "F_co" and rows[2]["feature"].startswith("F_true_flow (reference")


def _fault_section(html: str) -> str:
    start = html.index('<section id="faults">')
    return html[start : html.index("</section>", start)]


def test_fault_section_renders_from_faults_json(sample_study: Path) -> None:
    from pcm_phm.report.sample import sample_fault_study

    html = (sample_study / "report.html").read_text(encoding="utf-8")
    section = _fault_section(html)
    text = " ".join(" ".join(_parse(sample_study / "report.html").text).split())
    assert "Faults of the PCM's users, pump and sensors" in text and 'href="#faults"' in html
    data = sample_fault_study(3)
    assert json.loads((sample_study / "faults.json").read_text()) == data
    for name in ("fault_false_alarms", "fault_confusion"):  # both figures, with their captions
        assert f'src="figures/{REPORT_FIGURES[name]}"' in section
    assert "Fault isolation on the held-out fault fleet" in section
    # a row per fault, the reference first; each rate with its count and 95 % interval
    rows = re.findall(r'<td class="spec" title="([^"]+)">', section)
    assert rows[0] == "none" and set(rows) == set(data["faults"])
    block = data["faults"]["sensor_bias:dp_hp_filter:20000.0"]["F_co"]
    lo, hi = block["false_alarm_rate_ci"]
    assert f"{block['n_alarms']}/4: {block['false_alarm_rate']:.2f}" in section
    assert f"[{lo:.2f}, {hi:.2f}]" in section
    assert "sensor_bias:dp_hp_filter:20000</code>" in section  # severity without float noise
    vlo, vhi = block["false_alarm_rate_validated_ci"]
    assert f"validated {block['n_alarms_validated']}/4: " in section
    assert f"[{vlo:.2f}, {vhi:.2f}]" in section
    sig = data["signature_detection"]["pump_case_leak:2e-12"]
    assert f"{sig['n_detected']}/4: {sig['detection_rate']:.2f}" in section
    assert f"isolated correctly {sig['n_isolated_correctly']}/{sig['n_detected']}" in section
    assert "0.780 (−0.020)" in section and "[0.730, 0.820]" in section  # RA under a fault
    pooled = data["pooled"]["F_AS"]  # every fault together, with its one-sided upper bound
    plo, phi = pooled["false_alarm_rate_ci"]
    assert "every fault together" in section
    assert f"{pooled['n_alarms']}/16: {pooled['false_alarm_rate']:.2f}" in section
    assert f"[{plo:.2f}, {phi:.2f}], upper 95 % {pooled['false_alarm_rate_upper95']:.3f}" in section
    assert "87.5 % [67.6, 97.3] of 16 detected faulty histories" in text
    assert "8 held-out fault-free clogging histories (the filter class): 8 detected" in text
    assert "7 isolated as the filter" in text and "F_co in 1, F_AS in 1" in text
    assert "Fault-study timings: held-out fault database 41.2 s" in text


def test_fault_section_absent_without_faults_json_and_partial_with_an_old_one(
    tmp_path: Path,
) -> None:
    from pcm_phm.report.sample import sample_fault_study

    study = write_sample_study(tmp_path / "none", seed=0, faults=False)
    html = render_report(study).read_text(encoding="utf-8")
    assert 'id="faults"' not in html and 'href="#faults"' not in html
    assert "fault_false_alarms.png" not in html and "fault_confusion.png" not in html
    # an older faults.json: false alarms only (no diagnosis, no RA change, no timings)
    old = sample_fault_study(0, diagnosis=False)
    del old["ra_under_faults"], old["timings_s"], old["history_fh"]
    study = write_sample_study(tmp_path / "old", seed=0, faults=False)
    (study / "faults.json").write_text(json.dumps(old), encoding="utf-8")
    html = render_report(study).read_text(encoding="utf-8")
    section = _fault_section(html)
    assert "false alarms F_co" in section and "validated" not in section
    assert "signature detection" not in section and "RA F_co" not in section
    assert "every fault together" in section  # pooled without validation
    assert "Isolation" not in section and "timings" not in section
    assert "fault_confusion.png" not in html  # not expected, so not listed as missing
    assert "<code>figures/fault_false_alarms.png</code>" in section  # expected: listed missing
    for bad in ("[1, 2]", '{"onset_fh": 100.0}', "not json"):  # not a fault study: no section
        (study / "faults.json").write_text(bad, encoding="utf-8")
        assert 'id="faults"' not in render_report(study).read_text(encoding="utf-8")
