"""The book as a reader opens it: build/book (made by `make book`) served on 127.0.0.1 with the
network unused, headless Chromium. Opens the index and notebook 03's page, and checks that the
table of contents lists every notebook, that every figure on the pages loaded (naturalWidth > 0)
and opens at full size, that MathJax typeset the math from the book's own copy, that Table 1 is
an HTML table, that no output runs off the page sideways, and that no page shows the building
machine's paths. Screenshots go to build/browser/.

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


def reader_checks(driver, page: str, By) -> str:
    """What a reader sees on a page: outputs that fit it, figures that open at full size, a footer,
    no machine paths; on the results page, Table 1 as a table."""
    import re
    wide = driver.execute_script(
        "return [...document.querySelectorAll('div.cell_output, div.cell_output pre, div.cell_output table')]"
        ".filter(e => e.scrollWidth > e.clientWidth + 1).map(e => e.tagName + ' ' + e.scrollWidth + '>' + e.clientWidth)")
    if wide:
        fail(f"{page}: {len(wide)} outputs run off the page sideways ({wide[:3]})", driver)
    text = driver.execute_script("return document.body.innerText")
    paths = re.findall(r"(?:/[\w.-]+)+/(?:data/rplan|ergoshort|build|notebooks)\b", text)
    if paths or "# Parameters" in text:
        fail(f"{page}: shows the building machine's paths or papermill's parameters ({paths[:2]})", driver)
    footer = driver.execute_script("var f = document.querySelector('div.footer'); return f ? f.innerText : ''")
    if "ergoshort authors" not in footer:
        fail(f"{page}: footer reads {footer.strip()!r}", driver)
    figures = driver.find_elements(By.CSS_SELECTOR, "div.cell_output img")
    unlinked = [i for i in figures if not driver.execute_script("return arguments[0].closest('a') !== null", i)]
    if unlinked:
        fail(f"{page}: {len(unlinked)} of {len(figures)} figures do not open at full size", driver)
    note = f", outputs fit the page, {len(figures)} figures open at full size"
    if "05_" in page:
        rows = [r.text for t in driver.find_elements(By.CSS_SELECTOR, "div.cell_output table")
                for r in t.find_elements(By.TAG_NAME, "tr")]
        if not any(r.startswith("Parsability") for r in rows):
            fail(f"{page}: Table 1 is not an HTML table with a Parsability row ({len(rows)} table rows)", driver)
        note += f", Table 1 as an HTML table ({len(rows)} rows)"
    return note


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
            note += reader_checks(driver, page, By)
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
