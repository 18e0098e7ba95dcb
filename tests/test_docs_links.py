"""The README and docs/ point only at files in the repository, and the README stays a short page."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
EXTERNAL = ("http://", "https://", "mailto:")


def relative_links(page: Path) -> list[str]:
    """The relative targets of the page's markdown links, fragments dropped."""
    targets = (m.group(1) for m in LINK.finditer(page.read_text(encoding="utf-8")))
    return [t.split("#", 1)[0] for t in targets if not t.startswith(EXTERNAL + ("#",))]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_relative_links_exist_inside_the_repository(page: Path) -> None:
    for target in relative_links(page):
        path = (page.parent / target).resolve()
        assert path.is_relative_to(ROOT), f"{page.name}: {target} leaves the repository"
        assert path.exists(), f"{page.name}: {target} does not exist"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_reference_outside_the_repository(page: Path) -> None:
    assert "../shared" not in page.read_text(encoding="utf-8"), page.name


def test_readme_is_a_short_page_linking_every_doc() -> None:
    readme = ROOT / "README.md"
    assert len(readme.read_text(encoding="utf-8").splitlines()) <= 200
    linked = {(ROOT / t).resolve() for t in relative_links(readme)}
    for doc in PAGES[1:]:
        assert doc.resolve() in linked, f"README.md does not link {doc.name}"
