"""The HTML report in headless Chromium (Debian's package): no console errors, every image decodes, no
sideways scrolling at 1280 px or at a phone's 390 px, and a screenshot of each section at both widths,
kept in the test's tmp folder. Outside CI the test skips, saying why, when `chromium` is missing; under
CI (env CI set) it must run (scripts/setup.sh installs the package)."""

import json
import os
import re
import shutil
import subprocess

import pytest

from cli_run import cli

WIDTHS = {"desktop": (1280, 900), "phone": (390, 844)}
PROBE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var sections = Array.prototype.slice.call(document.querySelectorAll('section[id]')).map(function (e) {
    var r = e.getBoundingClientRect();
    return {id: e.id, top: r.top + window.scrollY, bottom: r.bottom + window.scrollY};
  });
  document.body.setAttribute('data-probe', JSON.stringify({
    overflow: document.documentElement.scrollWidth - window.innerWidth,
    height: document.documentElement.scrollHeight,
    sections: sections,
    images: imgs.length,
    broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).length}));
});
</script>
"""
MAX_HEIGHT = 16000  # px: a screenshot's height at most (Chromium's limit is about 16k)
# one section alone: the page's header, its run's heading and banner, and the section; the others hidden
ALONE = """<style>
header > :not(h1), main > section:not([id=ID]):not(:has([id=ID])) { display: none; }
main > section:has([id=ID]) > :not(h2):not(.banner):not([id=ID]) { display: none; }
main > section[id=ID] > section { display: none; }
main > section[id=ID] > :not(section) { display: revert; }
</style>
"""


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe:
        return exe
    if os.environ.get("CI"):
        pytest.fail("chromium is not installed: under CI the report's rendering test must run "
                    "(Debian package chromium; scripts/setup.sh installs it)")
    pytest.skip("chromium is not installed (Debian: apt-get install chromium; scripts/setup.sh installs it): "
                "the headless rendering check of softlab report runs under CI")


def _run(exe, *args, timeout=60):
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions",
           "--hide-scrollbars", "--enable-logging=stderr", "--v=0", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_the_report_renders_in_headless_chromium(runs, capsys, tmp_path):
    exe = _chromium()
    store, ids = runs
    code, out, err = cli(capsys, "report", ids["ch5_stopped"], ids["ch1"], "--store", store, "--out", tmp_path)
    assert code == 0, err
    page = tmp_path / "report.html"
    html = page.read_text()
    url = page.as_uri()

    # no console errors (nothing on the page runs: a message would be the browser's own complaint)
    r = _run(exe, "--virtual-time-budget=3000", "--dump-dom", url)
    assert r.returncode == 0, r.stderr[-2000:]
    console = [ln for ln in r.stderr.splitlines() if "CONSOLE" in ln]
    assert not console, "\n".join(console)
    assert "Success per cell" in r.stdout

    # a probed copy measures sideways overflow, undecoded images and each section's height at each width;
    # then each section is shown alone (under its run's heading and banner) and screenshotted
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("</body>", PROBE + "</body>"))
    shots = tmp_path / "screenshots"
    shots.mkdir()
    n_sections = len(re.findall(r'<section id="([^"]+)"', html))
    assert n_sections >= 7
    for name, (w, h) in WIDTHS.items():
        r = _run(exe, f"--window-size={w},{h}", "--virtual-time-budget=5000", "--dump-dom", probe.as_uri())
        m = re.search(r'data-probe="([^"]*)"', r.stdout)
        assert m, f"{name}: the probe did not run: {r.stderr[-1000:]}"
        result = json.loads(m.group(1).replace("&quot;", '"'))
        assert result["images"] == html.count("<img ") and result["broken"] == 0, (name, result)
        assert result["overflow"] <= 0, f"{name} ({w} px): the page scrolls sideways by {result['overflow']} px"
        assert len(result["sections"]) == n_sections
        for sec in result["sections"]:
            sid = sec["id"]
            alone = tmp_path / f"alone-{sid}-{name}.html"
            alone.write_text(html.replace("</head>", ALONE.replace("ID", f'"{sid}"') + "</head>"))
            target = shots / f"{sid}-{name}.png"
            height = min(MAX_HEIGHT, int(sec["bottom"] - sec["top"]) + 600)
            r = _run(exe, f"--window-size={w},{height}", "--virtual-time-budget=3000", f"--screenshot={target}",
                     alone.as_uri())
            assert r.returncode == 0 and target.read_bytes().startswith(b"\x89PNG"), (sid, name, r.stderr[-1000:])
