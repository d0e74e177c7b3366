"""The built book works in a real browser, offline.

The module builds the quick book once from the test run's executed notebooks
(``tools/build_book.py --executed DIR --out TMP``, execution off: each notebook
runs once per test run, see tests/nbtools.py; the ones no notebook test has run
yet are executed here), serves it on 127.0.0.1 and opens every HTML page in
headless Chromium (Debian's ``/usr/bin/chromium`` through
playwright's Python API; playwright's own browser download is never used).

A page fails on: an uncaught JavaScript exception, a console error, a failed
request or an HTTP status >= 400, any request to a host other than
127.0.0.1, a broken image, or a saved ipywidgets view that the embed manager
did not render (Output widgets must show their saved outputs), or a Markdown
table printed by a code cell shown as raw text. Pages with math must have been
typeset by MathJax.

Readability (checked at a 1280 x 900 viewport, a common laptop window): every
picture's (the theme's icons under _static aside) smallest text, as displayed, is at least ``MIN_TEXT_PX`` pixels
(each PNG records its smallest font size and dpi, see book/_support/widgets.py; the
displayed size is pt x dpi / 72 x rendered width / PNG width; a picture without
that record fails); no display equation is cut off (it fits, or it scrolls);
no code cell's source needs sideways scrolling.

Figure widgets (_support.widgets.figure_widget) must switch pictures without a kernel:
on every page that has them, each control of each widget is moved from the
saved state (a slider one step by keyboard, a dropdown to its next option) and
the picture shown must change; the control is then moved back.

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
import zipfile
from pathlib import Path
from urllib.parse import urlsplit

import nbtools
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
#: The build (from executed notebooks) is killed after this long (so that a hung
#: build does not outlive dev.py's pytest --timeout).
BUILD_TIMEOUT_S = 2000
#: Console errors that are not the book's fault (substring match). Empty so far:
#: add an entry only with a comment saying why it is harmless.
CONSOLE_ALLOW: tuple[str, ...] = ()
NOT_PAGES = {"_static", "_sources", "_images"}
VIEWPORT = {"width": 1280, "height": 900}
#: Smallest text, in CSS pixels as displayed, allowed in a picture (issue 13 item 6).
MIN_TEXT_PX = 9.0
FIGURE_WIDGET_CLASS = "robocal-figure-widget"
#: Largest page file (bytes): a figure widget's pictures are embedded in its page.
MAX_PAGE_BYTES = 3_000_000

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


# For every picture shown: its PNG text chunks (robocal's font record), natural and
# displayed width. Pictures with display: none (e.g. hidden stack pages) are not shown.
PICTURES_JS = r"""async () => {
  function chunks(buf) {
    const b = new Uint8Array(buf), out = {};
    if (b.length < 8 || b[0] !== 0x89 || b[1] !== 0x50) return null;
    let pos = 8;
    while (pos + 8 <= b.length) {
      const len = ((b[pos] << 24) >>> 0) + (b[pos + 1] << 16) + (b[pos + 2] << 8) + b[pos + 3];
      const kind = String.fromCharCode(b[pos + 4], b[pos + 5], b[pos + 6], b[pos + 7]);
      if (kind === 'tEXt') {
        const data = b.subarray(pos + 8, pos + 8 + len), zero = data.indexOf(0);
        if (zero > 0) out[String.fromCharCode(...data.subarray(0, zero))] =
            String.fromCharCode(...data.subarray(zero + 1));
      }
      if (kind === 'IEND') break;
      pos += 12 + len;
    }
    return out;
  }
  // the theme's own icons (under _static/) are not figures
  const shown = Array.from(document.images).filter(
      i => i.complete && i.naturalWidth > 0 && i.getBoundingClientRect().width > 0 &&
           !new URL(i.currentSrc || i.src, document.baseURI).pathname.includes('/_static/'));
  return Promise.all(shown.map(async i => {
    let text = null;
    try { text = chunks(await (await fetch(i.currentSrc || i.src)).arrayBuffer()); }
    catch (e) { text = null; }
    return {src: (i.currentSrc || i.src).slice(0, 100), natural: i.naturalWidth,
            shown: i.getBoundingClientRect().width, text: text};
  }));
}"""

# Display equations wider than their box that cannot be scrolled (cut off), and code
# cell sources that need sideways scrolling.
LAYOUT_JS = r"""() => {
  const scrolls = e => {
    for (let a = e; a && a !== document.body; a = a.parentElement) {
      const o = getComputedStyle(a).overflowX;
      if ((o === 'auto' || o === 'scroll') && a.scrollWidth > a.clientWidth) return true;
    }
    return false;
  };
  const cut = Array.from(document.querySelectorAll('mjx-container[display="true"]')).filter(m => {
    const box = m.getBoundingClientRect(), inner = m.firstElementChild;
    if (!inner) return false;
    const r = inner.getBoundingClientRect();
    return (r.width > box.width + 1 || r.right > box.right + 1) && !scrolls(inner);
  }).map(m => (m.closest('div.math') || m).id || m.textContent.slice(0, 60));
  const scrolled = Array.from(document.querySelectorAll('mjx-container[display="true"]')).filter(
      m => m.scrollWidth > m.clientWidth + 1).length;
  const wide = Array.from(document.querySelectorAll('.cell_input pre')).filter(
      p => p.scrollWidth > p.clientWidth + 1).map(p => p.textContent.split('\n')
      .reduce((a, b) => (b.length > a.length ? b : a), '').slice(0, 80));
  return {cut: cut, wide: wide, scrolled: scrolled};
}"""

# A fingerprint of the picture a figure widget shows now (its bytes, not its blob URL).
SHOWN_PICTURE_JS = r"""async (k) => {
  const box = document.querySelectorAll('.%s')[k];
  const img = Array.from(box.querySelectorAll('img')).find(i => i.getBoundingClientRect().width > 0);
  if (!img) return null;
  const b = new Uint8Array(await (await fetch(img.src)).arrayBuffer());
  let h = 2166136261;
  for (let j = 0; j < b.length; j++) { h = Math.imul(h ^ b[j], 16777619) >>> 0; }
  return h + ':' + b.length;
}""" % FIGURE_WIDGET_CLASS


def picture_problems(pictures: list[dict]) -> list[str]:
    """Pictures whose smallest text is displayed below MIN_TEXT_PX (or unrecorded)."""
    problems = []
    for p in pictures:
        text = p["text"] or {}
        try:
            pt, dpi = float(text["robocal:min-font-pt"]), float(text["robocal:dpi"])
        except (KeyError, ValueError):
            problems.append(f"picture without robocal's font record: {p['src']}")
            continue
        if pt != pt:  # nan: a picture without text
            continue
        px = pt * dpi / 72 * p["shown"] / p["natural"]
        if px < MIN_TEXT_PX:
            problems.append(f"text {px:.1f} px < {MIN_TEXT_PX:g} px ({pt:g} pt at {dpi:g} dpi, "
                            f"{p['natural']} px shown {p['shown']:.0f} px wide): {p['src']}")
    return problems


def figure_widget_problems(page) -> tuple[int, list[str]]:
    """Move every control of every figure widget; the shown picture must change."""
    problems, boxes = [], page.locator(f".{FIGURE_WIDGET_CLASS}")
    for k in range(boxes.count()):
        box = boxes.nth(k)
        controls = box.locator(":scope > .widget-slider, :scope > .widget-dropdown, "
                               ":scope > .widget-toggle-buttons")
        for c in range(controls.count()):
            control = controls.nth(c)
            label = control.locator("label").first.text_content() or f"control {c}"
            before = page.evaluate(SHOWN_PICTURE_JS, k)
            classes = control.get_attribute("class") or ""
            if "widget-dropdown" in classes:
                select = control.locator("select")
                options = select.locator("option")
                current = select.evaluate("s => s.selectedIndex")
                select.select_option(index=(current + 1) % options.count())
                undo = functools.partial(select.select_option, index=current)
            elif "widget-slider" in classes:
                handle = control.locator(".noUi-handle").first
                handle.focus()
                at_end = handle.get_attribute("aria-valuenow") == handle.get_attribute(
                    "aria-valuemax")
                key, back = ("ArrowLeft", "ArrowRight") if at_end else ("ArrowRight", "ArrowLeft")
                handle.press(key)
                undo = functools.partial(handle.press, back)
            else:
                buttons = control.locator("button")
                pressed = buttons.evaluate_all(
                    "bs => bs.findIndex(b => b.classList.contains('mod-active'))")
                buttons.nth(1 if pressed == 0 else 0).click()
                undo = functools.partial(buttons.nth(max(pressed, 0)).click)
            for _ in range(50):  # up to 5 s
                page.wait_for_timeout(100)
                after = page.evaluate(SHOWN_PICTURE_JS, k)
                if after is not None and after != before:
                    break
            else:
                problems.append(f"figure widget {k}: moving {label!r} did not change the "
                                f"picture ({before} -> {after})")
            undo()  # back to the saved state: each control is moved from the defaults
            page.wait_for_timeout(200)
    return boxes.count(), problems


def _build_quick(out: Path) -> Path:
    cmd = [sys.executable, str(ROOT / "tools" / "build_book.py"), "--quick", "--out", str(out)]
    if os.environ.get("ROBOCAL_BOOK_ROOT"):
        cmd += ["--root", os.environ["ROBOCAL_BOOK_ROOT"]]
    else:   # the notebooks as the notebook tests ran them (or run now, once)
        names = sorted(p.stem for p in nbtools.BOOK.glob("*.ipynb"))
        cmd += ["--executed", str(nbtools.executed_notebooks(names))]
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
    page.set_viewport_size(VIEWPORT)
    page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}")
            if m.type == "error" and not any(a in m.text for a in CONSOLE_ALLOW) else None)
    page.on("requestfailed", lambda r: problems.append(
        f"request failed: {r.url} ({r.failure})") if urlsplit(r.url).hostname == HOST else None)
    page.on("response", lambda r: problems.append(f"HTTP {r.status}: {r.url}")
            if r.status >= 400 else None)
    math, widgets, moved, scrolled = {"math": 0, "typeset": 0}, {"views": 0}, 0, 0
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
        problems += picture_problems(page.evaluate(PICTURES_JS))
        layout = page.evaluate(LAYOUT_JS)
        problems += [f"display equation cut off: {m}" for m in layout["cut"]]
        problems += [f"code cell wider than the page: {line}" for line in layout["wide"]]
        scrolled = layout["scrolled"]
        moved, widget_problems = figure_widget_problems(page)
        problems += widget_problems
        page.wait_for_load_state("networkidle", timeout=PAGE_TIMEOUT_MS)
    except Exception as exc:  # a timeout or a crash is one more problem of this page
        problems.append(f"{type(exc).__name__}: {exc}")
    finally:
        context.close()
    return {"problems": problems, "math": math, "widgets": widgets["views"],
            "figure_widgets": moved, "scrolled_math": scrolled}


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
    report, math_pages, widget_pages, figure_widgets = {}, [], [], 0
    for rel in pages:
        result = check_page(browser, base_url + rel)
        if result["problems"]:
            report[rel] = result["problems"]
        if result["math"]["typeset"] > 0:
            math_pages.append(rel)
        if result["widgets"]:
            widget_pages.append(rel)
        figure_widgets += result["figure_widgets"]
        if result["scrolled_math"]:
            print(f"\n{rel}: {result['scrolled_math']} display equation(s) scroll sideways")
    lines = [f"{rel}:\n    " + "\n    ".join(p) for rel, p in report.items()]
    assert not report, "problems in the built book:\n" + "\n".join(lines)
    assert math_pages, "no page had math typeset by MathJax"
    assert figure_widgets, "no figure widget (_support.widgets.figure_widget) found to move"
    print(f"\nchecked {len(pages)} pages; math on {math_pages}; widgets on {widget_pages}; "
          f"{figure_widgets} figure widgets moved")


def test_pages_stay_light(book_html):
    """No page file, with the figure widgets' pictures embedded, exceeds MAX_PAGE_BYTES."""
    sizes = {rel: (book_html / rel).stat().st_size for rel in book_pages(book_html)}
    heavy = {rel: n for rel, n in sizes.items() if n > MAX_PAGE_BYTES}
    assert not heavy, f"pages over {MAX_PAGE_BYTES} bytes: {heavy}"
    print("\nlargest pages:", sorted(sizes.items(), key=lambda kv: -kv[1])[:4])


def test_downloads(book_html):
    """The source archive is in the HTML (the intro links it), and each chapter's
    download button (``_sources/<page>.ipynb``) gives the executed notebook."""
    archive = book_html / "_static" / "robocal-source.zip"
    assert archive.is_file(), f"no source archive at {archive}"
    with zipfile.ZipFile(archive) as z:
        names = set(z.namelist())
    assert {"robocal/README.md", "robocal/robocal/__init__.py",
            "robocal/tools/build_book.py"} <= names, sorted(names)[:20]
    if not os.environ.get("ROBOCAL_BOOK_ROOT"):
        intro = (book_html / "book" / "intro.html").read_text(encoding="utf-8")
        assert 'href="../_static/robocal-source.zip"' in intro
    notebooks = sorted((book_html / "_sources").rglob("*.ipynb"))
    assert notebooks, "no notebook behind the download buttons"
    import nbformat

    unexecuted = []
    for path in notebooks:
        nb = nbformat.read(path, as_version=4)
        code = [c for c in nb.cells if c.cell_type == "code"]
        if code and not any(c.get("outputs") for c in code):
            unexecuted.append(path.relative_to(book_html).as_posix())
    assert not unexecuted, f"download buttons give notebooks without outputs: {unexecuted}"
