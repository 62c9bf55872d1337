#!/usr/bin/env python3
"""Browser test of the web page (GET /): headless Debian chromium driven over W3C WebDriver.

Python 3 standard library only. It starts its own daemon (`drivetrain serve` on a free
loopback port, fresh database, a token file so the token path is the one exercised) and its
own chromedriver, then, as a user would:
  1. opens /, sees the 401 banner (the page is public, the API is not), enters the token;
  2. types a negative engine speed, submits, and finds the server's message by that field;
  3. submits a short `local` job through the form, waits for it to succeed in the job list,
     selects it and checks the five plot images (naturalWidth/Height > 0), the kinds each
     plot offers (GET /v1/model's plot_kinds) and a plot drawn as another kind;
  4. submits a `healthy` job, selects the first job again, picks the healthy one in
     "Compare with", and checks the five images again (and that they asked for compare=);
     downloads a CSV through its link (fetched with the token); finds no console error but
     the expected 401s (so no CSP violation, no script error);
  5. runs a study through its form (depth in 3 steps) and finds its ranking, plot and CSV;
  6. saves a full-page screenshot (path printed).
Every exit path (success, failure, SIGTERM/SIGINT) ends the browser session, chromedriver's
process group (chromium with it) and the daemon; PR_SET_PDEATHSIG covers a SIGKILL of this
process.

usage: test_browser.py --bin build/.../drivetrain --out DIR [--chromedriver PATH]
                       [--chromium PATH] [--keep]
"""
import argparse
import base64
import ctypes
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

ELEM = "element-6066-11e4-a52e-4f735466cecf"  # the W3C WebDriver element key
TOKEN = "browser-test-token-0123456789"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--disable-dev-shm-usage", "--window-size=1600,1200", "--hide-scrollbars"]


def log(msg):
    print(f"[{time.monotonic() - T0:6.2f}s] {msg}", flush=True)


