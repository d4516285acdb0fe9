"""Nothing a user reads can be false: every figure the READMEs quote from a run is tagged
with that run (committed in the repository) and must equal what the run's files say; every
command the READMEs show names a real subcommand and real options."""

from __future__ import annotations

import re
import shlex

import pytest
from docs_figures import DOCS, REF, ROOT, TABLE, check

from bench.cli import COMMANDS, build_parser


@pytest.mark.parametrize("doc", DOCS)
def test_quoted_figures_match_their_runs(doc):
    text = (ROOT / doc).read_text()
    assert not check(text), check(text)


def test_the_readme_is_short_and_quotes_the_reference_run():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert len(TABLE.findall(text)) == 1 and len(REF.findall(text)) >= 4
    assert "aoi-full" not in text  # a run no clone has


def test_every_docs_page_is_in_the_site_and_the_site_pages_quote_the_runs():
    """Each page under docs/ is in mkdocs.yml's nav (the site shows it), and the pages that
    took over the README's results still quote the committed runs they come from."""
    import yaml

    nav = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]

    def pages(items):
        for it in items:
            for v in it.values():
                yield from (pages(v) if isinstance(v, list) else [v])

    listed = set(pages(nav))
    for p in (ROOT / "docs").glob("*.md"):
        assert p.name in listed, f"docs/{p.name} is not in mkdocs.yml's nav"
    for p in (ROOT / "paper").glob("*.md"):  # the site's paper/ is the paper folder
        assert f"paper/{p.name}" in listed, f"paper/{p.name} is not in mkdocs.yml's nav"
    quoted = sum(len(REF.findall((ROOT / d).read_text())) for d in DOCS if d.startswith("docs/"))
    assert quoted >= 40


def test_the_site_builds_without_a_warning_and_its_api_roles_are_links(tmp_path):
    """``mkdocs build --strict`` (what ``make test`` runs) passes, and the API reference
    shows the docstrings' Sphinx roles as links or code, never as raw ``:class:`` text."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d",
                        str(tmp_path / "site")], cwd=ROOT, capture_output=True, text=True,
                       env=env, timeout=300)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "WARNING" not in r.stderr, r.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert not re.search(r":(class|func|mod|data|meth|attr):", api)
    assert api.count("autorefs-internal") >= 5
    assert not (tmp_path / "site" / "_ext").exists()


def test_no_project_history_in_user_facing_text():
    """Docs, docstrings and generated files speak of the project, not of its work items:
    no issue or item numbers outside CHANGELOG.md."""
    pattern = re.compile(r"\b(?:[Ii]ssue|[Ii]tem) \d+")
    files = [ROOT / d for d in DOCS] + sorted((ROOT / "paper").glob("*.md"))
    files += sorted((ROOT / "agents").glob("*.yaml"))
    files += sorted((ROOT / "bench" / "harness" / "suites").glob("*.yaml"))
    for folder in ("bench", "planners", "agents", "defenses", "tests"):
        files += sorted((ROOT / folder).rglob("*.py"))
    files = sorted(set(files))
    hits = [f"{f.relative_to(ROOT)}: {m.group(0)}" for f in files
            for m in pattern.finditer(f.read_text())]
    assert not hits, hits


def test_the_paper_readme_quotes_every_study_and_the_robustness_summary():
    """The training studies' evidence lives in paper/README.md: one quoted table per study
    and the per-agent robustness summary (an edit once dropped the latter unnoticed)."""
    text = (ROOT / "paper" / "README.md").read_text()
    for tag in ("study:recipe", "study:motion", "study:ablation", "study:transfer"):
        assert f"<!--ref-table:paper|{tag}-->" in text, tag
    assert "<!--ref-table:results/reference/aoi|robustness-->" in text


def _commands(text: str) -> list[list[str]]:
    """``bench ...`` lines of the fenced shell blocks (continuations joined)."""
    out = []
    for block in re.findall(r"```bash\n(.*?)```", text, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("#", 1)[0].strip()
            for part in line.split("&&"):
                words = shlex.split(part.strip())
                if words[:1] == ["bench"] and len(words) > 1:
                    out.append(words[1:])
    return out


@pytest.mark.parametrize("doc", DOCS)
def test_documented_commands_parse(doc):
    """Each documented ``bench`` command is accepted by the real parser (options exist,
    choices are valid); placeholders like <agent> are replaced by a valid value."""
    subs = {"<agent>": "ddpg", "<S>": "0", "W": "2", "N": "2", "I": "0"}
    for words in _commands((ROOT / doc).read_text()):
        words = [subs.get(w, w) for w in words]
        if words[0] not in COMMANDS:
            pytest.fail(f"{doc}: unknown command in: bench {' '.join(words)}")
        parser = build_parser(words[0])
        try:
            parser.parse_args(words)
        except SystemExit:
            pytest.fail(f"{doc}: 'bench {' '.join(words)}' does not parse")


def test_python_snippets_run_as_written():
    """The docs' Python blocks that start with an import run in a fresh namespace, as a
    reader would paste them."""
    ran = 0
    for doc in DOCS:
        for code in re.findall(r"```python\n(.*?)```", (ROOT / doc).read_text(), re.S):
            if code.lstrip().startswith("import"):
                exec(compile(code, doc, "exec"), {})
                ran += 1
    assert ran >= 1
