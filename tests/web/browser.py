#!/usr/bin/env python3
"""The page (web/) in a real browser: Debian's chromium, headless, driven by Selenium with
Debian's chromedriver. Serves the built page on 127.0.0.1, then checks that

- it opens on the W = 20 preset and starts running on its own;
- a refused value (rho_L + rho_S = 1.2) shows the library's own status and message;
- the paper's default case (W = 40, one click) shows the golden state hash after 0, 1,000
  and 10,000 steps and the golden Phi (M = 40) after 10,000, bit for bit;
- the tray canvas shows grey L and black S particles, and the Phi plot is drawn;

and saves a screenshot. With --measure SECONDS it instead times steps per second for
both presets. Run by tests/web.sh, which builds the page and installs what this needs.
"""

import argparse
import functools
import http.server
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import Select, WebDriverWait

ROOT = Path(__file__).resolve().parents[2]
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--window-size=1200,1000",
]


def golden():
    values = {}
    for line in (ROOT / "tests/golden/values.txt").read_text().splitlines():
        if " = " in line and not line.startswith("#"):
            key, value = line.split(" = ", 1)
            values[key.strip()] = value.strip()
    return values


def bits(x):
    return "0x%016x" % struct.unpack("<Q", struct.pack("<d", x))[0]


class Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def serve(site):
    handler = functools.partial(Quiet, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/"


def browser(profile):
    options = Options()
    options.binary_location = "/usr/bin/chromium"
    for flag in FLAGS + [f"--user-data-dir={profile}"]:
        options.add_argument(flag)
    # The driver path is given, so Selenium Manager never looks for (or downloads) one.
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)


class Page:
    def __init__(self, driver):
        self.d = driver

    def text(self, id_):
        return self.d.find_element(By.ID, id_).text

    def body(self, name):
        return self.d.find_element(By.TAG_NAME, "body").get_attribute(f"data-{name}")

    def wait(self, what, check, timeout=60):
        try:
            WebDriverWait(self.d, timeout, poll_frequency=0.05).until(lambda _: check())
        except Exception:
            logs = "\n".join(str(e) for e in self.d.get_log("browser"))
            raise SystemExit(f"FAIL: timed out after {timeout} s waiting for {what}\n{logs}")

    def set(self, name, value):
        field = self.d.find_element(By.NAME, name)
        field.clear()
        field.send_keys(str(value))

    def form(self, name):
        return self.d.find_element(By.NAME, name).get_attribute("value")

    def click(self, css):
        self.d.find_element(By.CSS_SELECTOR, css).click()

    def run_to(self, step, steps_per_frame, timeout):
        self.set("pause_at", step)
        Select(self.d.find_element(By.NAME, "steps_per_frame")).select_by_visible_text(str(steps_per_frame))
        self.click("#play")
        self.wait(
            f"the run to pause at step {step}",
            lambda: self.body("running") == "no" and self.body("step") == str(step),
            timeout,
        )

    def preset(self, name, particles):
        self.click(f'[data-preset="{name}"]')
        self.wait(f"the {name} preset ({particles})", lambda: self.text("particles") == particles)


failures = []


def check(ok, what):
    print(("ok   " if ok else "FAIL ") + what)
    if not ok:
        failures.append(what)


# Canvas pixels by colour: S black, L grey (150), background white, anything else.
CANVAS_COLOURS = """
const c = document.getElementById(arguments[0]);
const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
const n = {black: 0, grey: 0, white: 0, other: 0, total: d.length / 4};
for (let i = 0; i < d.length; i += 4) {
  const [r, g, b] = [d[i], d[i + 1], d[i + 2]];
  if (r < 30 && g < 30 && b < 30) n.black++;
  else if (Math.abs(r - 150) < 12 && Math.abs(g - 150) < 12 && Math.abs(b - 150) < 12) n.grey++;
  else if (r > 245 && g > 245 && b > 245) n.white++;
  else n.other++;
}
return n;
"""


def library_message(site, rho_large, rho_small):
    """The message the wasm library itself gives (through node), to compare with the page's."""
    script = (
        "import { readFileSync } from 'node:fs';"
        f"import {{ load }} from '{ROOT}/web/shaketray.js';"
        f"const lib = await load(readFileSync('{site}/shaketray.wasm'));"
        "const sys = lib.create(lib.defaultParams(2), 8192);"
        f"try {{ sys.setAreaFractions({rho_large}, {rho_small}, 1); }} catch (e) {{ console.log(e.message); }}"
    )
    out = subprocess.run(["node", "--input-type=module", "-e", script], capture_output=True, text=True, check=True)
    return out.stdout.strip()


