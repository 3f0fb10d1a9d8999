"""The README is a short front door and the docs are findable: its links and anchors resolve,
it has the front door's sections (the two commands, .ci/run's test command word for word; 6-8
next steps, each one command and a page; every FMU), docs/commands.md names every command and
scenario script, every docs page is listed in docs/index.md and opens with what it answers, and no issue or work-item number is left in
the product (code, messages, systems, docs)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = ROOT / "README.md"

#: where the product's text lives: the package, the FMU wrappers, systems, scripts, docs, CI
PRODUCT = [ROOT / "src", ROOT / "fmus", ROOT / "orchestration", ROOT / "benchmarks", DOCS,
           ROOT / "ci", ROOT / ".ci", README, ROOT / "pyproject.toml"]
SUFFIXES = {".py", ".md", ".toml", ".sh", ""}
#: "issue 12", "issues 3-5", "issue #4", "item 3", "items 2-4" (a tracker's numbering)
TRACKER = re.compile(r"\bissues?\s*#?\d|\bitems?\s+\d", re.I)


def _product_files():
    for p in PRODUCT:
        files = [p] if p.is_file() else sorted(q for q in p.rglob("*") if q.is_file())
        for f in files:
            generated = any(part.endswith(".egg-info") or part in ("__pycache__", "build", "dist")
                            for part in f.parts)
            if f.suffix in SUFFIXES and not generated:
                yield f


def test_no_tracker_numbers_in_the_product():
    hits = []
    for f in _product_files():
        try:
            text = f.read_text()
        except UnicodeDecodeError:
            continue
        for n, line in enumerate(text.splitlines(), 1):
            if TRACKER.search(line):
                hits.append(f"{f.relative_to(ROOT)}:{n}: {line.strip()[:80]}")
    assert not hits, "issue/item numbers in the product:\n" + "\n".join(hits)


@pytest.mark.parametrize("line, hit", [("see issue 12.4", True), ("(issue #3)", True),
                                       ("issues 10-12", True), ("items 2-4", True),
                                       ("an issue with the rig", False), ("item (a)", False)])
def test_tracker_pattern(line, hit):
    assert bool(TRACKER.search(line)) is hit


def test_readme_is_short():
    n = len(README.read_text().splitlines())
    assert n <= 200, f"README.md has {n} lines; the front door holds at most about 200"


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")


def _anchors(md: Path) -> set[str]:
    return {_slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", md.read_text(), re.M)}


def _links(md: Path):
    for target in re.findall(r"\]\(([^)\s]+)\)", md.read_text()):
        if not re.match(r"[a-z]+://", target):
            yield target


@pytest.mark.parametrize("md", [README, *sorted(DOCS.glob("*.md"))], ids=lambda p: p.name)
def test_relative_links_and_anchors_resolve(md):
    bad = []
    for target in _links(md):
        path, _, anchor = target.partition("#")
        dest = (md.parent / path).resolve() if path else md
        if not dest.exists():
            bad.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(target)
    assert not bad, f"{md.name}: links that do not resolve: {bad}"


def test_slug_is_githubs():
    assert _slug("Recorded flights: worked example and tests") == "recorded-flights-worked-example-and-tests"
    assert _slug("All 96 real thrust-stand records") == "all-96-real-thrust-stand-records"


def _section(text: str, heading: str) -> str:
    """The body of the section ``heading`` (a ``## `` line) up to the next ``## ``."""
    body = text[text.index(heading) + len(heading):]
    return body[: body.index("\n## ")] if "\n## " in body else body


def test_commands_page_names_every_command_and_script():
    table = (DOCS / "commands.md").read_text()
    commands = sorted(p.stem.replace("_", "-") for p in (ROOT / "src/flexfmu/commands").glob("*.py")
                      if p.name != "__init__.py")
    missing = [c for c in commands if f"`flexfmu {c}" not in table]
    scripts = sorted(p.name for p in (ROOT / "orchestration").glob("*.py") if p.name != "swap_sensor.py")
    missing += [s for s in scripts if f"orchestration/{s}" not in table]
    assert not missing, f"docs/commands.md lacks {missing}"


README_SECTIONS = ["## Two commands", "## What you get", "## What to do next",
                   "## A master script in Python", "## The FMUs, and swapping one",
                   "## What is checked", "## What is not done yet"]


def test_readme_has_the_front_door_sections_in_order():
    text = README.read_text()
    at = [text.find(h + "\n") for h in README_SECTIONS]
    assert -1 not in at, [h for h, i in zip(README_SECTIONS, at) if i < 0]
    assert at == sorted(at), "README sections out of order"


def test_readme_next_steps_are_six_to_eight_commands_each_with_a_page():
    rows = [r for r in _section(README.read_text(), "## What to do next").splitlines()
            if r.startswith("| ") and not r.startswith("| to ")]
    assert 6 <= len(rows) <= 8, len(rows)
    for r in rows:
        cells = [c.strip() for c in r.strip("|").split(" | ")]
        assert len(cells) == 3, r
        assert re.fullmatch(r"`[^`]+`", cells[1]), f"one command per row: {r}"
        assert "](docs/" in cells[2], f"a link into docs/: {r}"


def _ci_test_command() -> str:
    lines = [ln for ln in (ROOT / ".ci/run").read_text().splitlines() if "pytest" in ln]
    assert len(lines) == 1, lines
    return lines[0].strip()


def test_readme_and_testing_page_show_the_ci_test_command_and_the_main_job():
    """The README's two commands are what a user types: the test command is .ci/run's, word for
    word (docs/testing.md shows the same), and the main job is the install plus ``flexfmu run``."""
    ci = _ci_test_command()
    two = [ln.strip() for ln in _section(README.read_text(), "## Two commands").splitlines()
           if ln.startswith("    ")]
    assert len(two) == 2, two
    main, tests = two
    assert tests == ci, (tests, ci)
    assert f"    {ci}\n" in (DOCS / "testing.md").read_text()
    assert main.startswith("python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/flexfmu run ")


def test_readme_fmu_table_lists_every_fmu_once():
    table = _section(README.read_text(), "## The FMUs, and swapping one")
    rows = "\n".join(r for r in table.splitlines() if r.startswith("| ") and not r.startswith("| role "))
    listed = re.findall(r"`([A-Z][A-Za-z0-9]+)`", rows)
    shipped = sorted(m.group(1) for f in (ROOT / "fmus").glob("*.py")
                     for m in re.finditer(r"^class (\w+)\(", f.read_text(), re.M))
    assert sorted(listed) == shipped, (set(listed) ^ set(shipped))


def test_index_lists_every_page_and_every_page_says_what_it_answers():
    index = (DOCS / "index.md").read_text()
    pages = sorted(p.name for p in DOCS.glob("*.md") if p.name != "index.md")
    assert [p for p in pages if f"({p})" not in index] == []
    for p in sorted(DOCS.glob("*.md")):
        head = p.read_text().split("\n")[:6]
        assert head[0].startswith("# "), f"{p.name}: no title"
        assert any(line.startswith("This page answers") for line in head), \
            f"{p.name}: the page must open with what it answers ('This page answers: ...')"


def test_readme_picture_is_committed_png():
    text = README.read_text()
    imgs = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert len(imgs) == 1, imgs                   # one picture of the main job
    png = ROOT / imgs[0]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def _readme_shell_commands():
    """Every command the README shows: its indented command lines and the backticked commands of
    its next-steps table, split at ``&&``."""
    text = README.read_text()
    lines = [ln.strip() for ln in text.splitlines() if ln.startswith("    ") and not ln.startswith("     ")]
    lines = [ln for ln in lines if ln.startswith(("python3 ", ".venv/", "flexfmu "))]
    lines += re.findall(r"\| `(\.venv/bin/[^`]+)` \|", text)
    return [c.strip() for ln in lines for c in ln.split("&&")]


def test_every_readme_command_parses_and_names_files_that_exist():
    """Each ``flexfmu ...`` the README shows parses with the real command line (no run), each
    script and input file it names exists in the checkout."""
    import shlex

    from flexfmu.cli import build_parser
    cmds = _readme_shell_commands()
    assert len(cmds) >= 12, cmds
    parser = build_parser()
    for c in cmds:
        argv = shlex.split(c)
        exe = argv[0].rsplit("/", 1)[-1]
        if exe == "flexfmu":
            args = parser.parse_args(argv[1:])
            assert getattr(args, "func", None), c
        elif exe in ("python", "python3") and argv[1:2] != ["-m"]:
            assert (ROOT / argv[1]).is_file(), c
        for a in argv[1:]:
            if a.endswith((".csv", ".toml")) and "/" in a and not a.startswith("out/"):
                assert (ROOT / a).is_file(), (c, a)
