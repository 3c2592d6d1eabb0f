"""The reports render in a real browser: headless Chromium (Debian's package; .ci/run installs
it) opens ``report.html`` of a sweep and of a single ``netsim run`` and the page itself reports
that every image decoded and which tables are there."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from netsim.cli import run as cli

CHROMIUM = next((p for p in (shutil.which(n) for n in ("chromium", "chromium-browser", "google-chrome"))
                 if p), None)
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (apt-get install -y chromium; .ci/run "
                             "installs it where the system packages can be installed)")

#: appended to a copy of the report: after load, the page writes what it sees into the DOM
PROBE = """<script>window.addEventListener('load', () => {
  const imgs = [...document.images].map(i => ({alt: i.alt, ok: i.complete && i.naturalWidth > 0,
                                               w: i.naturalWidth}));
  const tables = [...document.querySelectorAll('table')].map(t => ({cls: t.className,
                                                                   rows: t.rows.length}));
  const p = document.createElement('pre'); p.id = 'probe';
  p.textContent = JSON.stringify({imgs, tables, title: document.title});
  document.body.appendChild(p);
});</script>"""


def render(report: Path, tmp_path: Path) -> dict:
    page = tmp_path / f"probe-{report.parent.name}.html"
    page.write_text(report.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"),
                    encoding="utf-8")
    r = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
                        f"--user-data-dir={tmp_path / 'chromium-profile'}",
                        "--virtual-time-budget=10000", "--dump-dom", page.as_uri()],
                       capture_output=True, text=True, timeout=120)
    m = re.search(r'<pre id="probe">(.*?)</pre>', r.stdout, re.S)
    assert m, f"Chromium rendered no probe (exit {r.returncode}): {r.stderr[-500:]}"
    import html
    return json.loads(html.unescape(m.group(1)))


def n_img_tags(report: Path) -> int:
    return report.read_text(encoding="utf-8").count("<img ")


@pytest.fixture(scope="module")
def reports(small_tt, tmp_path_factory):
    out = tmp_path_factory.mktemp("reports")
    assert cli(["run", str(small_tt), "--service", "weekday", "--plans", "coasting",
                "--out", str(out / "run")]) == 0
    assert cli(["whatif", "headway", str(small_tt), "--peak-headway-min", "5,10", "--peak",
                "08:00-08:30", "--plans", "coasting", "--workers", "0", "--no-progress",
                "--out", str(out / "sweep")]) == 0
    return out / "run" / "report.html", out / "sweep" / "report.html"


def test_sweep_report_renders(reports, tmp_path):
    report = reports[1]
    seen = render(report, tmp_path)
    assert seen["title"] == "netsim what-if: headway"
    assert len(seen["imgs"]) == n_img_tags(report) == 2          # kpis, ledger
    assert all(i["ok"] for i in seen["imgs"]), seen["imgs"]
    tables = {t["cls"]: t["rows"] for t in seen["tables"]}
    assert tables["summary"] == 3 and tables["ledger"] == 3 and tables["inputs"] > 5


def test_run_report_renders(reports, tmp_path):
    report = reports[0]
    seen = render(report, tmp_path)
    alts = {i["alt"] for i in seen["imgs"]}
    assert {"speed-distance", "Train graph", "Voltage heat map", "Substation power"} <= alts
    assert len(seen["imgs"]) == n_img_tags(report)
    assert all(i["ok"] for i in seen["imgs"]), seen["imgs"]
    assert {"inputs", "summary", "ledger"} <= {t["cls"] for t in seen["tables"]}
    ledger = [t for t in seen["tables"] if t["cls"] == "ledger"][0]
    assert ledger["rows"] > 10                   # header + every ledger term of the day


def test_broken_image_is_caught(reports, tmp_path):
    """The probe can fail: a report whose first image is damaged shows up as not loaded."""
    bad = tmp_path / "bad" / "report.html"
    bad.parent.mkdir()
    text = reports[1].read_text(encoding="utf-8")
    bad.write_text(re.sub(r"base64,[A-Za-z0-9+/]{40}", "base64,AAAA", text, count=1), encoding="utf-8")
    seen = render(bad, tmp_path)
    assert [i["ok"] for i in seen["imgs"]] == [False, True]


def test_report_is_self_contained(reports):
    for report in reports:
        text = report.read_text(encoding="utf-8")
        assert not re.search(r'(src|href)="(?!data:)', text), report       # nothing fetched
