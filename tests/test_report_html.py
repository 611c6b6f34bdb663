"""report.html of compare, sweep and falsify (ptauv.html_report, docs/report_html.md), opened in
a real headless Chromium through WebDriver (Debian's chromium and chromium-driver, which
.ci/run installs): no JavaScript error, the tables' rows, sorting, the figures drawn, a
screenshot that is not blank, nothing fetched from the network. Without a browser the browser
checks skip, except under CI (CI=true), where a browser is required."""

import io
import os
import shutil

import numpy as np
import pandas as pd
import pytest
from _cases import STILL
from typer.testing import CliRunner

from ptauv import html_report
from ptauv.cli import app

runner = CliRunner()

COMPARE = """\
schema_version = 1
name = "small"
description = "escaped: <script>alert(1)</script> %{y} & co"
seed = 1
t_final = 1.0
log_interval = 0.05
[common.observer]
kind = "levant"
[controllers.pt_smc]
from = "case1_ic1_tc15"
[controllers.lqr]
kind = "linear"
[scenarios.ic1]
base = "case1_ic1_tc15"
[scenarios.mc]
base = "case1_ic1_tc15"
runs = 3
[scenarios.mc.sample.initial]
kind = "box"
half_width = [0.1, 0.1, 0.05, 0.05, 0.05]
"""

SWEEP = """\
name = "tiny"
base = "case1_ic1_tc15_levant"
runs = 3
seed = 4
t_final = 1.0
log_interval = 0.05
[sample.initial]
kind = "box"
half_width = [0.2, 0.2, 0.05, 0.05, 0.05]
"""


FALSIFY = """\
name = "toy"
base = "still.toml"
seed = 3
t_final = 1.0
log_interval = 0.05
budget = 16
batch = 4
[search.initial]
eta0 = { low = [0.0, 1.0, -0.2, -0.1, 0.0], high = [1.0, 2.0, 0.3, 0.1, 0.5] }
[objective]
window_start = 0.5
[gradient]
share = 0.0
"""