def die_with_parent():
    """preexec_fn: the child gets SIGKILL when this process dies, whatever the way."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait(fn, timeout, what, every=0.1):
    """Calls fn until it returns something truthy; that value, or AssertionError."""
    end = time.monotonic() + timeout
    last = None
    while time.monotonic() < end:
        try:
            v = fn()
            if v:
                return v
        except (WebDriverError, OSError) as e:  # OSError: not listening yet
            last = e
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}"
                         + (f" (last error: {last})" if last else ""))


class WebDriverError(Exception):
    pass


class Browser:
    """The few WebDriver commands the test needs."""

    def __init__(self, url):
        self.url = url
        self.session = None

    def call(self, method, path, body=None, timeout=60):
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(self.url + path, data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                return json.load(r).get("value")
        except urllib.error.HTTPError as e:
            try:
                v = json.load(e).get("value", {})
                msg = f"{v.get('error')}: {v.get('message', '')[:300]}"
            except Exception:
                msg = str(e)
            raise WebDriverError(f"{method} {path}: {msg}") from None

    def s(self, method, path, body=None):
        return self.call(method, f"/session/{self.session}{path}", body)

    def start(self, chromium, user_data_dir):
        caps = {"capabilities": {"alwaysMatch": {
            "browserName": "chrome", "pageLoadStrategy": "normal",
            "goog:loggingPrefs": {"browser": "ALL"},
            "goog:chromeOptions": {"binary": chromium,
                                   "args": FLAGS + [f"--user-data-dir={user_data_dir}"]}}}}
        v = self.call("POST", "/session", caps, timeout=90)
        self.session = v["sessionId"]
        return v["capabilities"].get("browserVersion", "?")

    def quit(self):
        if self.session:
            try:
                self.call("DELETE", f"/session/{self.session}", timeout=15)
            except Exception:
                pass
            self.session = None

    def console_errors(self):
        """SEVERE console entries since the last call (chromedriver's log extension)."""
        logs = self.s("POST", "/se/log", {"type": "browser"})
        return [e["message"] for e in logs if e.get("level") == "SEVERE"]

    def js(self, script, *args):
        return self.s("POST", "/execute/sync", {"script": script, "args": list(args)})

    def find(self, css):
        return self.s("POST", "/element", {"using": "css selector", "value": css})[ELEM]

    def click(self, css):
        self.s("POST", f"/element/{self.find(css)}/click", {})

    def type(self, css, text, clear=True):
        e = self.find(css)
        if clear:
            self.s("POST", f"/element/{e}/clear", {})
        self.s("POST", f"/element/{e}/value", {"text": text})

    def select(self, css, value):
        """Picks an <option> by value as a user would (click on the option)."""
        self.click(f"{css} option[value='{value}']")


def form_field(path):
    return "#f-" + path.replace(".", "-")


def check_plots(b, want_compare):
    """Waits for the five plots of the selected job and checks every image."""
    def settled():
        st = b.js("return [...document.querySelectorAll('#plots .plot')]"
                  ".map(f => f.dataset.state);")
        if "error" in st:
            msg = b.js("return [...document.querySelectorAll('#plots .plot .err')]"
                       ".map(e => e.textContent).join('; ');")
            raise AssertionError(f"a plot failed to load: {msg}")
        return len(st) == 5 and all(s == "loaded" for s in st) and st
    wait(settled, 60, "five loaded plots")
    imgs = b.js("""return [...document.querySelectorAll('#plots img')].map(i => ({
        name: i.dataset.name, w: i.naturalWidth, h: i.naturalHeight, done: i.complete,
        blob: i.src.startsWith('blob:')}));""")
    assert len(imgs) == 5, f"expected 5 plot images, found {len(imgs)}"
    for i in imgs:
        assert i["done"] and i["w"] > 0 and i["h"] > 0 and i["blob"], f"plot image not loaded: {i}"
    plots = b.js("return performance.getEntriesByType('resource').map(e => e.name)"
                 ".filter(n => n.includes('/plots/')).slice(-5);")
    for u in plots:
        assert ("compare=" in u) == want_compare, f"plot request {u}: compare expected {want_compare}"
    log("plots ok: " + ", ".join(f"{i['name']} {i['w']}x{i['h']}" for i in imgs))
    # The indicators table (from the job's full object; the polled list is view=brief):
    # one row per plotted signal, each with four finite numbers.
    def indicators():
        rows = b.js("return [...document.querySelectorAll('table.ind tbody tr')]"
                    ".map(r => [...r.querySelectorAll('td.num')].map(c => c.textContent));")
        return len(rows) == 5 and all(len(r) == 4 and all(c.strip() for c in r) for r in rows) and rows
    wait(indicators, 20, "the indicators table of five signals")


def check_kinds(b):
    """Each plot's kind select offers API.md's five kinds (the page has them from GET
    /v1/model's plot_kinds); choosing order for the first plot asks for kind=order and draws
    it; spectrum again restores it."""
    kinds = b.js("return [...document.querySelectorAll('#plots select')]"
                 ".map(s => [...s.options].map(o => o.value).join(' '));")
    want = "time spectrum tsa envelope order"
    assert kinds == [want] * 5, f"plot kind choices {kinds}, expected five of {want!r}"
    for kind in ("order", "spectrum"):
        b.select("#p-kind-0", kind)
        check_plots(b, want_compare=False)
        urls = b.js("return performance.getEntriesByType('resource').map(e => e.name)"
                    ".filter(n => n.includes('/plots/dte.png') && !n.includes('kind=tsa')).slice(-1);")
        assert urls and f"kind={kind}" in urls[0], f"dte plot request {urls}: kind={kind} expected"
    log("plot kinds ok: " + want)


def check_diag(b, want_compare):
    """The diagnostics section: the dte TSA plot loaded (with compare= when a job is chosen),
    the TSA indicators of the five signals, and with a comparison the ranking, sorted."""
    def plot():
        st = b.js("const f = document.getElementById('tsa-plot'); return f && f.dataset.state;")
        if st == "error":
            raise AssertionError("TSA plot failed: " + b.js(
                "return document.querySelector('#tsa-plot .err').textContent;"))
        return st == "loaded" and b.js("return document.querySelector('#tsa-plot img').naturalWidth;")
    wait(plot, 60, "the TSA plot")
    urls = b.js("return performance.getEntriesByType('resource').map(e => e.name)"
                ".filter(n => n.includes('kind=tsa')).slice(-1);")
    assert urls and ("compare=" in urls[0]) == want_compare, f"TSA plot request {urls}"

    def rows():
        r = b.js("return [...document.querySelectorAll('table.tsaind tbody tr')]"
                 ".map(r => [...r.querySelectorAll('td.num')].map(c => c.textContent));")
        return len(r) == 5 and all(len(x) == 7 and all(c.strip() for c in x) for x in r) and r
    wait(rows, 20, "the TSA indicators of five signals")
    if want_compare:
        def ranking():
            # [auc, change dB] of each row, as served (no change: last)
            r = b.js("return [...document.querySelectorAll('table.ranking tbody tr')]"
                     ".map(r => [parseFloat(r.dataset.auc), parseFloat(r.dataset.change)]);")
            return len(r) > 0 and [(a, c if c == c else float('-inf')) for a, c in r]
        ranked = wait(ranking, 30, "the ranking table")
        assert ranked == sorted(ranked, reverse=True), f"ranking not by auc then change: {ranked}"
        log(f"diagnostics ok: ranking of {len(ranked)}, top auc {ranked[0][0]:.2f}, "
            f"change {ranked[0][1]:+.1f} dB")
        # the SNR field and the channel filter ask /v1/compare again: the note says the SNR,
        # and every channel brings internal ones into the ranking
        def sensors():
            return b.js("return [...document.querySelectorAll('table.ranking tbody tr')]"
                        ".map(r => r.children[2].textContent);")
        assert "internal" not in sensors(), f"internal channel ranked by default: {sensors()}"
        b.js("const s = document.getElementById('d-snr'); s.value = '20';"
             "s.dispatchEvent(new Event('change'));")
        wait(lambda: "at 20 dB SNR" in (b.js("const n = document.getElementById('ranking-note');"
                                             "return n ? n.textContent : '';") or ""),
             30, "the ranking at 20 dB")
        b.js("const c = document.getElementById('d-channels'); c.value = 'all';"
             "c.dispatchEvent(new Event('change'));")
        wait(lambda: "every channel" in (b.js("const n = document.getElementById('ranking-note');"
                                               "return n ? n.textContent : '';") or ""),
             30, "the ranking of every channel")
        log(f"ranking at 20 dB, every channel: sensors {sorted(set(sensors()))}")
    else:
        log("diagnostics ok: TSA plot and indicators")


def job_ids(b, state):
    return b.js("return [...document.querySelectorAll('#jobs .job')]"
                ".filter(e => e.dataset.state === arguments[0]).map(e => e.dataset.id);", state)


def submit(b, scenario, label, fields):
    b.select("#f-scenario", scenario)
    b.type("#f-label", label)
    for path, v in fields.items():
        b.type(form_field(path), v)
    b.click("#submit")


def run(args, tmp, procs):
    token_file = os.path.join(tmp, "token")
    with open(token_file, "w") as f:
        f.write(TOKEN + "\n")
    daemon_log = os.path.join(tmp, "daemon.log")
    port_file = os.path.join(tmp, "daemon.port")  # the start contract: "PORT\n", by rename
    procs["daemon_log"] = daemon_log
    procs["daemon"] = subprocess.Popen(
        [args.bin, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(tmp, "x.db"),
         "--token-file", token_file, "--workers", "2", "--port-file", port_file],
        stdin=subprocess.DEVNULL, stdout=open(daemon_log, "a"), stderr=subprocess.STDOUT,
        preexec_fn=die_with_parent)

    def port():
        if procs["daemon"].poll() is not None:
            raise AssertionError("the daemon exited: " + open(daemon_log).read()[-2000:])
        try:
            with open(port_file) as f:
                return int(f.read())
        except (FileNotFoundError, ValueError):
            return None
    base = f"http://127.0.0.1:{wait(port, 20, 'the daemon to listen')}"
    wait(lambda: urllib.request.urlopen(base + "/healthz", timeout=5).status == 200, 20,
         "/healthz")
    log(f"daemon up at {base}")

    dport = free_port()
    procs["driver"] = subprocess.Popen(
        [args.chromedriver, f"--port={dport}", "--allowed-ips=127.0.0.1",
         f"--log-path={os.path.join(tmp, 'chromedriver.log')}"],
        stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, preexec_fn=die_with_parent)
    b = Browser(f"http://127.0.0.1:{dport}")
    procs["browser"] = b

    def driver_up():
        try:
            return b.call("GET", "/status", timeout=2).get("ready")
        except (OSError, WebDriverError):
            return False
    wait(driver_up, 30, "chromedriver")
    version = b.start(args.chromium, os.path.join(tmp, "profile"))
    log(f"chromium {version} headless")

    # 1. the page and its assets load without a token; the API says 401, the page says so
    b.s("POST", "/url", {"url": base + "/"})
    banner = wait(lambda: b.js("const e = document.getElementById('banner');"
                               "return !e.hidden && e.textContent;"), 20, "the 401 banner")
    assert "401" in banner, banner
    log(f"banner: {banner}")
    b.type("#token", TOKEN + "\uE004")  # Tab: the change event stores it
    wait(lambda: b.js("return document.querySelectorAll('#f-scenario option').length"), 20,
         "the scenario list from /v1/model")
    assert b.js("return document.getElementById('banner').hidden;"), "banner still shown"
    units = b.js("return document.querySelector('#f-params-engine-speed_rpm')"
                 ".parentElement.textContent + '|' + document.querySelector("
                 "'#f-params-engine-speed_rpm').placeholder;")
    assert units == "rpm|800", f"speed field: unit|placeholder = {units!r}"

    # 2. a bad value: the server's message appears next to that field
    submit(b, "local", "bad speed", {"params.engine.speed_rpm": "-5"})
    sel = '[data-err="params.engine.speed_rpm"]'
    msg = wait(lambda: b.js(f"return document.querySelector('{sel}').textContent;"), 20,
               "the field error of params.engine.speed_rpm")
    same_row = b.js(f"return document.querySelector('{sel}').parentElement === "
                    "document.querySelector('#f-params-engine-speed_rpm').closest('.row');")
    assert "out of range" in msg and same_row, f"field error {msg!r}, same row: {same_row}"
    assert not job_ids(b, "queued") and not job_ids(b, "succeeded"), "a bad job was created"
    log(f"field error shown by the field: {msg!r} ({screenshot(b, args.out, 'web-error.png')})")

    # 3. a short local job through the form
    fast = {"params.engine.speed_rpm": "1200", "output.duration": "0.8", "output.discard": "0.4"}
    submit(b, "local", "local tooth 0", fast)
    first = wait(lambda: job_ids(b, "succeeded"), 90, "the local job to succeed")[0]
    assert not b.js("return document.getElementById('form-error').hidden ? '' : "
                    "document.getElementById('form-error').textContent;"), "form error shown"
    log(f"job {first} succeeded")
    b.click(f"#jobs .job[data-id='{first}']")
    check_plots(b, want_compare=False)
    check_diag(b, want_compare=False)
    check_kinds(b)

    # 4. a healthy job, then the local one against it
    submit(b, "healthy", "healthy", fast)
    wait(lambda: len(job_ids(b, "succeeded")) == 2, 90, "the healthy job to succeed")
    second = [i for i in job_ids(b, "succeeded") if i != first][0]
    log(f"job {second} succeeded")
    b.click(f"#jobs .job[data-id='{first}']")
    wait(lambda: b.js("return !!document.querySelector(\"#p-compare option[value='\" + "
                      "arguments[0] + \"']\");", second), 20, "the compare option")
    check_plots(b, want_compare=False)
    b.select("#p-compare", second)
    check_plots(b, want_compare=True)
    check_diag(b, want_compare=True)

    # a data link: fetched with the token (blob download), answered 200
    url = b.js("return document.querySelector('.downloads a[href$=\"/spectra/dte?format=csv\"]')"
               ".href;")
    b.click('.downloads a[href$="/spectra/dte?format=csv"]')
    st = wait(lambda: b.js("const e = performance.getEntriesByName(arguments[0]);"
                           "return e.length && e[e.length - 1].responseStatus;", url), 20,
              "the spectrum CSV download")
    assert st == 200, f"GET {url} answered {st}"

    # a study through its form: depth 0..0.5 in 3 steps on the local scenario; its progress,
    # the ranking table, the plot of the best detector and the table CSV link (200)
    b.type("#s-f0-count", "3")
    b.click("#study-submit")
    wait(lambda: b.js("const h = document.getElementById('study-head');"
                      "return h && h.textContent.endsWith('succeeded');"), 180, "the study to succeed")
    nrank = wait(lambda: b.js("return document.querySelectorAll('#study-ranking tbody tr').length;"),
                 30, "the study ranking")
    wait(lambda: b.js("const i = document.getElementById('study-plot');"
                      "return i && i.complete && i.naturalWidth > 0;"), 60, "the study plot")
    curl_ = b.js("return document.getElementById('study-csv').href;")
    b.click("#study-csv")
    st = wait(lambda: b.js("const e = performance.getEntriesByName(arguments[0]);"
                           "return e.length && e[e.length - 1].responseStatus;", curl_), 20,
              "the study CSV download")
    assert st == 200, f"GET {curl_} answered {st}"
    log(f"study ok: ranking of {nrank}, plot and CSV")

    # expected console errors: the 401s before the token was entered and the 422 of the bad
    # speed, nothing else (a CSP violation or a script error would show here)
    errs = [m for m in b.console_errors()
            if not re.search(r"status of 401|/v1/jobs - .*status of 422", m)]
    assert not errs, "console errors: " + "; ".join(errs)

    # 5. the screenshot, whole page: grow the window until the viewport holds the document
    for _ in range(3):
        inner, doc, outer = b.js("return [innerHeight, document.documentElement.scrollHeight,"
                                 " outerHeight];")
        if inner >= doc:
            break
        b.s("POST", "/window/rect", {"width": 1600, "height": min(doc + outer - inner, 4000)})
        time.sleep(0.5)
    check_plots(b, want_compare=True)  # a resize reloads the plots
    log(f"screenshot: {screenshot(b, args.out, 'web.png')}")


def screenshot(b, folder, name):
    os.makedirs(folder, exist_ok=True)
    path = os.path.abspath(os.path.join(folder, name))
    with open(path, "wb") as f:
        f.write(base64.b64decode(b.s("GET", "/screenshot")))
    return path


def cleanup(procs):
    b = procs.get("browser")
    if b:
        b.quit()
    d = procs.get("driver")
    if d:
        try:
            os.killpg(d.pid, signal.SIGTERM)  # chromedriver and any chromium it left
        except ProcessLookupError:
            pass
        try:
            d.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(d.pid, signal.SIGKILL)
            d.wait()
        try:
            os.killpg(d.pid, signal.SIGKILL)  # stragglers of the group
        except ProcessLookupError:
            pass
    p = procs.get("daemon")
    if p and p.poll() is None:
        p.terminate()
        try:
            p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True, help="folder for the screenshot")
    ap.add_argument("--chromedriver", default=shutil.which("chromedriver") or "chromedriver")
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    for exe in (args.chromedriver, args.chromium):
        if not shutil.which(exe):
            print(f"test_browser: {exe} not found (Debian: apt-get install chromium "
                  "chromium-driver)", file=sys.stderr)
            return 1

    def on_signal(sig, frame):
        raise SystemExit(128 + sig)
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    tmp = tempfile.mkdtemp(prefix="dt-browser-")
    procs = {}
    ok = False
    try:
        run(args, tmp, procs)
        ok = True
    except (AssertionError, WebDriverError, OSError) as e:
        print(f"FAIL: {e}", file=sys.stderr)
        if procs.get("browser") and procs["browser"].session:
            try:
                fail = screenshot(procs["browser"], args.out, "web-failure.png")
                print(f"screenshot of the failure: {fail}", file=sys.stderr)
            except Exception:
                pass
        if procs.get("daemon_log"):
            print("daemon log (tail):\n" + open(procs["daemon_log"]).read()[-3000:],
                  file=sys.stderr)
    finally:
        cleanup(procs)
        if args.keep or not ok:
            print(f"temporary folder kept: {tmp}", file=sys.stderr)
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    log("PASS" if ok else "FAILED")
    return 0 if ok else 1


T0 = time.monotonic()
if __name__ == "__main__":
    sys.exit(main())
