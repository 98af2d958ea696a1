"""The documentation site builds with Sphinx with warnings as errors, renders the notebooks from
the copies the notebook tests executed (``nb_execution_mode = "off"``: nothing runs twice), and
its search page, opened in headless Chromium, finds ``flexdyn.Assembly``.

The sources in ``docs/`` are copied to a temporary folder first: the build writes its generated
API pages and notebook copies next to ``conf.py``, never into the repository.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

from helpers import REPO
from notebook_runs import NOTEBOOKS, executed_copy

# after tests/test_notebooks.py, in the same worker: its executed notebooks are reused here
pytestmark = pytest.mark.xdist_group("docs")

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                  "--window-size=1024,768"]
# virtual-time budgets [ms] tried in turn until the search results are in the DOM
BUDGETS_MS = (5000, 15000, 45000)
BUILD_TIMEOUT_S = 900  # a hang guard only; the build takes about a minute


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The built html site (its folder)."""
    base = tmp_path_factory.getbasetemp()
    executed = [executed_copy(p, base / "executed-notebooks") for p in NOTEBOOKS]
    root = tmp_path_factory.mktemp("site")
    src, html = root / "src", root / "html"
    shutil.copytree(REPO / "docs", src,
                    ignore=shutil.ignore_patterns("_build", "api", "notebooks", ".gitignore"))
    env = {**os.environ, "FLEXDYN_DOCS_NOTEBOOKS": str(executed[0].parent)}
    # -P and a cwd outside the checkout: conf.py imports the installed flexdyn, never the
    # source tree (whose flexdyn/ has no control/ subpackage: it installs from control/)
    proc = subprocess.run([sys.executable, "-P", "-m", "sphinx", "-b", "html", "-W",
                           "--keep-going", "-q", "-d", str(root / "doctrees"), str(src),
                           str(html)], cwd=root, capture_output=True, text=True, env=env,
                          timeout=BUILD_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-6000:]
    return html


def test_build_has_every_page(site):
    """Guide pages, every notebook (with its outputs) and the API reference are in the site."""
    for page in ("index", "architecture", "howto", "scenario_and_python", "references", "api/index",
                 "api/flexdyn"):
        assert (site / f"{page}.html").is_file(), page
    for nb in NOTEBOOKS:
        page = site / "notebooks" / f"{nb.stem}.html"
        assert page.is_file(), nb.name
        assert "cell_output" in page.read_text(), f"{nb.name}: rendered without outputs"
    side = (site / "scenario_and_python.html").read_text()
    assert "s0_passive_in_python" in side and "_s0-system" in side  # both forms shown
    api = (site / "api" / "flexdyn.html").read_text()
    assert 'id="flexdyn.Assembly"' in api and 'id="flexdyn.load_scenario"' in api


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed (the README's test command installs it)")
        pytest.skip("chromium not installed (outside CI)")
    return exe


@pytest.fixture
def served(site):
    """URL of the site served on 127.0.0.1 (a free port) for the test's duration."""
    handler = functools.partial(QuietHandler, directory=str(site))
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


class QuietHandler(SimpleHTTPRequestHandler):
    """Static files, no request log on stderr."""

    def log_message(self, format, *args):  # noqa: A002 - the base class's signature
        pass


def search_result_names(dom: str) -> list[str]:
    """Link texts of the search results (``<ul class="search">``) in a dumped DOM."""
    match = re.search(r'<ul[^>]*\bclass="search"[^>]*>(.*?)</ul>', dom, re.S)
    if match is None:
        return []
    return [re.sub(r"<[^>]+>", "", a) for a in re.findall(r"<a [^>]*>(.*?)</a>", match[1],
                                                         re.S)]


def test_search_finds_assembly(served):
    """The search page (JavaScript, its index loaded by the browser) lists flexdyn.Assembly."""
    exe = chromium()
    names: list[str] = []
    for budget in BUDGETS_MS:
        with tempfile.TemporaryDirectory() as profile:
            proc = subprocess.run([exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                                   f"--virtual-time-budget={budget}", "--dump-dom",
                                   f"{served}/search.html?q=Assembly"],
                                  capture_output=True, text=True, timeout=180)
        assert proc.returncode == 0, proc.stderr[-2000:]
        names = search_result_names(proc.stdout)
        if names:
            break
    assert "flexdyn.Assembly" in names, names
