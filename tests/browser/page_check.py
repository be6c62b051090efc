#!/usr/bin/env python3
"""Loads a viewer page in headless Chromium and reports what it rendered (tests/cli_view.cpp).

Drives Chromium through its DevTools protocol over --remote-debugging-pipe (file descriptors 3
and 4, messages ended by NUL; no WebSocket client needed): opens the page, waits until its
status line (#flexvo-status, JSON) says ready (and, with --min-live-events, that many live
events), saves a screenshot and prints one JSON object:
  {"status": <the page's status>, "console_errors": [...], "screenshot": PATH}
console_errors holds console.error calls, uncaught exceptions and error log entries (failed
requests among them). Exit status 0 when the page got there, 1 on a timeout or a browser
failure (the reason on stderr). Only the Python standard library.
"""
import argparse
import base64
import fcntl
import json
import os
import select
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chromium", default="chromium")
    ap.add_argument("--url", required=True)
    ap.add_argument("--screenshot", required=True)
    ap.add_argument("--min-live-events", type=int, default=0)
    ap.add_argument("--then-interrupt", type=int, default=0, metavar="PID",
                    help="after the live events: SIGINT to this process (the run), then wait until "
                         "the page holds everything it wrote (status.synced)")
    ap.add_argument("--timeout", type=float, default=30)
    a = ap.parse_args()
    browser = Browser(a.chromium, 1000, 640)
    status = None
    try:
        target = browser.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = browser.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Runtime", "Log", "Page"):
            browser.call(domain + ".enable", session=session)
        browser.call("Page.navigate", {"url": a.url}, session=session)
        deadline = time.monotonic() + a.timeout
        interrupted = False
        expression = "(function(){var e=document.getElementById('flexvo-status');return e?e.textContent:'';})()"
        while True:
            r = browser.call("Runtime.evaluate", {"expression": expression, "returnByValue": True},
                             session=session)
            text = r.get("result", {}).get("value") or ""
            try:
                status = json.loads(text)
            except ValueError:
                status = None
            if status and status.get("ready") and status.get("live_events", 0) >= a.min_live_events:
                if not a.then_interrupt or status.get("synced"):
                    break
                if not interrupted:
                    try:
                        os.kill(a.then_interrupt, signal.SIGINT)
                    except ProcessLookupError:
                        pass  # the run has finished by itself: it sent its end event
                    interrupted = True
            if status and status.get("errors"):
                break
            if time.monotonic() > deadline:
                print("page_check: %s: not ready after %.0f s; status: %s" % (a.url, a.timeout, text),
                      file=sys.stderr)
                return 1
            time.sleep(0.1)
        # One more frame drawn after the last update, then the picture.
        browser.call("Runtime.evaluate", {"expression": "new Promise(function(r){requestAnimationFrame(function(){requestAnimationFrame(r);});})",
                                          "awaitPromise": True}, session=session)
        shot = browser.call("Page.captureScreenshot", {"format": "png"}, session=session)
        with open(a.screenshot, "wb") as f:
            f.write(base64.b64decode(shot["data"]))
        # Events that arrived while waiting for the last answer.
        browser.call("Runtime.evaluate", {"expression": "1"}, session=session)
    except Exception as e:
        print("page_check: %s: %s" % (a.url, e), file=sys.stderr)
        return 1
    finally:
        browser.close()
    print(json.dumps({"status": status, "console_errors": console_errors(browser.events),
                      "screenshot": a.screenshot}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
