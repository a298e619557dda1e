"""Every internal link and reference of the built book resolves.

Each built page (every ``.html`` outside ``_static``, whose two ``.html`` files are the themes'
Jinja macros, not pages) is parsed; every ``href``, ``src``, ``srcset``, ``action``, ``data``
and ``poster`` that is not a URL of another site must name a file of the build, and a
``#fragment`` of an HTML file must be the ``id`` (or ``<a name>``) of an element in it. The HTML
inside an ``<iframe srcdoc>`` (chapter 5's 3-D view) is checked as part of its page. External
links (``http``/``https``/``//host``) are never fetched: they are listed, with the pages that use
them, in ``<build>/external_links.txt``. Sphinx's own ``-W`` check runs in the build itself.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

#: The attributes that reference another resource, by tag (None: any tag).
URL_ATTRS = {
    "href": None,
    "src": None,
    "action": ("form",),
    "data": ("object",),
    "poster": ("video",),
    "srcset": ("img", "source"),
}
#: Schemes that name nothing in the build and nothing to fetch.
IGNORED_SCHEMES = ("data", "mailto", "javascript", "tel", "about", "blob")


class _Refs(HTMLParser):
    """The ids of one HTML document and every (tag, attribute, value) that references something."""

    def __init__(self):
        super().__init__()
        self.ids: set[str] = set()
        self.refs: list[tuple[str, str, str]] = []

    def handle_starttag(self, tag, attrs):
        for name, value in attrs:
            if value is None:
                continue
            if name == "id" or (tag == "a" and name == "name"):
                self.ids.add(value)
            if name in URL_ATTRS and (URL_ATTRS[name] is None or tag in URL_ATTRS[name]):
                if name == "srcset":  # "a.png 1x, b.png 2x"
                    self.refs += [(tag, name, c.split()[0]) for c in value.split(",") if c.strip()]
                else:
                    self.refs.append((tag, name, value.strip()))
            if tag == "iframe" and name == "srcdoc":
                inner = _Refs()  # resolved against the page's own URL (about:srcdoc inherits it)
                inner.feed(value)
                self.refs += [(f"iframe srcdoc {t}", n, v) for t, n, v in inner.refs]

    handle_startendtag = handle_starttag


@dataclass
class LinkReport:
    pages: list[str] = field(default_factory=list)
    broken: list[str] = field(default_factory=list)
    internal: int = 0  # references checked
    fragments: int = 0  # of which with a #fragment checked against the target's ids
    external: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))


def built_pages(html_dir: Path) -> list[Path]:
    """Every HTML page of the build (not the theme's macro files under ``_static``)."""
    return sorted(p for p in html_dir.rglob("*.html") if "_static" not in p.relative_to(html_dir).parts)


def check_links(html_dir: Path) -> LinkReport:
    """Follow every internal reference of every built page; collect the external ones."""
    html_dir = html_dir.resolve()
    report = LinkReport()
    parsed: dict[Path, _Refs] = {}

    def parse(path: Path) -> _Refs:
        if path not in parsed:
            parsed[path] = _Refs()
            parsed[path].feed(path.read_text(encoding="utf-8"))
        return parsed[path]

    for page in built_pages(html_dir):
        rel = page.relative_to(html_dir).as_posix()
        report.pages.append(rel)
        for tag, attr, value in parse(page).refs:
            where = f"{rel}: <{tag} {attr}={value!r}>"
            parts = urlsplit(value)
            scheme = parts.scheme.lower()
            if scheme in ("http", "https") or (not scheme and parts.netloc):
                report.external[value].add(rel)
                continue
            if scheme in IGNORED_SCHEMES:
                continue
            if scheme:
                report.broken.append(f"{where}: unexpected scheme {scheme!r}")
                continue
            report.internal += 1
            target = (page.parent / unquote(parts.path)).resolve() if parts.path else page
            if not target.is_relative_to(html_dir):
                report.broken.append(f"{where}: points outside the build ({target})")
                continue
            if target.is_dir():
                target = target / "index.html"
            if not target.is_file():
                report.broken.append(f"{where}: no file {target.relative_to(html_dir)}")
                continue
            fragment = unquote(parts.fragment)
            if fragment and fragment != "top" and target.suffix == ".html":
                report.fragments += 1
                if fragment not in parse(target).ids:
                    report.broken.append(
                        f"{where}: no element id={fragment!r} in {target.relative_to(html_dir)}"
                    )
    return report


def write_external(report: LinkReport, path: Path) -> Path:
    """One external URL per line, followed by the pages that link it."""
    lines = [f"{url}\t{' '.join(sorted(pages))}" for url, pages in sorted(report.external.items())]
    path.write_text("".join(line + "\n" for line in lines), encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- the book


@pytest.mark.slow
def test_every_internal_link_and_reference_resolves(built_book):
    html, _, _ = built_book
    report = check_links(html)
    listing = write_external(report, html.parent / "external_links.txt")
    print(
        f"\nlinks: {len(report.pages)} pages, {report.internal} internal references "
        f"({report.fragments} with a fragment), {len(report.external)} external URLs -> {listing}"
    )
    assert report.broken == [], "\n".join(report.broken)
    # every toc page and Sphinx's own pages were parsed, and they do link each other
    assert {"intro.html", "chapters/01_data.html", "genindex.html", "search.html"} <= set(report.pages)
    assert report.internal > 500 and report.fragments > 50


# ----------------------------------------------------------------------------- the checker


def _site(tmp_path: Path, pages: dict[str, str]) -> Path:
    root = tmp_path / "html"
    for name, body in pages.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(f"<!DOCTYPE html><html><body>{body}</body></html>", encoding="utf-8")
    return root


def test_the_checker_accepts_a_consistent_site(tmp_path):
    import html as html_mod

    frame = html_mod.escape('<img src="fig.png"><a href="https://example.org/x">x</a>')
    root = _site(
        tmp_path,
        {
            "index.html": '<a href="sub/b.html#sec-2">b</a><a href="#top">t</a><a href="#">t</a>'
            '<img src="fig.png" srcset="fig.png 1x, fig.png 2x"><link href="s.css?v=1" rel="x">'
            '<a href="mailto:a@b.c">m</a><img src="data:image/png;base64,AA==">'
            f'<iframe srcdoc="{frame}"></iframe><a href="//cdn.example.org/y.js">y</a>',
            "sub/b.html": '<h2 id="sec-2">B</h2><a name="old"></a><a href="../index.html">up</a>'
            '<a href="b.html#old">self</a><a href="../">dir</a>',
            "fig.png": "",
            "s.css": "",
        },
    )
    report = check_links(root)
    assert report.broken == []
    assert report.pages == ["index.html", "sub/b.html"]
    assert set(report.external) == {"https://example.org/x", "//cdn.example.org/y.js"}
    assert report.fragments == 2  # sec-2, old ("#top" and "#" need no element)
    listing = write_external(report, tmp_path / "ext.txt").read_text(encoding="utf-8")
    assert listing == "//cdn.example.org/y.js\tindex.html\nhttps://example.org/x\tindex.html\n"


def test_the_checker_reports_each_kind_of_broken_reference(tmp_path):
    root = _site(
        tmp_path,
        {
            "index.html": '<a href="missing.html">a</a><a href="b.html#nowhere">b</a>'
            '<img src="../outside.png"><a href="#gone">c</a><script src="ftp://x/y.js"></script>'
            '<iframe srcdoc="&lt;img src=&quot;lost.png&quot;&gt;"></iframe>',
            "b.html": '<p id="here">b</p>',
        },
    )
    (tmp_path / "outside.png").write_text("")
    broken = check_links(root).broken
    assert len(broken) == 6, broken
    for expected in (
        "no file missing.html",
        "no element id='nowhere' in b.html",
        "points outside the build",
        "no element id='gone' in index.html",
        "unexpected scheme 'ftp'",
        "no file lost.png",
    ):
        assert any(expected in b for b in broken), (expected, broken)
