"""``antpoint report``: one self-contained HTML page of a record's diagnosis, axis and pointing
error and trust, and ``--json`` of the same content (issue 17).

The model is the session's GRU trained on the synthetic dataset (``conftest.trained_model``),
which records the antenna preset's bearing (22 balls of 38.1 mm on 380 mm) and 280-320 r/min.
"""

from __future__ import annotations

import base64
import json
import re
import shutil
import subprocess
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from antpoint.cli.app import main
from antpoint.physics.frequencies import fault_frequencies
from bearing_signals import bearing_signal
from ml_fixtures import FS, case_signals, write_csv

RPM = 300.0
ANTENNA = fault_frequencies(22, 38.1, 380.0, RPM)


@pytest.fixture(scope="module")
def records(tmp_path_factory) -> dict[str, Path]:
    """Three 8 s records at the model's 10 kHz: an outer race fault at the antenna's BPFO, a
    healthy record like those the model learnt, and that record ten times louder (outside
    what the model learnt)."""
    folder = tmp_path_factory.mktemp("records")
    outer = 0.5 * bearing_signal("outer", ANTENNA, fs=FS, seconds=8.0, impact=3.0, seed=1)
    healthy = case_signals(1.0, 0.5, np.random.default_rng(3), n=int(8 * FS))[:, 1]
    return {
        "outer": write_csv(folder / "outer.csv", outer),
        "healthy": write_csv(folder / "healthy.csv", healthy),
        "loud": write_csv(folder / "loud.csv", 10.0 * healthy),
    }


@dataclass
class Result:
    exit_code: int
    stdout: str
    stderr: str


@pytest.fixture
def run(capsys):
    """``antpoint ARGS...`` in this process: its exit status, stdout and stderr."""

    def invoke(*args) -> Result:
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return Result(code, out, err)

    return invoke


@pytest.fixture
def report(run):
    """``antpoint report --json --out OUT`` of a record at 300 r/min: (the JSON, the page)."""

    def make(model: Path, record: Path, out: Path, *extra: str) -> tuple[dict, str]:
        result = run(
            "report", "--model", model, record, "--rpm", RPM, "--out", out, "--json", *extra
        )
        assert result.exit_code == 0, result.stderr
        return json.loads(result.stdout), out.read_text(encoding="utf-8")

    return make


class StrictParser(HTMLParser):
    """Every element closed in order (void elements aside), and what the page refers to."""

    VOID = {"meta", "img", "br", "hr", "link", "input", "source", "col", "area", "base", "wbr"}

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.stack: list[str] = []
        self.tags: list[str] = []
        self.references: list[str] = []
        self.text: list[str] = []
        self.errors: list[str] = []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self.references += [v or "" for k, v in attrs if k in ("src", "href", "srcset", "data")]
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        self.tags.append(tag)
        self.references += [v or "" for k, v in attrs if k in ("src", "href", "srcset", "data")]

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"</{tag}> closes {self.stack[-1:] or 'nothing'}")
        else:
            self.stack.pop()

    def handle_data(self, data):
        self.text.append(data)


def parse(page: str) -> StrictParser:
    parser = StrictParser()
    parser.feed(page)
    parser.close()
    return parser


def page_text(page: str) -> str:
    return re.sub(r"\s+", " ", " ".join(parse(page).text))


def test_the_page_is_well_formed_and_self_contained(trained_model, records, tmp_path, run, report):
    _, model, _ = trained_model
    _, page = report(model, records["outer"], tmp_path / "r.html")
    parsed = parse(page)
    assert page.startswith("<!DOCTYPE html>")
    assert parsed.errors == [] and parsed.stack == []
    # Nothing outside the file: no script, external style, font or frame; every image a PNG
    # data URI that decodes to a PNG.
    assert not {"script", "link", "iframe", "object", "embed"} & set(parsed.tags)
    assert "@import" not in page and "url(" not in page
    images = parsed.references
    assert len(images) == 2, images  # the pointing figure and the envelope spectrum
    for ref in images:
        head, _, data = ref.partition(",")
        assert head == "data:image/png;base64"
        assert base64.b64decode(data).startswith(b"\x89PNG\r\n\x1a\n")


