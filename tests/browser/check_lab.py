"""The notebooks as a reader meets them: JupyterLab (as `make lab` sets it up) on 127.0.0.1, headless
Chromium driven by selenium. Opens notebook 03 (a .py file) with a double-click's default viewer,
checks it opens as a notebook with no kernel dialog, runs it in smoke mode, moves the explorer's
"move x" slider and checks that the drawn figure changes. Then notebook 08, the plan studio:
Generate, lock two rooms, Regenerate the rest, and check that the locked rooms stayed exactly
where they were; then upload a DXF through the studio's file input, generate and export, and
check that the exported plan lies on the drawn outline. Last, wait past an autosave of both
(run, still open) notebooks and check their files are byte for byte as written. Screenshots go to build/browser/.

Needs Debian's chromium and chromium-driver (`apt-get install chromium chromium-driver`) and the
`notebook` extra. Run: `make test-browser`. Exit 0 on success; a one-line reason otherwise.
"""
from __future__ import annotations

import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "build" / "browser"
NOTEBOOKS = ("03_ergonomic_loss.py", "08_plan_studio.py")


def fail(msg: str, driver=None) -> None:
    if driver is not None:
        driver.save_screenshot(str(SHOTS / "failure.png"))
    print(f"browser test failed: {msg} (screenshot in {SHOTS})", file=sys.stderr)
    raise SystemExit(1)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for(predicate, timeout: float, what: str, driver=None):
    end = time.time() + timeout
    while time.time() < end:
        try:
            value = predicate()
            if value:
                return value
        except Exception:   # the page is still being built
            pass
        time.sleep(0.25)
    fail(f"timed out after {timeout:.0f} s waiting for {what}", driver)


def settled(fn, tries: int = 8):
    """`fn()`, called again when a re-render makes an element it holds stale (JupyterLab and the
    widgets re-render whenever they like); a different error is raised at once."""
    from selenium.common.exceptions import StaleElementReferenceException
    for k in range(tries):
        try:
            return fn()
        except StaleElementReferenceException:
            if k == tries - 1:
                raise
            time.sleep(0.5)


def click(find, driver, what: str, tries: int = 6):
    """Click the element `find()` returns; retried (re-found) when a re-render makes it stale or
    an overlay takes the click, then clicked through the DOM as a last resort."""
    from selenium.common.exceptions import WebDriverException
    for k in range(tries):
        try:
            el = find()
            if k < tries - 1:
                el.click()
            else:
                driver.execute_script("arguments[0].click();", el)
            return el
        except WebDriverException:
            time.sleep(0.5)
    fail(f"could not click {what}", driver)


def rotated_dxf(path):
    """An 11 x 9 m L in metres, rotated by 30 degrees and a kilometre from the origin, as a DXF."""
    import math

    import ezdxf
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    ring = [(1000 + c * x - s * y, 2000 + s * x + c * y) for x, y in [(0, 0), (11, 0), (11, 4), (6, 4), (6, 9), (0, 9)]]
    doc = ezdxf.new("R2010")
    doc.units = ezdxf.units.M
    doc.modelspace().add_lwpolyline(ring, close=True, dxfattribs={"layer": "BOUNDARY"})
    doc.modelspace().add_line((1000 + 3 * c, 2000 + 3 * s), (1000 + 4 * c, 2000 + 4 * s), dxfattribs={"layer": "DOOR"})
    doc.saveas(path)
    return path, ring


def boundary_distance(path, ring) -> float:
    """How far (m) the BOUNDARY polyline of an exported DXF lies from `ring` (Hausdorff)."""
    import ezdxf
    from shapely.geometry import Polygon
    got = ezdxf.readfile(path).modelspace().query("LWPOLYLINE[layer=='BOUNDARY']")[0]
    return Polygon([p[:2] for p in got.get_points()]).hausdorff_distance(Polygon(ring))


