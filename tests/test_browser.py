"""The built book works in a real browser, offline.

The module builds the book once with the notebooks' quick parameters
(``tools/build_book.py --quick --out TMP``), serves it on 127.0.0.1 and opens
every HTML page in headless Chromium (Debian's ``/usr/bin/chromium`` through
playwright's Python API; playwright's own browser download is never used).

A page fails on: an uncaught JavaScript exception, a console error, a failed
request or an HTTP status >= 400, any request to a host other than
127.0.0.1, a broken image, or a saved ipywidgets view that the embed manager
did not render (Output widgets must show their saved outputs), or a Markdown
table printed by a code cell shown as raw text. Pages with math must have been
typeset by MathJax.

Environment knobs (both optional):

* ``ROBOCAL_BOOK_HTML`` -- an already built HTML folder to check instead of
  building one (e.g. ``_build/html`` after ``python3 dev.py book``);
* ``ROBOCAL_BOOK_ROOT`` -- another book folder to build (a scratch copy with
  its own _config.yml / _toc.yml, used to check the build machinery).

Every page found by ``**/*.html`` is checked except those under ``_static``,
``_sources`` and ``_images`` (assets, not pages); search.html and
genindex.html are checked too; index.html, a meta-refresh redirect to the
first chapter, is skipped (its target is checked).
"""
from __future__ import annotations

import functools
import http.server
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from urllib.parse import urlsplit

import pytest
import yaml

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync"]
HOST = "127.0.0.1"
PAGE_TIMEOUT_MS = 60_000
#: The quick build is killed after this long (below dev.py's pytest --timeout, so the
#: build and its kernel do not outlive a hung test).
BUILD_TIMEOUT_S = 1000
#: Console errors that are not the book's fault (substring match). Empty so far:
#: add an entry only with a comment saying why it is harmless.
CONSOLE_ALLOW: tuple[str, ...] = ()
NOT_PAGES = {"_static", "_sources", "_images"}

WIDGETS_RENDERED_JS = """() => {
  const views = Array.from(document.querySelectorAll(
      'script[type="application/vnd.jupyter.widget-view+json"]'));
  return views.every(s => {
    const area = s.previousElementSibling;
    return area !== null && area.querySelector('.jupyter-widgets') !== null;
  });
}"""

WIDGET_REPORT_JS = """() => {
  const views = Array.from(document.querySelectorAll(
      'script[type="application/vnd.jupyter.widget-view+json"]'));
  const missing = views.filter(s => {
    const area = s.previousElementSibling;
    return area === null || area.querySelector('.jupyter-widgets') === null;
  }).map(s => s.textContent.trim().slice(0, 120));
  const emptyOutputs = Array.from(document.querySelectorAll('.widget-output'))
      .filter(o => o.querySelector('img, svg, pre, .jp-OutputArea-child') === null).length;
  return {views: views.length, missing: missing, emptyOutputs: emptyOutputs};
}"""

IMAGES_JS = """async () => {
  const imgs = Array.from(document.images);
  imgs.forEach(i => { i.loading = 'eager'; });
  await Promise.all(imgs.map(i => i.complete ? null :
      new Promise(r => { i.addEventListener('load', r); i.addEventListener('error', r); })));
  return imgs.filter(i => i.complete && i.naturalWidth === 0).map(i => i.currentSrc || i.src);
}"""

# A Markdown table printed by a code cell that reached the page as text: its |---| row in an
# output's rendered text (printed text in <pre> and code are not rendered Markdown)
RAW_TABLE_JS = r"""() => Array.from(document.querySelectorAll('.cell_output')).filter(o => {
  const c = o.cloneNode(true);
  c.querySelectorAll('pre, code').forEach(e => e.remove());
  return /\|\s*:?-{3,}:?\s*\|/.test(c.textContent);
}).length"""

MATH_JS = """async () => {
  const math = document.querySelectorAll('div.math, span.math').length;
  if (math === 0) return {math: 0, typeset: 0};
  if (!window.MathJax || !MathJax.startup || !MathJax.startup.promise)
    return {math: math, typeset: -1};
  await MathJax.startup.promise;
  return {math: math, typeset: document.querySelectorAll('mjx-container').length};
}"""


def _build_quick(out: Path) -> Path:
    cmd = [sys.executable, str(ROOT / "tools" / "build_book.py"), "--quick", "--out", str(out)]
    if os.environ.get("ROBOCAL_BOOK_ROOT"):
        cmd += ["--root", os.environ["ROBOCAL_BOOK_ROOT"]]
    # own process group: on a timeout the build, jupyter-book and its kernel all go
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=BUILD_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        output, _ = proc.communicate()
        pytest.fail(f"quick book build still running after {BUILD_TIMEOUT_S} s "
                    f"(a hung kernel?); last output:\n{output[-3000:]}", pytrace=False)
    if proc.returncode != 0:
        text = output
        found = [line for line in text.splitlines()
                 if ("WARNING" in line or "ERROR" in line or "Error" in line)
                 and "[IPKernelApp]" not in line]
        pytest.fail(f"quick book build failed (exit {proc.returncode}); warnings and errors:\n"
                    + "\n".join(found[:60]) + "\n--- last output ---\n" + text[-3000:],
                    pytrace=False)
    return out


