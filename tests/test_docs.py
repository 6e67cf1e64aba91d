"""The README and docs/: short, self-contained, every link resolving, every table of figures generated."""
from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest
from process_support import budget_s

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted({ROOT / "README.md", ROOT / "CHANGELOG.md", *(ROOT / "docs").glob("*.md"),
                *(ROOT / "data").glob("*/README.md")})
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
GENERATED = re.compile(r"<!-- generated:([a-z0-9_]+) -->\n.*?<!-- /generated:\1 -->", re.S)
REFERENCE = "<!-- table: reference -->"


def make_docs():
    spec = importlib.util.spec_from_file_location("make_docs", ROOT / "tools" / "make_docs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"\s", "-", re.sub(r"[^\w\s-]", "", text))


def test_the_readme_is_at_most_250_lines():
    lines = (ROOT / "README.md").read_text().count("\n")
    assert lines <= 250, f"README.md has {lines} lines; reference and rationale belong in docs/"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves_to_a_file_and_heading_in_the_repository(page):
    text = page.read_text()
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        assert file.exists(), f"{page.name}: link to {target} does not resolve"
        assert ROOT in file.parents or file == ROOT, f"{page.name}: link to {target} leaves the repository"
        if anchor and file.suffix == ".md":
            headings = {slug(h) for h in re.findall(r"^#+ (.+)$", file.read_text(), re.M)}
            assert anchor in headings, f"{page.name}: {target}: no heading with anchor #{anchor}"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_page_refers_to_files_outside_the_repository(page):
    text = page.read_text()
    for outside in ("../shared", "SPEC.md", "/work/"):
        assert outside not in text, f"{page.name} refers to {outside}, which a user of this repository does not have"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_table_is_generated_or_marked_as_a_hand_written_reference(page):
    """A table of figures typed by hand goes stale; only reference tables (names, types, units) may be typed."""
    text = GENERATED.sub("", page.read_text())
    lines = text.splitlines()
    in_code = False
    for n, line in enumerate(lines):
        if line.startswith("```"):
            in_code = not in_code
        if in_code or not line.startswith("|") or (n and lines[n - 1].startswith("|")):
            continue
        before = next((lines[k] for k in range(n - 1, -1, -1) if lines[k].strip()), "")
        assert before == REFERENCE, (f"{page.name}:{n + 1}: a table that tools/make_docs.py does not write; "
                                     f"generate it from committed data, or mark a reference table with {REFERENCE}")


def test_every_page_is_what_make_docs_writes_from_the_committed_data():
    out = subprocess.run([sys.executable, str(ROOT / "tools" / "make_docs.py"), "--check"], cwd=ROOT,
                         capture_output=True, text=True, timeout=budget_s(300))
    assert out.returncode == 0, out.stdout + out.stderr


def test_a_generated_block_with_a_typed_figure_is_rewritten_and_an_unknown_one_refused():
    docs = make_docs()
    page = (ROOT / "docs" / "reproduction.md").read_text()
    block = GENERATED.search(page).group(0)
    tampered = page.replace(block, block.replace("0.3", "0.4", 1))
    assert tampered != page and docs.render_page(tampered, "reproduction.md") == page
    with pytest.raises(SystemExit, match="no generator named 'nonesuch'"):
        docs.render_page("<!-- generated:nonesuch -->\n<!-- /generated:nonesuch -->", "x.md")


def test_every_generator_is_used_on_some_page():
    docs = make_docs()
    used = {name for page in docs.PAGES for name in re.findall(r"<!-- generated:([a-z0-9_]+) -->",
                                                                (ROOT / page).read_text())}
    assert used == set(docs.GENERATORS)


def test_the_five_packages_share_the_changelog_s_newest_version():
    newest = re.search(r"^## \[(\d+\.\d+\.\d+)\]", (ROOT / "CHANGELOG.md").read_text(), re.M).group(1)
    for package in ("uuv_msgs_py", "uuv_sim", "uuv_feedback", "uuv_planner", "uuv_bringup"):
        src = ROOT / "ros_ws" / "src" / package
        assert f"<version>{newest}</version>" in (src / "package.xml").read_text(), package
        assert f'version="{newest}"' in (src / "setup.py").read_text(), package


def test_a_missing_scenario_file_is_an_error_never_a_silent_substitute(tmp_path):
    spec = importlib.util.spec_from_file_location("bench", ROOT / "scripts" / "bench.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    assert bench.AUTHORS_SCENARIOS.exists()
    with pytest.raises(FileNotFoundError, match="missing"):
        bench._subset(tmp_path / "absent.json", (0, 1), str(tmp_path))
