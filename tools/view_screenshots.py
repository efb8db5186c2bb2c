"""Screenshots of the web view at a few moments, and its size and load time (README: Web view).

    python tools/view_screenshots.py RECORDING.mcap [--at 60 290 700] [-o docs] [--loads 5]

Writes the page (``mission view``) beside the screenshots' folder's temporary copy, opens it in
headless Chromium (the system's, driven by Selenium) ``--loads`` times to measure how long it
takes until it is shown (the page's own ``performance.now()`` when its first frame is drawn,
counted from the navigation's start, so the HTML's parse and the data's decoding are included),
then saves ``web-view-N.png`` at each ``--at`` time with the idle subtrees collapsed.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> int:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    from mission.web.page import write_view

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("recording")
    p.add_argument("--at", type=float, nargs="+", default=[60.0, 290.0, 700.0], help="simulated times (s)")
    p.add_argument("-o", "--output", default="docs", help="folder for the screenshots (default docs)")
    p.add_argument("--loads", type=int, default=5, help="page loads to time (default 5)")
    args = p.parse_args()

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="view-shots-"))
    try:
        t0 = time.perf_counter()
        figures = write_view(args.recording, tmp / "view.html")
        built = time.perf_counter() - t0
        opts = Options()
        for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                  "--window-size=1600,1000", "--hide-scrollbars"):
            opts.add_argument(a)
        opts.binary_location = shutil.which("chromium") or shutil.which("chromium-browser") or "chromium"
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=opts)
        try:
            page_ms, wall_ms = [], []
            for _ in range(max(1, args.loads)):
                driver.get("about:blank")
                t = time.perf_counter()
                driver.get((tmp / "view.html").as_uri())
                while not driver.execute_script("return window.view && (window.view.ready || window.view.error)"):
                    time.sleep(0.01)
                wall_ms.append((time.perf_counter() - t) * 1000)
                page_ms.append(driver.execute_script("return window.view.loadMs"))
            print(f"page: {figures['bytes'] / 1e6:.2f} MB for {figures['ticks']} ticks "
                  f"({figures['sim_time_s']:.1f} s simulated), written in {built:.1f} s")
            print(f"shown after (the page's clock, from navigation start): median {statistics.median(page_ms):.0f} ms, "
                  f"all {sorted(page_ms)}")
            print(f"driver.get() to shown (Selenium's wall clock): median {statistics.median(wall_ms):.0f} ms")
            for n, at in enumerate(args.at, 1):
                driver.execute_script("view.setTick(view.tickAt(arguments[0]));"
                                      "document.getElementById('collapse').click();", at)
                f = out / f"web-view-{n}.png"
                driver.save_screenshot(str(f))
                print(f"wrote {f} (t = {at:g} s)")
        finally:
            driver.quit()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
