"""The study report: figures and the HTML page, made from a study folder only.

:func:`render_report` writes ``DIR/report.html`` (see :mod:`pcm_phm.report.html`);
:data:`REPORT_FIGURES` names the PNG files the stages save under ``DIR/figures/``;
:func:`pcm_phm.report.sample.write_sample_study` writes a synthetic study folder to try it.
"""

from __future__ import annotations

from pcm_phm.report.goals import GOALS, PAPER_REFERENCE
from pcm_phm.report.html import load_study, render_report
from pcm_phm.report.study_folder import REPORT_FIGURES, REQUIRED_FEATURE_KEYS

__all__ = [
    "GOALS",
    "PAPER_REFERENCE",
    "REPORT_FIGURES",
    "REQUIRED_FEATURE_KEYS",
    "load_study",
    "render_report",
]