def _browser():
    """A headless Chromium WebDriver (as root: --no-sandbox), or a skip/fail with why."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver")
    why = None
    if chromium is None or driver is None:
        why = "no chromium/chromedriver on PATH (apt-get install chromium chromium-driver)"
    else:
        try:
            from selenium import webdriver
            from selenium.webdriver.chrome.service import Service
        except ImportError:
            why = "selenium is not installed (the test extra has it)"
    if why is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI needs a browser for the report tests: {why}")
        pytest.skip(why)
    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic",
              "--no-first-run", "--disable-background-networking", "--disable-component-update",
              "--disable-sync", "--disable-dev-shm-usage", "--window-size=1280,1600"):
        opts.add_argument(a)
    opts.binary_location = chromium
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(driver), options=opts)


pytestmark = pytest.mark.slow  # three studies run and compiled (~30 s) and a browser


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    d = tmp_path_factory.mktemp("reports")
    (d / "cmp.toml").write_text(COMPARE)
    (d / "sweep.toml").write_text(SWEEP)
    (d / "still.toml").write_text(STILL)
    (d / "falsify.toml").write_text(FALSIFY)
    out = {}
    for cmd, src in (("compare", "cmp.toml"), ("sweep", "sweep.toml"),
                     ("falsify", "falsify.toml")):
        extra = ["--no-progress", "--workers", "0"] if cmd != "falsify" else []
        r = runner.invoke(app, [cmd, str(d / src), "--out", str(d / cmd), *extra])
        assert r.exit_code == 0, r.output
        assert html_report.INSTALL_HINT not in r.output
        assert f"{d / cmd}/report.html" in r.output  # the command names the page it wrote
        out[cmd] = d / cmd / "report.html"
        assert out[cmd].is_file()
    return out


def test_the_pages_are_self_contained(pages):
    from plotly.offline import get_plotlyjs

    bundle = get_plotlyjs()
    for path in pages.values():
        text = path.read_text(encoding="utf-8")
        assert text.count(bundle) == 1  # plotly's JavaScript, embedded once
        rest = text.replace(bundle, "").lower()
        # nothing loaded from elsewhere: no script, style sheet, font or image by URL, no
        # MathJax (the browser test checks that no resource is fetched at all)
        for needle in ("<script src", "<link", "@import", "url(", "http://", "https://",
                       "mathjax"):
            assert needle not in rest, (path.parent.name, needle)
        assert "$\\" not in rest and "\\(" not in rest  # no LaTeX label
    text = pages["compare"].read_text(encoding="utf-8")
    assert "<script>alert(1)" not in text and "&lt;script&gt;alert(1)&lt;/script&gt;" in text


def test_the_tables_have_report_mds_cells(pages):
    from html.parser import HTMLParser

    class Cells(HTMLParser):
        def __init__(self):
            super().__init__()
            self.tables, self.cur, self.row, self.cell = {}, None, None, None

        def handle_starttag(self, tag, attrs):
            a = dict(attrs)
            if tag == "table":
                self.cur = self.tables.setdefault(a.get("id"), [])
            elif tag == "tr" and self.cur is not None:
                self.row = []
                self.cur.append(self.row)
            elif tag in ("td", "th") and self.row is not None:
                self.cell = ""

        def handle_data(self, data):
            if self.cell is not None:
                self.cell += data

        def handle_endtag(self, tag):
            if tag in ("td", "th") and self.cell is not None:
                self.row.append(self.cell)
                self.cell = None

    p = Cells()
    p.feed(pages["compare"].read_text(encoding="utf-8"))
    md = (pages["compare"].parent / "table.md").read_text()
    md_rows = [[c.strip() for c in ln.strip().strip("|").split("|")]
               for ln in md.splitlines() if ln.startswith("| ") and "---" not in ln]
    assert p.tables["results"] == md_rows  # header and every cell, as table.md has them
    assert len(p.tables["results"]) == 1 + 2 * 2  # one row per controller × scenario
    p = Cells()
    page = pages["sweep"].read_text(encoding="utf-8")
    p.feed(page)
    assert len(p.tables["runs"]) == 1 + 3
    # the runs never settle within 1 s: "never" sorts as the worst (∞), as summary.md ranks it
    assert page.count('data-value="1e308">never</td>') == 2 * 3
    assert 'data-value="-1e308">never' not in page
    summary = (pages["sweep"].parent / "summary.md").read_text()
    for row in p.tables["cells"][1:]:
        assert "| " + " | ".join(row) + " |" in summary


def test_the_pages_in_a_headless_browser(pages):
    from selenium.webdriver.common.by import By

    drv = _browser()
    try:
        for name, path in pages.items():
            drv.get(path.as_uri())
            drv.implicitly_wait(5)
            plots = drv.find_elements(By.CSS_SELECTOR, ".js-plotly-plot .main-svg")
            assert plots, name  # plotly drew its figures
            errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
            assert errors == [], (name, errors)
            fetched = drv.execute_script(
                "return performance.getEntriesByType('resource').map(e => e.name)")
            assert fetched == [], (name, fetched)  # opens offline: nothing requested
            png = drv.get_screenshot_as_png()
            from PIL import Image

            img = np.asarray(Image.open(io.BytesIO(png)).convert("L"), dtype=float)
            assert img.std() > 10, name  # not a blank page
            if name == "compare":
                rows = drv.find_elements(By.CSS_SELECTOR, "#results tbody tr")
                assert len(rows) == 4
                # sorting by the IAE column (numeric) orders the rows by their medians
                head = drv.find_elements(By.CSS_SELECTOR, "#results th")
                col = [h.text for h in head].index("IAE pos")
                head[col].click()
                vals = [float(r.find_elements(By.TAG_NAME, "td")[col].get_attribute(
                    "data-value")) for r in drv.find_elements(By.CSS_SELECTOR,
                                                              "#results tbody tr")]
                assert vals == sorted(vals)
                table = pd.read_parquet(path.parent / "compare.parquet")
                assert len(table) == 1 * 2 + 3 * 2
    finally:
        drv.quit()


def test_without_plotly_the_commands_say_how_to_get_the_report(tmp_path, monkeypatch):
    monkeypatch.setattr(html_report, "available", lambda: False)
    (tmp_path / "sweep.toml").write_text(SWEEP)  # the fixture's sweep: compiled already
    r = runner.invoke(app, ["sweep", str(tmp_path / "sweep.toml"), "--out",
                            str(tmp_path / "o"), "--no-progress", "--workers", "0"])
    assert r.exit_code == 0, r.output
    assert r.output.count(html_report.INSTALL_HINT) == 1
    assert not (tmp_path / "o" / "report.html").exists()
    assert (tmp_path / "o" / "summary.md").is_file()
