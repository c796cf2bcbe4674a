"""The book as a reader opens it: build/book (made by `make book`) served on 127.0.0.1 with the
network unused, headless Chromium. Opens the index and notebook 03's page, and checks that the
table of contents lists every notebook, that every figure on the pages loaded (naturalWidth > 0)
and that MathJax typeset the math, from the book's own copy. Screenshots go to build/browser/.

Run: `make test-browser` (after `make book`). Exit 0 on success; a one-line reason otherwise.
"""
from __future__ import annotations

import functools
import http.server
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BOOK = ROOT / "build" / "book"
SHOTS = ROOT / "build" / "browser"


def fail(msg: str, driver=None) -> None:
    if driver is not None:
        driver.save_screenshot(str(SHOTS / "book-failure.png"))
    print(f"book check failed: {msg} (screenshots in {SHOTS})", file=sys.stderr)
    raise SystemExit(1)


def wait_for(predicate, timeout: float, what: str, driver=None):
    end = time.time() + timeout
    while time.time() < end:
        value = predicate()
        if value:
            return value
        time.sleep(0.25)
    fail(f"timed out after {timeout:.0f} s waiting for {what}", driver)


def table_of_contents(driver, url: str, By) -> list[str]:
    """The index's toctree links, once the page has them; loads the page again if it came up empty
    (a headless browser can report a page loaded before a static server has answered it)."""
    for _ in range(3):
        driver.get(url)
        end = time.time() + 15
        while time.time() < end:
            links = driver.find_elements(By.CSS_SELECTOR, ".toctree-wrapper a")
            if links:
                return [a.get_attribute("href") for a in links]
            time.sleep(0.25)
    return []


def main() -> int:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    if not (BOOK / "index.html").exists():
        fail(f"{BOOK / 'index.html'} missing: run make book")
    SHOTS.mkdir(parents=True, exist_ok=True)
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(BOOK)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}"
    opts = Options()
    opts.binary_location = "/usr/bin/chromium"
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--no-proxy-server",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--window-size=1300,1000"):
        opts.add_argument(flag)
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    try:
        notebooks = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.py"))
        toc = table_of_contents(driver, f"{base}/index.html", By)
        unlisted = [n for n in notebooks if not any(f"notebooks/executed/{n}.html" in (h or "") for h in toc)]
        if unlisted:
            body = " ".join(driver.execute_script("return document.body ? document.body.innerText : ''").split())
            fail(f"the table of contents misses {unlisted} ({len(toc)} links on {driver.current_url!r}, "
                 f"title {driver.title!r}, text {body[:160]!r})", driver)
        driver.save_screenshot(str(SHOTS / "book-index.png"))
        for page in ("README.html", "notebooks/executed/03_ergonomic_loss.html", "notebooks/executed/05_table_results.html"):
            driver.get(f"{base}/{page}")
            wait_for(lambda: driver.execute_script("return document.readyState") == "complete", 30, f"{page} to load",
                     driver)
            imgs = driver.find_elements(By.TAG_NAME, "img")
            wait_for(lambda: all(driver.execute_script("return arguments[0].complete", i) for i in imgs), 30,
                     f"{page}'s images", driver)
            broken = [i.get_attribute("src")[-60:] for i in imgs
                      if not driver.execute_script("return arguments[0].naturalWidth", i)]
            if not imgs or broken:
                fail(f"{page}: {len(imgs)} images, broken: {broken}", driver)
            note = f"{page}: {len(imgs)} figures loaded"
            if "03_" in page:
                maths = wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, "mjx-container"), 30,
                                 f"{page}'s math to be typeset", driver)
                raw = driver.execute_script("return document.body.innerText").count("\\mathrm{softmin}")
                if raw:
                    fail(f"{page}: {raw} formulas left as TeX source", driver)
                note += f", {len(maths)} formulas typeset by MathJax"
            driver.save_screenshot(str(SHOTS / f"book-{Path(page).stem}.png"))
            print(note)
        print("book check passed")
        return 0
    finally:
        driver.quit()
        server.shutdown()


if __name__ == "__main__":
    from selenium.common.exceptions import WebDriverException
    try:
        raise SystemExit(main())
    except WebDriverException as e:
        print(f"book check failed: {type(e).__name__}: {e.msg.splitlines()[0] if e.msg else ''}", file=sys.stderr)
        raise SystemExit(1)
