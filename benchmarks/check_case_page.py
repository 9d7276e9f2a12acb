"""A case page as a reader sees it: opened in headless Chromium (the system package,
``apt-get install chromium``), screenshotted, and its layout measured by the browser.

Checks, on a 1280 x 800 window: the verdict and the top of the first figure lie in the first
screen; the verdict table comes after the figure; the definitions (metric definitions,
thresholds, provenance, case file, scenes) are collapsed ``<details>`` elements; the
verdict text is one of the verdicts. The page is that of ``workbench validate CASE
--quick`` (default ``dam-break-2d``, the README's main command), written into a temporary
folder; ``--page FILE.html`` checks an existing page instead.

    python benchmarks/check_case_page.py [--case NAME | --page FILE.html]

Writes ``benchmarks/results/case_page.json`` (the measured positions and the checks) and
``benchmarks/results/case_page.png`` (the first screen); exits 1 when a check fails.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
WIDTH, HEIGHT = 1280, 800
VERDICTS = {"PASS", "FAIL", "XFAIL", "XPASS", "ERROR"}

# runs in the page after layout and writes what it measured into the DOM for --dump-dom
_PROBE = """<script>window.addEventListener('load', () => {
  const top = el => el ? el.getBoundingClientRect().top + window.scrollY : null;
  const details = [...document.querySelectorAll('details')];
  const out = {verdict_top_px: top(document.getElementById('verdict')),
               verdict_text: (document.getElementById('verdict') || {}).textContent || null,
               figure_top_px: top(document.querySelector('figure img')),
               table_top_px: top(document.getElementById('verdicts')),
               details: details.length, details_open: details.filter(d => d.open).length,
               first_details_top_px: top(details[0] || null),
               page_height_px: document.documentElement.scrollHeight};
  const pre = document.createElement('pre'); pre.id = 'layout-probe';
  pre.textContent = JSON.stringify(out); document.body.appendChild(pre);
});</script>"""


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("check_case_page: error: no Chromium found; install the system package: apt-get install chromium")


def browser(*args: str) -> subprocess.CompletedProcess:
    command = [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
               f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=5000", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


def case_page(case: str, folder: Path) -> Path:
    out = folder / "report"
    done = subprocess.run([sys.executable, "-c", "import sys; from workbench.cli import main; sys.exit(main())",
                           "validate", case, "--quick", "--out", str(out), "--cache-dir", str(folder / "runs")],
                          cwd=ROOT, capture_output=True, text=True)
    page = out / f"{case}.html"
    if not page.exists():
        sys.exit(f"check_case_page: error: workbench validate {case} --quick wrote no page (exit "
                 f"{done.returncode}): {done.stderr[-2000:]}")
    return page


def measure(page: Path, folder: Path) -> dict:
    probed = folder / "probed.html"
    probed.write_text(page.read_text(encoding="utf-8").replace("</body>", _PROBE + "</body>"), encoding="utf-8")
    done = browser("--dump-dom", probed.as_uri())
    found = re.search(r'<pre id="layout-probe">(.*?)</pre>', done.stdout, re.S)
    if not found:
        sys.exit(f"check_case_page: error: the browser returned no layout (exit {done.returncode}): "
                 f"{done.stderr[-2000:]}")
    return json.loads(found.group(1).replace("&quot;", '"'))


def checks(layout: dict) -> dict[str, bool]:
    figure, table, verdict = layout["figure_top_px"], layout["table_top_px"], layout["verdict_top_px"]
    return {
        "verdict in the first screen": verdict is not None and verdict < HEIGHT,
        "verdict is a verdict": (layout["verdict_text"] or "").strip() in VERDICTS,
        "figure starts in the first screen": figure is not None and figure < HEIGHT,
        "table after the figure": figure is not None and table is not None and table > figure,
        "definitions collapsed": layout["details"] > 0 and layout["details_open"] == 0,
        "definitions after the table": table is not None and (layout["first_details_top_px"] or 0) > table,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--case", default="dam-break-2d", help="case whose quick page is checked (default dam-break-2d)")
    which.add_argument("--page", type=Path, help="an existing case page to check instead")
    args = parser.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="case_page_"))
    try:
        page = args.page.resolve() if args.page else case_page(args.case, folder)
        layout = measure(page, folder)
        RESULTS.mkdir(parents=True, exist_ok=True)
        shot = RESULTS / "case_page.png"
        browser(f"--screenshot={shot}", page.as_uri())
        result = {"page": args.page.name if args.page else f"workbench validate {args.case} --quick",
                  "window_px": [WIDTH, HEIGHT], "browser": subprocess.run([chromium(), "--version"],
                                                                          capture_output=True, text=True).stdout.strip(),
                  "layout": layout, "checks": checks(layout), "screenshot": shot.name}
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    (RESULTS / "case_page.json").write_text(json.dumps(result, indent=1) + "\n")
    for name, ok in result["checks"].items():
        print(f"{'ok  ' if ok else 'FAIL'} {name}")
    print(f"layout: {json.dumps(layout)}; screenshot {shot}")
    return 0 if all(result["checks"].values()) else 1


if __name__ == "__main__":
    sys.exit(main())