def test_the_page_states_the_verdict_and_the_figures_of_the_json(
    trained_model, records, tmp_path, run, report
):
    _, model, _ = trained_model
    content, page = report(model, records["outer"], tmp_path / "r.html", "--budget-arcsec", "1")
    text = page_text(page)
    diagnosis = content["diagnosis"]
    assert diagnosis["available"] and diagnosis["verdict"] == "outer"
    outer = next(x for x in diagnosis["lines"] if x["fault"] == "outer")
    assert abs(outer["peak_hz"] - ANTENNA.bpfo) < 0.2
    assert "Envelope diagnosis: an outer fault line." in text
    assert f"{outer['expected_hz']:.2f}" in text and f"{outer['margin_db']:+.1f}" in text
    axis = content["prediction"]["axis_error_arcsec"]["median"]
    assert f"Axis error {axis:.3g}″" in text
    for row in content["pointing"]["rows"]:
        assert f"{row['delta_a_arcsec']:.4g}" in text
    assert content["record"]["samples"] == int(8 * FS) and content["record"]["fs_hz"] == FS
    for sentence in content["assessment"]["what_this_means"]:
        assert sentence in text
    buried = content["prediction"]["out_of_distribution"]["windows_buried_in_noise"]
    assert f"windows buried in noise {buried} of {content['prediction']['windows']}" in text


def test_the_budget_marks_the_elevations_that_exceed_it(
    trained_model, records, tmp_path, run, report
):
    _, model, _ = trained_model
    content, _ = report(model, records["outer"], tmp_path / "r.html", "--budget-arcsec", "1")
    rows = content["pointing"]["rows"]
    over = [r["elevation_deg"] for r in rows if r["delta_a_arcsec"] > 1.0]
    assessment = content["assessment"]
    assert assessment["elevations_over_budget"] == over
    assert 0 < len(over) < len(rows)  # a budget crossed somewhere between 0 and 80 degrees
    # The crossing elevation lies between the last row within the budget and the first over it.
    crossing = assessment["budget_reached_at_deg"]
    within = [r["elevation_deg"] for r in rows if r["delta_a_arcsec"] <= 1.0]
    assert max(within) <= crossing <= min(over)
    words = " ".join(assessment["what_this_means"])
    assert "budget of 1″" in words and f"{min(over):g}°" in words


def test_a_healthy_record_says_no_fault_line(trained_model, records, tmp_path, run, report):
    _, model, _ = trained_model
    content, page = report(model, records["healthy"], tmp_path / "r.html")
    assert content["diagnosis"]["verdict"] == "none"
    assert "no bearing fault line" in page_text(page)


def test_an_extrapolation_is_said_at_the_top(trained_model, records, tmp_path, run, report):
    _, model, _ = trained_model
    content, page = report(model, records["loud"], tmp_path / "r.html")
    assert content["assessment"]["in_distribution"] is False
    banner = page_text(page.split("<h2>")[0])  # everything before the first section
    assert "Extrapolation: the record lies outside what the model learnt" in banner
    assert 'class="banner alarm"' in page
    assert any("Caution" in w for w in content["assessment"]["what_this_means"])


def test_a_record_in_g_reports_as_the_same_record_in_m_s2(
    trained_model, records, tmp_path, run, report
):
    from antpoint.physics.simulate import STANDARD_GRAVITY

    _, model, _ = trained_model
    in_g = tmp_path / "healthy_g.csv"
    t_and_x = np.loadtxt(records["healthy"], delimiter=",", skiprows=1)
    write_csv(in_g, t_and_x[:, 1] / STANDARD_GRAVITY)
    si, _ = report(model, records["healthy"], tmp_path / "si.html")
    g, page = report(model, in_g, tmp_path / "g.html", "--units", "g")
    assert g["record"]["units"] == "g" and si["record"]["units"] == "m/s2"
    assert g["prediction"]["axis_error_arcsec"]["median"] == pytest.approx(
        si["prediction"]["axis_error_arcsec"]["median"], rel=1e-6
    )
    assert g["diagnosis"]["verdict"] == si["diagnosis"]["verdict"]
    assert "g (--units)" in page_text(page)


