"""Check the project's HTML pages as people see them: in headless Chromium, at 1400 px and at 390 px.

Usage::

    .venv/bin/python tests/page_check.py [--screenshots DIR] PAGE.html ...
    .venv/bin/python tests/page_check.py --write DIR [--screenshots DIR]   # make check-pages

``--write DIR`` first writes every kind of page the project writes into DIR,
from real runs (:func:`project_pages.write_project_pages`), and checks those.

For every page, first without a browser (:func:`static_problems`): a viewport
meta tag; no table cell reading ``null`` (raw JSON); every relative link
pointing at a file that exists; nothing loaded from elsewhere. Then in
Chromium (:class:`Chromium`, driven through the DevTools protocol over a
pipe, standard library only), once as a desktop window 1400 px wide and once
as a phone 390 px wide (mobile emulation, which honours the viewport meta
tag), after the page has loaded (:data:`CHECK_SCRIPT`, :func:`layout_problems`):

* the layout viewport is as wide as the screen (a page without a working
  viewport tag is laid out 980 px wide on a phone and shown shrunk);
* the page does not scroll sideways: ``document.scrollWidth`` is the
  viewport's, and no element reaches past the right edge unless it is inside
  a box that scrolls (tables and figures scroll in their own box);
* text is readable: no text of the page smaller than :data:`MIN_TEXT_PX` and
  no text in a figure drawn smaller than :data:`MIN_FIGURE_TEXT_PX` CSS pixels.

With ``--screenshots DIR`` a full-page PNG of each page at each width is
written there, to look at. Exit status 0 when every page passes, 1 when one
does not (each problem one line), 2 when Chromium is missing.
"""

import argparse
import html
import json
import os
import re
import select
import shutil
import subprocess
import sys
import tempfile
import time
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

#: ``(name, width, height, mobile)`` of the screens pages are checked on [CSS px].
SCREENS = (("desktop", 1400, 900, False), ("phone", 390, 844, True))
MIN_TEXT_PX = 10.0
MIN_FIGURE_TEXT_PX = 9.0
#: Longest a page may take to load [s].
LOAD_TIMEOUT = 60.0
#: Screenshots are cut at this height [CSS px] (the paper's page is very long).
MAX_SCREENSHOT_HEIGHT = 20000

#: Run in the loaded page; returns what :func:`layout_problems` judges, as JSON.
CHECK_SCRIPT = r"""
(() => {
  const root = document.documentElement;
  const scrolls = el => {
    for (let p = el.parentElement; p && p !== document.body; p = p.parentElement) {
      const o = getComputedStyle(p).overflowX;
      if (o === 'auto' || o === 'scroll' || o === 'hidden') return true;
    }
    return false;
  };
  const describe = el => {
    const id = el.id ? '#' + el.id : '';
    const cls = typeof el.className === 'string' && el.className ? '.' + el.className.split(' ').join('.') : '';
    const text = (el.textContent || '').trim().slice(0, 40);
    return el.tagName.toLowerCase() + id + cls + (text ? ' "' + text + '"' : '');
  };
  const out = {innerWidth: innerWidth, clientWidth: root.clientWidth, scrollWidth: root.scrollWidth,
               overflowing: [], smallestText: null, smallestFigureText: null, figures: 0};
  for (const el of document.body.querySelectorAll('*')) {
    if (el.closest('svg')) continue;
    const r = el.getBoundingClientRect();
    if (r.width > 0 && r.right > root.clientWidth + 0.5 && !scrolls(el)) {
      out.overflowing.push(describe(el) + ' reaches x = ' + Math.round(r.right));
      if (out.overflowing.length >= 10) break;
    }
  }
  const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (let node = walker.nextNode(); node; node = walker.nextNode()) {
    const el = node.parentElement;
    if (!el || el.closest('svg') || !node.textContent.trim()) continue;
    const r = el.getBoundingClientRect();
    if (r.width === 0 || r.height === 0) continue;
    const size = parseFloat(getComputedStyle(el).fontSize);
    if (out.smallestText === null || size < out.smallestText[0]) out.smallestText = [size, describe(el)];
  }
  for (const svg of document.querySelectorAll('svg')) {
    const ctm = svg.getScreenCTM();
    const box = svg.getBoundingClientRect();
    if (!ctm || box.width === 0) continue;
    out.figures += 1;
    const scale = Math.hypot(ctm.a, ctm.b);
    for (const t of svg.querySelectorAll('text')) {
      if (!t.textContent.trim()) continue;
      const m = t.getScreenCTM();
      const size = parseFloat(getComputedStyle(t).fontSize) * (m ? Math.hypot(m.a, m.b) : scale);
      if (out.smallestFigureText === null || size < out.smallestFigureText[0])
        out.smallestFigureText = [size, t.textContent.trim().slice(0, 30)];
    }
  }
  return JSON.stringify(out);
})()
"""


