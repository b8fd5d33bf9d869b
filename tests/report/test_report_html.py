"""The HTML report: self-contained, every figure embedded, quoted numbers marked."""

import base64
import re

from robofdc.report import html as report_html


def test_self_contained(metrics, figure_files):
    doc = report_html.render(metrics, figure_files)
    assert doc.startswith("<!DOCTYPE html>")
    assert "<script" not in doc
    # no external resource: every src/href is a data: URI or an in-page anchor
    for attr in re.findall(r'(?:src|href)="([^"]*)"', doc):
        assert attr.startswith(("data:", "#")), attr
    assert "http://" not in doc and "https://" not in doc


def test_every_figure_embedded_as_png(metrics, figure_files):
    doc = report_html.render(metrics, figure_files)
    uris = re.findall(r'src="data:image/png;base64,([^"]+)"', doc)
    assert len(uris) == len(report_html.FIGURES)
    for u in uris:
        assert base64.b64decode(u).startswith(b"\x89PNG")


def test_missing_figure_and_stage_are_said(metrics, figure_files):
    figs = dict(figure_files)
    figs.pop("fig10_sensor_position_difference.png")
    doc = report_html.render(metrics, figs)
    assert "figure not produced in this run" in doc
    assert "Detection stage: not available in this run" in doc
    assert "stand-in: no detection" in doc


def test_tables_show_ours_beside_quoted(metrics, figure_files):
    doc = report_html.render(metrics, figure_files)
    assert "Table 3" in doc and "Table 4" in doc
    assert doc.count("quoted") > 10
    # ours: ANHVSO average 0.885 -> 88.5 beside the paper's 98.7 (delta -10.2)
    assert "88.5" in doc and "98.7" in doc and "-10.2" in doc
    # literature values (quoted) and the FTC deviations of Figs. 9-11 (1e-3 rad)
    for v in ("85.5", "93.2", "90.9", "85.6", "83.1", "0.20", "1.00", "0.25"):
        assert v in doc


def test_text_is_escaped(metrics, figure_files):
    metrics["differences"] = ["a <b>bold</b> & claim"]
    doc = report_html.render(metrics, figure_files)
    assert "a &lt;b&gt;bold&lt;/b&gt; &amp; claim" in doc


def test_detection_table_when_present(make_metrics, figure_files):
    doc = report_html.render(make_metrics(detection=True), figure_files)
    assert "42.5" in doc and "0.990" in doc and "not available" not in doc.split("Beyond the paper")[1].split("<h2>")[0]