def test_a_speed_outside_the_model_is_refused_unless_allowed(
    trained_model, records, tmp_path, run, report
):
    _, model, _ = trained_model
    out = tmp_path / "r.html"
    args = ("report", "--model", model, records["healthy"], "--rpm", "600", "--out", out)
    refused = run(*args)
    assert refused.exit_code == 1 and not out.exists()
    assert "600" in refused.stderr and "Traceback" not in refused.stderr
    allowed = run(*args, "--allow-extrapolation", "--json")
    assert allowed.exit_code == 0, allowed.stderr
    content = json.loads(allowed.stdout)
    assert content["prediction"]["speed_in_range"] is False
    assert "outside the trained speeds" in page_text(out.read_text(encoding="utf-8"))


def test_json_alone_writes_no_page(trained_model, records, tmp_path, run, report):
    _, model, _ = trained_model
    result = run("report", "--model", model, records["outer"], "--rpm", RPM, "--json")
    assert result.exit_code == 0, result.stderr
    content = json.loads(result.stdout)
    assert content["out"] is None and content["diagnosis"]["verdict"] == "outer"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "extra, message",
    [
        ((), "--out"),  # neither --out nor --json
        (("--out", "{tmp}/r.txt"), ".html"),
        (("--out", "{record}"), "RECORD"),
        (("--out", "{tmp}/r.html", "--units", "furlongs"), "--units"),
        (("--out", "{tmp}/r.html", "--budget-arcsec", "-1"), "--budget-arcsec"),
        (("--out", "{tmp}/r.html", "--elevation-deg", "95"), "95"),
        (("--out", "{tmp}/r.html", "--envelope-channel", "nowhere"), "nowhere"),
        (("--out", "{tmp}/r.html", "--bearing", "no-such-bearing"), "no-such-bearing"),
    ],
)
def test_a_bad_input_is_one_line_and_no_file(
    trained_model, records, tmp_path, run, report, extra, message
):
    _, model, _ = trained_model
    args = [a.format(tmp=tmp_path, record=records["healthy"]) for a in extra]
    before = sorted(tmp_path.iterdir())
    result = run("report", "--model", model, records["healthy"], "--rpm", RPM, *args)
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert sorted(tmp_path.iterdir()) == before


def test_an_existing_report_is_kept_without_force(trained_model, records, tmp_path, run, report):
    _, model, _ = trained_model
    out = tmp_path / "r.html"
    out.write_text("an earlier report")
    args = ("report", "--model", model, records["healthy"], "--rpm", RPM, "--out", out)
    kept = run(*args)
    assert kept.exit_code == 1 and "--force" in kept.stderr
    assert out.read_text() == "an earlier report"
    assert run(*args, "--force").exit_code == 0
    assert out.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")


def browser() -> str | None:
    return shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.mark.skipif(
    browser() is None,
    reason="headless Chromium is not installed (Debian's chromium package; .ci/run installs it)",
)
def test_the_page_renders_in_headless_chromium(trained_model, records, tmp_path, run, report):
    from PIL import Image

    _, model, _ = trained_model
    out = tmp_path / "r.html"
    report(model, records["outer"], out, "--budget-arcsec", "1")
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            browser(),
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1000,1400",
            f"--screenshot={shot}",
            out.as_uri(),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
    assert pixels.shape == (1400, 1000)
    # Not blank: text and figures make many dark pixels on the white page, in several rows.
    dark = pixels < 128
    assert dark.mean() > 0.005
    assert np.count_nonzero(dark.any(axis=1)) > 200