def test(page, url, shots, site):
    g = golden()
    d = page.d

    # Opening: the W = 20 preset, running by itself.
    d.get(url)
    page.wait("the page to load the library", lambda: page.body("state") == "ready")
    page.wait("the opening preset", lambda: page.text("particles") != "–")
    check(page.text("particles") == "662 (153 L + 509 S)", f"opens on W = 20: {page.text('particles')}")
    page.wait("the opening run to step", lambda: int(page.body("step") or 0) > 0, 30)
    check(True, f"the opening run steps by itself (step {page.body('step')})")

    # The rest from a paused start.
    d.get(url + "?play=0")
    page.wait("the page to load the library", lambda: page.body("state") == "ready")
    page.wait("the opening preset", lambda: page.text("particles") == "662 (153 L + 509 S)")

    # A refused value: the library's message, on the page.
    page.set("rho_large", "0.6")
    page.set("rho_small", "0.6")
    page.click("#reset")
    page.wait("the refusal message", lambda: d.find_element(By.ID, "error").is_displayed())
    shown = page.text("error")
    expected = library_message(site, 0.6, 0.6)
    check(shown == expected and "1.2" in shown, f"rho_L + rho_S = 1.2 shows the library's message: {shown!r}")
    check(page.text("particles") == "662 (153 L + 509 S)", "the refused values leave the previous state")

    # The paper's default case, one click away: golden hashes and Phi.
    page.preset("paper", "2648 (611 L + 2037 S)")
    check(not d.find_element(By.ID, "error").is_displayed(), "a state that was made clears the message")
    check(page.text("hash") == g["paper_2d.placed.hash"], f"placed: hash {page.text('hash')}")
    page.run_to(1000, 500, 60)
    check(page.text("hash") == g["paper_2d.steps_1000.hash"], f"1,000 steps: hash {page.text('hash')}")
    page.run_to(10000, 1000, 180)
    hash_10000 = page.text("hash")
    phi = float(page.text("phi-value"))
    check(hash_10000 == g["paper_2d.steps_10000.hash"], f"10,000 steps: hash {hash_10000}")
    check(
        bits(phi) == g["paper_2d.steps_10000.phi_m40_bits"],
        f"10,000 steps: {page.text('phi-label')} = {phi} (bits {bits(phi)})",
    )
    check(page.text("time") == "1.000 s", f"simulated time {page.text('time')}")

    # Not blank: both species drawn to scale, and a Phi curve.
    n = d.execute_script(CANVAS_COLOURS, "tray")
    black, grey = n["black"] / n["total"], n["grey"] / n["total"]
    check(black > 0.03 and grey > 0.05, f"tray canvas: {black:.1%} black (S), {grey:.1%} grey (L) pixels")
    n = d.execute_script(CANVAS_COLOURS, "phi")
    check(n["black"] > 500, f"Phi plot canvas: {n['black']} black pixels")

    shots.parent.mkdir(parents=True, exist_ok=True)
    d.save_screenshot(str(shots))
    print(f"screenshot: {shots}")
    print(f"the page printed hash {hash_10000} and Phi = {phi} after 10,000 steps")

    # A Fig. 1 preset on the same tray: (b), (0.30, 0.55) at W = 40.
    page.click('[data-fig1="b"]')
    page.wait(
        "the Fig. 1 (b) state, 5093 particles at step 0",
        lambda: page.text("particles") == "5093 (611 L + 4482 S)" and page.body("step") == "0",
    )
    check(page.form("box_size") == "40", "Fig. 1 (b) places its 5093 particles on the same W = 40 tray")


def measure(page, url, seconds):
    """Steps per second the page sustains, per preset, over `seconds` after a warm-up."""
    d = page.d
    d.get(url + "?play=0")
    page.wait("the page to load the library", lambda: page.body("state") == "ready")
    quarter, paper = ("quarter", "662 (153 L + 509 S)"), ("paper", "2648 (611 L + 2037 S)")
    # The default 200 steps per frame, then enough that stepping, not the display, sets the pace.
    for (name, particles), spf in [(quarter, 200), (quarter, 2000), (paper, 200), (paper, 1000)]:
        page.preset(name, particles)
        page.set("pause_at", "")
        Select(d.find_element(By.NAME, "steps_per_frame")).select_by_visible_text(str(spf))
        page.click("#play")
        time.sleep(2.0)
        s0, t0 = int(page.body("step")), time.perf_counter()
        time.sleep(seconds)
        s1, t1 = int(page.body("step")), time.perf_counter()
        shown = page.text("rate") + "; " + page.text("rate-detail")
        page.click("#play")
        print(f"{name}: N = {particles}, {spf} steps per frame: {(s1 - s0) / (t1 - t0):,.0f} steps/s "
              f"({s1 - s0} steps in {t1 - t0:.2f} s); the page shows {shown}")


def showcase(page, url, steps, path):
    """The opening preset run to `steps`, for the docs' screenshot."""
    d = page.d
    d.get(url + "?play=0")
    page.wait("the page to load the library", lambda: page.body("state") == "ready")
    page.wait("the opening preset", lambda: page.text("particles") != "–")
    page.run_to(steps, 2000, 600)
    path.parent.mkdir(parents=True, exist_ok=True)
    d.save_screenshot(str(path))
    print(f"screenshot after {steps} steps: {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--site", default=str(ROOT / "target/web"), help="the built page (web/build.sh)")
    ap.add_argument("--screenshot", default=str(ROOT / "target/web-test/page.png"))
    ap.add_argument("--measure", type=float, metavar="SECONDS", help="time both presets instead of testing")
    ap.add_argument("--showcase", type=int, metavar="STEPS", help="run the opening preset to STEPS, then screenshot")
    a = ap.parse_args()
    server, url = serve(Path(a.site))
    with tempfile.TemporaryDirectory(prefix="shaketray-chromium-") as profile:
        driver = browser(profile)
        try:
            page = Page(driver)
            if a.measure:
                measure(page, url, a.measure)
            elif a.showcase:
                showcase(page, url, a.showcase, Path(a.screenshot))
            else:
                test(page, url, Path(a.screenshot), Path(a.site).resolve())
        finally:
            driver.quit()
            server.shutdown()
    if failures:
        print(f"browser test: {len(failures)} failed")
        sys.exit(1)
    if not (a.measure or a.showcase):
        print("browser test: all passed")


if __name__ == "__main__":
    main()
