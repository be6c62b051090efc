#!/usr/bin/env python3
"""Loads viewer pages in headless Chromium and reports what they rendered (tests/cli_view.cpp).

Drives one Chromium through its DevTools protocol over --remote-debugging-pipe (file
descriptors 3 and 4, messages ended by NUL; no WebSocket client needed): opens each page in a
tab, waits until its status line (#flexvo-status, JSON) says ready, saves a screenshot and
prints one JSON object:
  {"live": {...}, "pages": [{"url", "status": <the page's status>, "console_errors": [...],
                             "screenshot"}, ...]}
console_errors holds console.error calls, uncaught exceptions and error log entries (failed
requests among them). A live run is started only once the browser is up, so that a short run
outlasts the browser's start. Exit status 0 when every page got there, 1 on a timeout or a
browser failure (the reason on stderr). Only the Python standard library.
"""
import argparse
import base64
import fcntl
import json
import os
import re
import select
import shlex
import signal
import subprocess
import sys
import tempfile
import time


class Browser:
    def __init__(self, chromium, width, height):
        self.profile = tempfile.TemporaryDirectory(prefix="flexvo_chromium_")
        to_browser_r, self.to_browser = os.pipe()
        self.from_browser, from_browser_w = os.pipe()

        def fds():
            # Above 10 first, so that neither end overwrites the other on its way to 3 or 4.
            r = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD, 10)
            w = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD, 10)
            os.dup2(r, 3)
            os.dup2(w, 4)
            # Nothing else of ours: a browser process that outlives us must not hold a pipe
            # of the caller's open (it would wait for its end).
            os.closerange(5, os.sysconf("SC_OPEN_MAX"))

        # --no-sandbox: CI runs as root. SwiftShader: WebGL without a GPU.
        args = [chromium, "--headless", "--no-sandbox", "--remote-debugging-pipe",
                "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                "--user-data-dir=" + self.profile.name, "--no-first-run",
                "--no-default-browser-check", "--disable-extensions", "--disable-sync",
                "--disable-background-networking", "--disable-component-update", "--mute-audio",
                "--window-size=%d,%d" % (width, height), "about:blank"]
        self.proc = subprocess.Popen(args, preexec_fn=fds, close_fds=False,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        os.close(to_browser_r)
        os.close(from_browser_w)
        self.buffer = b""
        self.next_id = 0
        self.events = []

    def _read_message(self, deadline):
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from chromium")
            ready, _, _ = select.select([self.from_browser], [], [], left)
            if ready:
                chunk = os.read(self.from_browser, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed its pipe (exit status %s)" % self.proc.poll())
                self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method, params=None, session=None, timeout=20):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.to_browser, json.dumps(msg).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            m = self._read_message(deadline)
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError("%s: %s" % (method, m["error"]))
                return m.get("result", {})
            self.events.append(m)

    def close(self):
        try:
            self.call("Browser.close", timeout=5)
        except Exception:
            pass
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self.profile.cleanup()


def console_errors(events):
    errors = []
    for e in events:
        method, p = e.get("method"), e.get("params", {})
        if method == "Runtime.consoleAPICalled" and p.get("type") == "error":
            errors.append(" ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
        elif method == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            errors.append(d.get("exception", {}).get("description") or d.get("text", "exception"))
        elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
            entry = p["entry"]
            errors.append("%s %s" % (entry.get("text", ""), entry.get("url", "")))
    return errors


STATUS = "(function(){var e=document.getElementById('flexvo-status');return e?e.textContent:'';})()"
URL = re.compile(r"http://127\.0\.0\.1:[0-9]+/")


def page_status(browser, session):
    r = browser.call("Runtime.evaluate", {"expression": STATUS, "returnByValue": True}, session=session)
    try:
        return json.loads(r.get("result", {}).get("value") or "")
    except ValueError:
        return None


def check(browser, url, screenshot, timeout, min_live_events=0, run=None):
    """Opens url in a tab of its own, waits until the page is ready (and has that many live
    events; with a run: interrupts it and waits until the page is synced), saves the screenshot."""
    target = browser.call("Target.createTarget", {"url": "about:blank"})["targetId"]
    session = browser.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
    for domain in ("Runtime", "Log", "Page"):
        browser.call(domain + ".enable", session=session)
    browser.call("Page.navigate", {"url": url}, session=session)
    deadline = time.monotonic() + timeout
    status, interrupted = None, False
    while True:
        status = page_status(browser, session)
        if status and status.get("errors"):
            break
        if status and status.get("synced"):
            break  # a live run that ended (by itself or interrupted): all it wrote is here
        if status and status.get("ready") and status.get("live_events", 0) >= min_live_events:
            if run is None or status.get("synced"):
                break
            if not interrupted:
                run.send_signal(signal.SIGINT)  # a run that has finished has sent its end event
                interrupted = True
        if time.monotonic() > deadline:
            raise TimeoutError("%s: not ready after %.0f s; status: %s" % (url, timeout, status))
        time.sleep(0.1)
    # One more frame drawn after the last update, then the picture.
    browser.call("Runtime.evaluate", {"expression": "new Promise(function(r){requestAnimationFrame("
                                                    "function(){requestAnimationFrame(r);});})",
                                      "awaitPromise": True}, session=session)
    shot = browser.call("Page.captureScreenshot", {"format": "png"}, session=session)
    with open(screenshot, "wb") as f:
        f.write(base64.b64decode(shot["data"]))
    browser.call("Runtime.evaluate", {"expression": "1"}, session=session)  # events in flight
    mine = [e for e in browser.events if e.get("sessionId") == session]
    browser.call("Target.closeTarget", {"targetId": target})
    return {"url": url, "status": status, "console_errors": console_errors(mine),
            "screenshot": screenshot}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chromium", default="chromium")
    ap.add_argument("--page", nargs=2, action="append", default=[], metavar=("URL", "PNG"),
                    help="a page to load and its screenshot (repeatable)")
    ap.add_argument("--live", nargs=3, metavar=("COMMAND", "PNG", "LOG"),
                    help="once the browser is up: start COMMAND (a flexvo run --view; output to "
                         "LOG), open the URL it prints, wait for --min-live-events events, "
                         "interrupt it (SIGINT) and wait until the page holds all it wrote")
    ap.add_argument("--min-live-events", type=int, default=5)
    ap.add_argument("--timeout", type=float, default=30)
    a = ap.parse_args()
    browser = Browser(a.chromium, 1000, 640)
    report = {"pages": []}
    run = None
    try:
        browser.call("Target.getTargets")  # the browser is up
        if a.live:
            command, png, log = a.live
            with open(log, "wb") as out:
                run = subprocess.Popen(shlex.split(command), stdout=out, stderr=subprocess.STDOUT)
            deadline = time.monotonic() + a.timeout
            url = None
            while url is None:
                with open(log, "r", errors="replace") as f:
                    m = URL.search(f.read())
                url = m.group(0) if m else None
                if url is None and (run.poll() is not None or time.monotonic() > deadline):
                    raise RuntimeError("the run printed no viewer URL (exit status %s)" % run.poll())
                time.sleep(0.05)
            live = check(browser, url, png, a.timeout, a.min_live_events, run)
            live["exit_status"] = run.wait(timeout=a.timeout)
            report["live"] = live
        for url, png in a.page:
            report["pages"].append(check(browser, url, png, a.timeout))
    except Exception as e:
        print("page_check: %s" % e, file=sys.stderr)
        return 1
    finally:
        if run is not None and run.poll() is None:
            run.kill()
            run.wait()
        browser.close()
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