# -- without a browser -------------------------------------------------------------------------------------------
class _PageParser(HTMLParser):
    """Collects the viewport meta tag, the text of every table cell, links and external loads."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.viewport = None
        self.cells, self._cell = [], None
        self.links, self.external = [], []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "meta" and attrs.get("name") == "viewport":
            self.viewport = attrs.get("content", "")
        if tag in ("td", "th"):
            self._cell = []
        if tag == "a" and attrs.get("href"):
            self.links.append(attrs["href"])
        for name in ("src", "href"):
            value = attrs.get(name) or ""
            if tag != "a" and urlparse(value).scheme in ("http", "https"):
                self.external.append(f"<{tag} {name}={value}>")
        if tag in ("script", "link", "iframe", "img") and (attrs.get("src") or attrs.get("href")):
            self.external.append(f"<{tag}> loads {attrs.get('src') or attrs.get('href')}")

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.cells.append("".join(self._cell).strip())
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def static_problems(page):
    """Problems of one page found in its HTML: viewport tag, ``null`` cells, broken links, external loads."""
    parser = _PageParser()
    parser.feed(Path(page).read_text(encoding="utf-8"))
    problems = []
    if not parser.viewport or "width=device-width" not in parser.viewport:
        problems.append("no <meta name=\"viewport\" content=\"width=device-width, …\">")
    nulls = [c for c in parser.cells if re.search(r"\bnull\b", c)]
    if nulls:
        problems.append(f"{len(nulls)} table cell(s) show raw JSON null, e.g. {nulls[0][:80]!r}")
    for href in parser.links:
        parsed = urlparse(href)
        if parsed.scheme or href.startswith("#") or not parsed.path:
            continue
        target = (Path(page).parent / unquote(parsed.path)).resolve()
        if not target.exists():
            problems.append(f"link {href!r} points at {target}, which does not exist")
    problems += [f"loads from elsewhere: {e}" for e in parser.external]
    return problems


# -- in Chromium --------------------------------------------------------------------------------------------------
def chromium_binary():
    """The Chromium to use: ``$CHROMIUM``, else ``chromium`` or ``chromium-browser`` on PATH, else None."""
    for name in (os.environ.get("CHROMIUM"), "chromium", "chromium-browser"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


class Chromium:
    """A headless Chromium driven through the DevTools protocol over a pipe (``--remote-debugging-pipe``)."""

    def __init__(self, binary):
        self.profile = tempfile.mkdtemp(prefix="page_check_profile_")
        to_browser_read, self._write = os.pipe()
        self._read, from_browser_write = os.pipe()

        # Both ends handed over are first moved above 4, so that the dup2s in the child cannot clobber them.
        moved = [fcntl_dup_high(to_browser_read), fcntl_dup_high(from_browser_write)]
        os.close(to_browser_read)
        os.close(from_browser_write)

        def as_fds_3_and_4():  # the protocol pipe is fd 3 (commands in) and fd 4 (answers out) of the browser
            os.dup2(moved[0], 3)
            os.dup2(moved[1], 4)

        # close_fds=False: subprocess would close fds 3 and 4 after preexec_fn; every other descriptor of this
        # process is non-inheritable (PEP 446) and closes at exec anyway.
        self.process = subprocess.Popen(
            [binary, "--headless", "--remote-debugging-pipe", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
             "--no-first-run", "--no-default-browser-check", "--mute-audio", f"--user-data-dir={self.profile}",
             "about:blank"],
            close_fds=False, preexec_fn=as_fds_3_and_4, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for fd in moved:
            os.close(fd)
        self._buffer, self._events, self._next = b"", [], 0

    def close(self):
        """End the browser (the one this object started) and remove its profile."""
        try:
            self.call("Browser.close", timeout=5)
        except (OSError, RuntimeError, TimeoutError):
            pass
        try:
            self.process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()
        for fd in (self._read, self._write):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _message(self, timeout):
        deadline = time.monotonic() + timeout
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._read], [], [], left)[0]:
                raise TimeoutError("Chromium did not answer in time")
            chunk = os.read(self._read, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed the protocol pipe (did it start?)")
            self._buffer += chunk
        text, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(text)

    def call(self, method, params=None, session=None, timeout=LOAD_TIMEOUT):
        """Send one command; return its result (events arriving meanwhile are kept for :meth:`wait_for`)."""
        self._next += 1
        message = {"id": self._next, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        os.write(self._write, json.dumps(message).encode() + b"\0")
        while True:
            answer = self._message(timeout)
            if answer.get("id") == self._next:
                if "error" in answer:
                    raise RuntimeError(f"{method}: {answer['error'].get('message')}")
                return answer.get("result", {})
            self._events.append(answer)

    def wait_for(self, event, session, timeout=LOAD_TIMEOUT):
        """Wait for the protocol event ``event`` of ``session``."""
        deadline = time.monotonic() + timeout
        while True:
            for i, message in enumerate(self._events):
                if message.get("method") == event and message.get("sessionId") == session:
                    return self._events.pop(i)
            self._events.append(self._message(max(0.0, deadline - time.monotonic())))

    def inspect(self, page, width, height, mobile, screenshot=None):
        """Load ``page`` on a screen ``width`` × ``height`` CSS px; the :data:`CHECK_SCRIPT` result (a dict)."""
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        try:
            self.call("Page.enable", session=session)
            self.call("Emulation.setDeviceMetricsOverride", {"width": width, "height": height, "deviceScaleFactor": 1,
                                                             "mobile": mobile}, session=session)
            self.call("Page.navigate", {"url": Path(page).resolve().as_uri()}, session=session)
            self.wait_for("Page.loadEventFired", session)
            found = self.call("Runtime.evaluate", {"expression": CHECK_SCRIPT, "returnByValue": True},
                              session=session)
            result = json.loads(found["result"]["value"])
            if screenshot is not None:
                size = self.call("Page.getLayoutMetrics", session=session)["cssContentSize"]
                clip = {"x": 0, "y": 0, "width": max(width, size["width"]),
                        "height": min(size["height"], MAX_SCREENSHOT_HEIGHT), "scale": 1}
                shot = self.call("Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True,
                                                            "clip": clip}, session=session)
                import base64

                Path(screenshot).write_bytes(base64.b64decode(shot["data"]))
            return result
        finally:
            self.call("Target.closeTarget", {"targetId": target})


def fcntl_dup_high(fd):
    """A duplicate of ``fd`` numbered 10 or above (the caller closes it)."""
    import fcntl

    return fcntl.fcntl(fd, fcntl.F_DUPFD, 10)


def layout_problems(result, width):
    """Problems of a page laid out on a screen ``width`` CSS px wide, from the :data:`CHECK_SCRIPT` result."""
    problems = []
    if result["innerWidth"] != width:
        problems.append(f"laid out {result['innerWidth']} px wide on a {width} px screen (viewport meta tag?)")
    if result["scrollWidth"] > result["clientWidth"]:
        problems.append(f"the page scrolls sideways: {result['scrollWidth']} px of content in "
                        f"{result['clientWidth']} px")
    problems += [f"past the right edge: {e}" for e in result["overflowing"]]
    if result["smallestText"] and result["smallestText"][0] < MIN_TEXT_PX:
        problems.append(f"text {result['smallestText'][0]:.1f} px high (under {MIN_TEXT_PX:g}): "
                        f"{result['smallestText'][1]}")
    if result["smallestFigureText"] and result["smallestFigureText"][0] < MIN_FIGURE_TEXT_PX:
        problems.append(f"figure text drawn {result['smallestFigureText'][0]:.1f} px high (under "
                        f"{MIN_FIGURE_TEXT_PX:g}): {result['smallestFigureText'][1]!r}")
    return problems


def check_pages(pages, chromium, screenshots=None):
    """``{page: [problem, ...]}`` of every page on every screen of :data:`SCREENS` (and without a browser)."""
    found = {}
    if screenshots is not None:
        Path(screenshots).mkdir(parents=True, exist_ok=True)
    with Chromium(chromium) as browser:
        for index, page in enumerate(pages):
            problems = static_problems(page)
            for name, width, height, mobile in SCREENS:
                shot = None
                if screenshots is not None:
                    stem = f"{index:02d}_{Path(page).parent.name}_{Path(page).stem}_{width}"
                    shot = Path(screenshots) / f"{stem}.png"
                result = browser.inspect(page, width, height, mobile, shot)
                problems += [f"{width} px ({name}): {p}" for p in layout_problems(result, width)]
            found[str(page)] = problems
    return found


def main(argv=None):
    parser = argparse.ArgumentParser(description="Check HTML pages in headless Chromium at 1400 px and 390 px.")
    parser.add_argument("pages", nargs="*", help="the HTML files")
    parser.add_argument("--write", metavar="DIR", help="first write every kind of page the project writes into DIR "
                                                       "(real runs, about two minutes) and check those too")
    parser.add_argument("--screenshots", metavar="DIR", help="also write a full-page PNG of each page per width")
    args = parser.parse_args(argv)
    chromium = chromium_binary()
    if chromium is None:
        print("page_check: no chromium on PATH (Debian: apt-get install chromium; or set CHROMIUM)", file=sys.stderr)
        return 2
    if args.write:
        from project_pages import write_project_pages

        args.pages += [str(p) for p in write_project_pages(args.write)]
    if not args.pages:
        parser.error("give pages, or --write DIR")
    missing = [p for p in args.pages if not Path(p).is_file()]
    if missing:
        print(f"page_check: {missing[0]}: no such page; write it first", file=sys.stderr)
        return 2
    found = check_pages(args.pages, chromium, args.screenshots)
    for page, problems in found.items():
        print(f"{page}: " + ("ok at " + " and ".join(f"{w} px" for _, w, _, _ in SCREENS) if not problems else
                             f"{len(problems)} problem(s)"))
        for problem in problems:
            print(f"  {html.unescape(problem)}")
    if args.screenshots:
        print(f"screenshots in {args.screenshots}/")
    return 1 if any(found.values()) else 0


if __name__ == "__main__":
    sys.exit(main())
