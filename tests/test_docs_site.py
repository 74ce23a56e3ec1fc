"""The built documentation site: every module has its page, and it renders offline.

The site is what ``make docs`` builds into ``docs/_build/html`` (``make test`` builds it before
pytest); ``$RLED_DOCS_SITE`` points at another build. Without a built site these tests skip
with the reason, except under CI, where that is a failure. The browser tests open the pages
from ``file://`` in headless Chromium with every request outside the site aborted, so an
equation renders only if MathJax came with the site (no CDN).
"""

from __future__ import annotations

import inspect
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.browser import browser, in_ci  # noqa: F401  (browser: a fixture)

REPO = Path(__file__).resolve().parent.parent
SPID_PAGE = "_generated/api/rled_control.controllers.spid.law.html"
SPID_ID = "rled_control.controllers.spid.law.SPIDController"


@pytest.fixture(scope="module")
def site() -> Path:
    """The built site's folder; skips (fails under CI) when it has not been built."""
    folder = Path(os.environ.get("RLED_DOCS_SITE", REPO / "docs" / "_build" / "html"))
    if not (folder / "index.html").is_file():
        reason = f"no built documentation site at {folder} (build it with `make docs`)"
        if in_ci():
            pytest.fail(reason)
        pytest.skip(reason)
    return folder


def _extension() -> Any:
    sys.path.insert(0, str(REPO / "docs" / "_ext"))
    try:
        import rled_docs
    finally:
        sys.path.pop(0)
    return rled_docs


def test_every_public_module_has_an_api_page(site: Path) -> None:
    """Each module found by walking the package (none private) has its page in the site."""
    modules = _extension().public_modules()
    assert "rled_control.controllers.spid.law" in modules
    assert not [name for name in modules if "._" in name]
    missing = [m for m in modules if not (site / "_generated" / "api" / f"{m}.html").is_file()]
    assert not missing, f"modules without an API page: {missing}"


class OfflinePage:
    """A page of the site opened with every request outside the site aborted."""

    def __init__(self, chromium: Any, site: Path, page: str) -> None:
        self.context = chromium.new_context()
        self.page = self.context.new_page()
        self.root = site.resolve().as_uri() + "/"
        self.aborted: list[str] = []
        self.errors: list[str] = []
        self.page.on("pageerror", lambda error: self.errors.append(str(error)))
        self.page.on(
            "console",
            lambda message: self.errors.append(message.text) if message.type == "error" else None,
        )
        self.context.route("**/*", self._route)
        self.page.goto(self.root + page)

    def _route(self, route: Any) -> None:
        if route.request.url.startswith(self.root):
            route.continue_()
        else:
            self.aborted.append(route.request.url)
            route.abort()

    def typeset(self) -> None:
        """Wait until MathJax has typeset the page."""
        self.page.wait_for_function(
            "() => window.MathJax && MathJax.startup && MathJax.startup.promise", timeout=30_000
        )
        self.page.evaluate("() => MathJax.startup.promise")


@pytest.fixture
def spid_page(browser: Any, site: Path) -> Iterator[OfflinePage]:  # noqa: F811
    """The API page of the SP-ID law, opened offline."""
    opened = OfflinePage(browser, site, SPID_PAGE)
    yield opened
    opened.context.close()


@pytest.mark.browser
def test_spid_controller_page_shows_its_docstring(spid_page: OfflinePage) -> None:
    """The page describes SPIDController with the first sentence of its own docstring."""
    from rled_control.controllers.spid.law import SPIDController

    summary = (inspect.getdoc(SPIDController) or "").split("\n\n")[0].replace("\n", " ")
    assert summary, "SPIDController has a docstring"
    description = spid_page.page.locator(f"dt[id='{SPID_ID}'] + dd")
    assert description.count() == 1, "SPIDController is described once, at its home"
    shown = " ".join(description.inner_text().split())
    assert " ".join(summary.split())[:60] in shown


@pytest.mark.browser
def test_equations_render_offline(spid_page: OfflinePage) -> None:
    """MathJax, from the site itself, turns the law's display equations into SVG."""
    spid_page.typeset()
    displays = spid_page.page.locator("div.math")
    assert displays.count() > 0, "the SP-ID page has display equations (.. math::)"
    rendered = spid_page.page.locator("div.math mjx-container svg")
    assert rendered.count() == displays.count(), "every display equation rendered as SVG"
    assert spid_page.page.locator("div.math mjx-container svg").first.bounding_box()["width"] > 20
    assert not spid_page.page.locator("mjx-merror").count(), "no TeX error in any equation"
    assert not spid_page.aborted, f"requests outside the site: {spid_page.aborted}"
    assert not spid_page.errors, spid_page.errors


@pytest.mark.browser
def test_home_page_equation_and_navigation(browser: Any, site: Path) -> None:  # noqa: F811
    """The home page's equation (9) renders offline, and it links the guide and the API."""
    home = OfflinePage(browser, site, "index.html")
    try:
        home.typeset()
        assert home.page.locator("mjx-container svg").count() >= 1
        links = home.page.locator("a").evaluate_all("links => links.map(a => a.href)")
        for target in ("guide/quickstart.html", "_generated/api/rled_control.html"):
            assert any(link.endswith(target) for link in links), target
        assert not home.aborted, f"requests outside the site: {home.aborted}"
    finally:
        home.context.close()


def test_tutorial_page_joins_the_navigation_when_its_file_exists(tmp_path: Path) -> None:
    """``docs/your_controller.md`` is listed with the notebooks if, and only if, it exists."""
    extension = _extension()
    notebooks, srcdir = tmp_path / "notebooks", tmp_path / "docs"
    notebooks.mkdir()
    srcdir.mkdir()
    (notebooks / "05_your_controller.ipynb").write_text("{}")
    folder = srcdir / "_generated" / "notebooks"
    assert extension.copy_notebooks(notebooks, folder, srcdir) == ["05_your_controller"]
    without = (folder.parent / "tutorials.md").read_text()
    assert "notebooks/05_your_controller" in without and "/your_controller\n" not in without
    (srcdir / "your_controller.md").write_text("# Write your own controller\n")
    extension.copy_notebooks(notebooks, folder, srcdir)
    listed = (folder.parent / "tutorials.md").read_text()
    assert listed.index("/your_controller\n") < listed.index("notebooks/05_your_controller")