def main() -> int:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    for exe in ("/usr/bin/chromium", "/usr/bin/chromedriver"):
        if not Path(exe).exists():
            fail(f"{exe} not found: apt-get install chromium chromium-driver")
    SHOTS.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="ergoshort-lab-"))
    written = {}
    for name in NOTEBOOKS:
        text = (ROOT / "notebooks" / name).read_text()
        assert "smoke: bool = False" in text
        written[name] = text.replace("smoke: bool = False", "smoke: bool = True", 1)   # as a reader would
        (work / name).write_text(written[name])
    shutil.copy(ROOT / "notebooks" / "jupytext.toml", work / "jupytext.toml")     # the project's save settings
    port, token = free_port(), secrets.token_hex(16)
    jupyter = Path(sys.executable).parent / "jupyter"
    # no tabs restored from earlier runs; autosave every 5 s (JupyterLab's default is 120 s) so the
    # check can wait past one
    settings = work / "settings" / "@jupyterlab" / "docmanager-extension"
    settings.mkdir(parents=True)
    (settings / "plugin.jupyterlab-settings").write_text('{"autosaveInterval": 5}')
    env = {**os.environ, "JUPYTERLAB_WORKSPACES_DIR": str(work / "workspaces"),
           "JUPYTERLAB_SETTINGS_DIR": str(work / "settings")}
    server = subprocess.Popen([str(jupyter), "lab", "--no-browser", f"--port={port}", "--ServerApp.ip=127.0.0.1",
                               f"--LabApp.workspaces_dir={work / 'workspaces'}",
                               f"--IdentityProvider.token={token}", f"--notebook-dir={work}"]
                              + (["--allow-root"] if os.geteuid() == 0 else []),
                              cwd=work, env=env, stdout=subprocess.DEVNULL, stderr=open(SHOTS / "jupyterlab.log", "w"))
    opts = Options()
    opts.binary_location = "/usr/bin/chromium"
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={work / 'chrome'}", "--window-size=1400,1000"):
        opts.add_argument(flag)
    driver = None
    try:
        wait_for(lambda: socket.create_connection(("127.0.0.1", port), timeout=1), 60, "JupyterLab to listen")
        driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
        opened_at = {}

        def open_and_run(name):
            opened_at[name] = time.time()
            driver.get(f"http://127.0.0.1:{port}/lab/tree/{name}?token={token}")
            wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, ".jp-NotebookPanel .jp-Cell"), 90,
                     f"{name} to open as a notebook", driver)
            wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, ".jp-Notebook-ExecutionIndicator[data-status='idle']"),
                     90, "the kernel to start by itself", driver)
            if driver.find_elements(By.CSS_SELECTOR, ".jp-Dialog"):
                fail("a dialog opened (kernel selection?)", driver)
            driver.save_screenshot(str(SHOTS / f"{name[:2]}-opened.png"))

            def panel():
                """This notebook's panel: the one the current tab labelled `name` points at (a
                reload restores earlier tabs too, and their panels can show for a moment)."""
                tabs = [t for t in driver.find_elements(By.CSS_SELECTOR, ".lm-DockPanel .lm-TabBar-tab.lm-mod-current")
                        if t.text.strip() == name]
                return driver.find_element(By.ID, tabs[0].get_attribute("data-id")) if tabs else None

            def started():
                def look():
                    here = panel()
                    prompts = here.find_elements(By.CSS_SELECTOR, ".jp-InputPrompt") if here is not None else []
                    return any(p.text.strip() not in ("", "[ ]:") for p in prompts)
                return settled(look)

            def second_cell():
                return wait_for(lambda: panel().find_elements(By.CSS_SELECTOR, ".jp-Cell")[1:], 60,
                                f"{name}'s cells to be shown", driver)[0]

            for _ in range(3):           # focus the notebook, then Run > Run All Cells; retry if nothing started
                settled(lambda: driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", second_cell()))
                click(lambda: second_cell().find_element(By.CSS_SELECTOR, ".jp-InputPrompt"), driver, "a cell")
                click(lambda: [e for e in driver.find_elements(By.CSS_SELECTOR, ".lm-MenuBar-itemLabel")
                               if e.text == "Run"][0], driver, "the Run menu")
                click(lambda: wait_for(lambda: [e for e in driver.find_elements(By.CSS_SELECTOR, ".lm-Menu-itemLabel")
                                                if e.text == "Run All Cells"], 10, "the Run All Cells menu item",
                                       driver)[0], driver, "Run All Cells")
                end = time.time() + 15
                while time.time() < end and not started():
                    time.sleep(0.25)
                if started():
                    return
            fail(f"{name}: Run All Cells did not start the cells", driver)

        def figure():
            imgs = driver.find_elements(By.CSS_SELECTOR, ".jp-Cell:last-child .jp-OutputArea-output img")
            return imgs[-1].get_attribute("src") if imgs else None

        # notebook 03: the loss explorer
        open_and_run(NOTEBOOKS[0])
        def slider():
            return wait_for(lambda: [s for s in driver.find_elements(By.CSS_SELECTOR, ".widget-slider")
                                     if "move x" in s.text], 180, "the explorer's controls", driver)[0]

        slider()
        before = wait_for(figure, 60, "the explorer's figure", driver)
        settled(lambda: driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", slider()))
        driver.save_screenshot(str(SHOTS / "explorer-before.png"))
        click(lambda: slider().find_element(By.CSS_SELECTOR, ".noUi-handle"), driver, "the slider handle")
        for _ in range(12):
            settled(lambda: slider().find_element(By.CSS_SELECTOR, ".noUi-handle").send_keys(Keys.ARROW_RIGHT))
        readout = wait_for(lambda: slider().find_element(By.CSS_SELECTOR, ".widget-readout").text not in ("", "0") and
                           slider().find_element(By.CSS_SELECTOR, ".widget-readout").text, 20, "the slider to move", driver)
        after = wait_for(lambda: (figure() != before) and figure(), 60, "the figure to be redrawn", driver)
        settled(lambda: driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", slider()))
        driver.save_screenshot(str(SHOTS / "explorer-after.png"))
        print(f"notebook 03: opened as a notebook, kernel started with no dialog, move x -> {readout}, "
              f"figure redrawn ({len(before)} -> {len(after)} characters of PNG data URI)")

        # notebook 08: the plan studio
        from selenium.webdriver.support.ui import Select

        def button(label):
            return wait_for(lambda: [b for b in driver.find_elements(By.CSS_SELECTOR, "button.jupyter-button")
                                     if b.text == label], 240, f"the studio's {label!r} button", driver)[0]

        def rooms():
            pre = driver.find_elements(By.CSS_SELECTOR, "pre.studio-rooms")
            return pre[-1].text.splitlines() if pre else []

        driver.find_element(By.CSS_SELECTOR, ".jp-NotebookPanel-toolbar")   # still on a notebook
        open_and_run(NOTEBOOKS[1])
        settled(lambda: driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", button("Generate")))
        click(lambda: button("Generate"), driver, "Generate")
        first = wait_for(lambda: len(rooms()) >= 3 and rooms(), 180, "a generated plan", driver)

        def lock_list():
            return Select(wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, ".widget-select-multiple select"),
                                   30, "the lock list", driver)[0])

        wait_for(lambda: len(lock_list().options) == len(first), 30, "the lock list to list the rooms", driver)
        chosen = [1, 2]

        def selected() -> bool:
            return [o.text for o in lock_list().all_selected_options] == [lock_list().options[k].text for k in chosen]

        # the widget re-renders from the kernel's copy of its value, which may still hold the first
        # selection alone: select again until both stay selected for a moment
        for _ in range(4):
            for k in chosen:
                settled(lambda: lock_list().select_by_index(k))
            time.sleep(1.5)
            if settled(selected):
                break
        wait_for(lambda: settled(selected), 30, "the two rooms to be selected", driver)
        locked = [first[k].split(": ", 1)[1] for k in chosen]
        click(lambda: button("Regenerate the rest"), driver, "Regenerate the rest")
        second = wait_for(lambda: rooms() != first and "(locked, was" in "\n".join(rooms()) and rooms(), 180,
                          "the regenerated plan", driver)
        driver.save_screenshot(str(SHOTS / "studio-after.png"))
        got = [re.sub(r" \(locked, was \d+\)", "", line.split(": ", 1)[1]) for line in second[:len(chosen)]]
        if got != locked:
            fail(f"locked rooms changed: {locked} -> {got}", driver)
        print(f"notebook 08: generated {len(first)} rooms, locked {len(chosen)}, regenerated {len(second)} rooms; "
              "the locked rooms stayed exactly as they were")

        # notebook 08: a drawing uploaded through the file input, planned and exported in its frame
        drawing, ring = rotated_dxf(work / "upload_flat.dxf")
        exported = ROOT / "build" / "studio" / "dxf" / "upload_flat.dxf"
        exported.unlink(missing_ok=True)          # this check's own file from an earlier run
        # The upload button clicks a file input that is not in the page, which opens the system's file
        # dialog; headless, the dialog is replaced: that input is put into the page when clicked, and
        # the file is typed into it (selenium's way of choosing a file), which fires the widget's change.
        driver.execute_script("""
            const click = HTMLInputElement.prototype.click;
            HTMLInputElement.prototype.click = function () {
                if (this.type !== 'file') return click.call(this);
                this.id = 'picked-file'; this.style.display = 'block'; document.body.appendChild(this);
            };""")
        upload = wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, "button.widget-upload"), 30,
                          "the studio's upload button", driver)[0]
        settled(lambda: driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", upload))
        click(lambda: driver.find_element(By.CSS_SELECTOR, "button.widget-upload"), driver, "your outline")
        wait_for(lambda: driver.find_elements(By.ID, "picked-file"), 10, "the file input", driver)[0].send_keys(str(drawing))
        wait_for(lambda: "rotated by -30.00 degrees" in driver.page_source, 60, "the upload's fitting report", driver)
        click(lambda: button("Generate"), driver, "Generate")
        wait_for(lambda: rooms() and not any("(locked" in r for r in rooms()) and rooms(), 180,
                 "a plan for the uploaded outline", driver)
        click(lambda: button("Export"), driver, "Export")
        wait_for(lambda: "exported 4 files to" in driver.page_source, 120, "the export's status line", driver)
        wait_for(lambda: driver.find_elements(By.CSS_SELECTOR, ".jp-Notebook-ExecutionIndicator[data-status='idle']"),
                 60, "the kernel to be idle", driver)
        driver.save_screenshot(str(SHOTS / "studio-upload.png"))
        far = boundary_distance(exported, ring)
        if not far < 0.05:
            fail(f"the exported plan's boundary lies {far:.3f} m from the uploaded outline", driver)
        # the status line links each file for download, the file inside the link
        import base64
        links = {a.get_attribute("download"): a.get_attribute("href")
                 for a in driver.find_elements(By.CSS_SELECTOR, "a[download]")}
        href = links.get("upload_flat.dxf") or ""
        if not href.startswith("data:") or base64.b64decode(href.split(",", 1)[1]) != exported.read_bytes():
            fail(f"no download link in the export's status line carries the exported DXF (links: {sorted(links)})",
                 driver)
        print(f"notebook 08: uploaded a DXF rotated by 30 degrees, generated, exported; the exported boundary lies "
              f"within {far * 100:.1f} cm of the drawn outline")

        # both notebooks ran (so their tabs are dirty) and stayed open: autosave writes them, and
        # their files must keep their bytes, with no paired .ipynb beside them
        wait_for(lambda: all((work / n).stat().st_mtime > opened_at[n] for n in NOTEBOOKS), 60,
                 "an autosave of both notebooks", driver)
        changed = [n for n in NOTEBOOKS if (work / n).read_text() != written[n]]
        extra = sorted(p.name for p in work.iterdir() if p.suffix == ".ipynb")
        if changed or extra:
            fail(f"saving from JupyterLab changed {changed or 'nothing'} and wrote {extra or 'nothing else'}", driver)
        print(f"autosaved {len(NOTEBOOKS)} notebooks after running them: the files are unchanged")
        print("browser test passed")
        return 0
    finally:
        if driver is not None:
            driver.quit()
        server.terminate()
        try:
            server.wait(20)
        except subprocess.TimeoutExpired:
            server.kill()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    from selenium.common.exceptions import WebDriverException
    try:
        raise SystemExit(main())
    except WebDriverException as e:
        print(f"browser test failed: {type(e).__name__}: {e.msg.splitlines()[0] if e.msg else ''} "
              f"(screenshots in {SHOTS})", file=sys.stderr)
        raise SystemExit(1)