@pytest.fixture(scope="module")
def book_html(tmp_path_factory) -> Path:
    given = os.environ.get("ROBOCAL_BOOK_HTML")
    html = Path(given) if given else _build_quick(tmp_path_factory.mktemp("book") / "html")
    assert (html / "index.html").is_file(), f"no index.html in {html}"
    return html


@pytest.fixture(scope="module")
def base_url(book_html):
    class Quiet(http.server.SimpleHTTPRequestHandler):
        def log_message(self, *args):  # keep pytest output clean
            pass

    handler = functools.partial(Quiet, directory=str(book_html))
    server = http.server.ThreadingHTTPServer((HOST, 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://{HOST}:{server.server_address[1]}/"
    server.shutdown()
    server.server_close()
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium; "
                    "python3 dev.py test installs it when run as root)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        chromium = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS,
                                      headless=True)
        yield chromium
        chromium.close()


def is_redirect(path: Path) -> bool:
    """jupyter-book's index.html only redirects (meta refresh) to the first page."""
    return 'http-equiv="refresh"' in path.read_text(encoding="utf-8", errors="replace").lower()


def book_pages(html: Path) -> list[str]:
    """Every HTML page of the build (relative POSIX paths), assets and redirects excluded."""
    pages = [p for p in html.rglob("*.html")
             if p.relative_to(html).parts[0] not in NOT_PAGES and not is_redirect(p)]
    return sorted(p.relative_to(html).as_posix() for p in pages)


def check_page(browser, url: str) -> dict:
    """Open ``url``; return what went wrong there plus the math/widget counts."""
    problems: list[str] = []
    context = browser.new_context()

    def route(r):
        host = urlsplit(r.request.url).hostname
        if host != HOST:
            problems.append(f"request to another host: {r.request.url}")
            r.abort()
        else:
            r.continue_()

    context.route("**/*", route)
    page = context.new_page()
    page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
            if m.type == "error" and not any(a in m.text for a in CONSOLE_ALLOW) else None)
    page.on("requestfailed", lambda r: problems.append(
        f"request failed: {r.url} ({r.failure})") if urlsplit(r.url).hostname == HOST else None)
    page.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}")
            if r.status >= 400 else None)
    math, widgets = {"math": 0, "typeset": 0}, {"views": 0}
    try:
        page.goto(url, wait_until="load", timeout=PAGE_TIMEOUT_MS)
        try:
            page.wait_for_function(WIDGETS_RENDERED_JS, timeout=PAGE_TIMEOUT_MS)
        except Exception:  # reported below with the details
            pass
        widgets = page.evaluate(WIDGET_REPORT_JS)
        for view in widgets["missing"]:
            problems.append(f"widget view not rendered: {view}")
        if widgets["emptyOutputs"]:
            problems.append(f"{widgets['emptyOutputs']} Output widget(s) rendered empty")
        math = page.evaluate(MATH_JS)
        if math["math"] and math["typeset"] <= 0:
            problems.append(f"MathJax typeset nothing ({math})")
        raw = page.evaluate(RAW_TABLE_JS)
        if raw:
            problems.append(f"{raw} Markdown table(s) in cell outputs shown as raw text")
        for src in page.evaluate(IMAGES_JS):
            problems.append(f"broken image: {src}")
        page.wait_for_load_state("networkidle", timeout=PAGE_TIMEOUT_MS)
    except Exception as exc:  # a timeout or a crash is one more problem of this page
        problems.append(f"{type(exc).__name__}: {exc}")
    finally:
        context.close()
    return {"problems": problems, "math": math, "widgets": widgets["views"]}


def test_toc_pages_exist(book_html):
    """Every file of the table of contents became a page."""
    root = Path(os.environ.get("ROBOCAL_BOOK_ROOT", ROOT))
    toc = yaml.safe_load((root / "_toc.yml").read_text())
    files = [toc["root"]] + [c["file"] for c in toc.get("chapters", [])]
    files += [c["file"] for part in toc.get("parts", []) for c in part.get("chapters", [])]
    missing = [f for f in files if not (book_html / f"{f}.html").is_file()]
    assert not missing, f"pages missing from the build: {missing}"


def test_every_page_clean_offline(book_html, base_url, browser):
    pages = book_pages(book_html)
    assert len(pages) >= 3, pages
    report, math_pages, widget_pages = {}, [], []
    for rel in pages:
        result = check_page(browser, base_url + rel)
        if result["problems"]:
            report[rel] = result["problems"]
        if result["math"]["typeset"] > 0:
            math_pages.append(rel)
        if result["widgets"]:
            widget_pages.append(rel)
    lines = [f"{rel}:\n    " + "\n    ".join(p) for rel, p in report.items()]
    assert not report, "problems in the built book:\n" + "\n".join(lines)
    assert math_pages, "no page had math typeset by MathJax"
    print(f"\nchecked {len(pages)} pages; math on {math_pages}; widgets on {widget_pages}")
