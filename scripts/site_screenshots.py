"""Look at the built site in a real browser: screenshots of the front page and a how-to.

    python scripts/site_screenshots.py [built site folder] [out folder]

Defaults: docs/_build/html (build it first, README "Documentation") and
docs/_build/screenshots.  Uses headless Chromium (``chromium``; on Debian, ``apt-get
install chromium``) with no network, and refuses a screenshot that came out blank.  The
pictures are for a person to look at: the sidebar lists pages, not sections; figures,
code and tables render.  Exit 2 with one line when Chromium or the site is missing.
"""
from __future__ import annotations

import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("index", "howto/walls", "tutorial")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--window-size=1280,1600"]


def main(argv) -> int:
    site = Path(argv[1]) if len(argv) > 1 else ROOT / "docs" / "_build" / "html"
    out = Path(argv[2]) if len(argv) > 2 else ROOT / "docs" / "_build" / "screenshots"
    browser = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
    if browser is None:
        print("site_screenshots: no chromium on PATH (Debian: apt-get install chromium)", file=sys.stderr)
        return 2
    if not (site / "index.html").exists():
        print(f"site_screenshots: no built site in {site} (build it: README, 'Documentation')", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    import numpy as np
    import matplotlib.image as mpimg
    for page in PAGES:
        png = out / (page.replace("/", "_") + ".png")
        with tempfile.TemporaryDirectory() as profile:
            subprocess.run([browser, *FLAGS, f"--user-data-dir={profile}", f"--screenshot={png}",
                            (site / f"{page}.html").resolve().as_uri()],
                           check=True, capture_output=True, timeout=120)
        img = mpimg.imread(png)
        if float(np.std(img)) < 0.02:
            print(f"site_screenshots: {png} is blank", file=sys.stderr)
            return 1
        print(f"wrote {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
