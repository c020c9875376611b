"""The docs cannot drift from the CLI: every `glocdiff ...` command quoted in README.md and
docs/BENCHMARKS.md parses with the real argument parser; and the docs speak of the project
only (no rounds of development, no issue numbers)."""
import argparse
import re
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ("README.md", "docs/BENCHMARKS.md", "docs/ARCHITECTURE.md", "docs/DEPLOY.md", "docs/RELIABILITY.md",
        "models/MODEL_CARD.md")


def quoted_commands(text: str) -> list[str]:
    """`glocdiff ...` commands of the text's shell blocks (continuations joined, comments cut)
    and of its inline code, except inline ones that name a command (two words) or show a
    choice or a placeholder."""
    out = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #")[0].strip()
            if line.startswith("glocdiff "):
                out.append(" ".join(line.split()))
    for inline in re.findall(r"`(glocdiff [^`]+)`", text.replace("\n  ", " ").replace("\n", " ")):
        words = inline.split()
        if len(words) > 2 and not any(mark in inline for mark in ("|", "...", "<", "[")):   # 2 words: a name
            out.append(" ".join(words))
    return out


class _Parsed(Exception):
    pass


def _parse_only(monkeypatch, command: str):
    """Run the CLI up to its leaf parser's parse_args, and stop there."""
    from glocdiff_ros.tools.cli import main

    real = argparse.ArgumentParser.parse_args

    def parse_and_stop(self, args=None, namespace=None):
        real(self, args, namespace)
        raise _Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", parse_and_stop)
    argv = shlex.split(command)[1:]
    with pytest.raises(_Parsed):
        main(argv)


@pytest.mark.parametrize("doc", ["README.md", "docs/BENCHMARKS.md", "docs/DEPLOY.md"])
def test_every_quoted_command_parses_with_the_real_parser(doc, monkeypatch, capsys):
    commands = quoted_commands((ROOT / doc).read_text())
    assert len(commands) >= 3, f"{doc}: found only {commands}"
    for command in commands:
        try:
            _parse_only(monkeypatch, command)
        except SystemExit as e:            # --help exits 0 once it has parsed
            if e.code == 0:
                continue
            pytest.fail(f"{doc}: `{command}` does not parse: {capsys.readouterr().err.strip()} (exit {e.code})")


def test_a_wrong_option_is_caught(monkeypatch):
    with pytest.raises(SystemExit):
        _parse_only(monkeypatch, "glocdiff eval --no-such-option")
    assert quoted_commands("```bash\nglocdiff eval \\\n  --quick   # CI size\n```\nand `glocdiff bag info x`") == [
        "glocdiff eval --quick", "glocdiff bag info x"]


def test_the_repository_speaks_only_of_itself():
    rounds = "sess" + "ions?|iss" + "ue #?[0-9]+"           # spelled apart so that this line is no hit
    hits = subprocess.run(["git", "grep", "-n", "-i", "-w", "-E", rounds, "--", *DOCS, "src",
                           "test", "scripts", "params", "docs"], cwd=ROOT, capture_output=True, text=True).stdout
    hits = [h for h in hits.splitlines() if not re.search(r"start_new_session|graph_session|session\.intra_op", h)
            and not h.startswith("test/test_docs.py")]
    assert not hits, "lines that date work by a round of development or cite an issue:\n" + "\n".join(hits[:20])
    assert "../shared" not in "".join((ROOT / d).read_text() for d in DOCS)


def test_readme_and_benchmarks_stay_short():
    assert len((ROOT / "README.md").read_text().splitlines()) < 200
    assert len((ROOT / "docs" / "BENCHMARKS.md").read_text().splitlines()) < 300


def test_every_test_that_reliability_md_names_exists():
    text = (ROOT / "docs" / "RELIABILITY.md").read_text()
    named = re.findall(r"`(test_[a-z_]+\.py)::(test_[a-z0-9_]+)", text)
    assert len(named) >= 8
    for path, name in named:
        assert f"def {name}(" in (ROOT / "test" / path).read_text(), f"RELIABILITY.md names {path}::{name}"


def test_benchmark_tables_fill_a_new_marker_once_and_leave_no_second_end_marker(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("benchmarks_tables", ROOT / "scripts" / "benchmarks_tables.py")
    tables = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tables)
    for name, row in (("a", "| A | 1 |"), ("b", "| B | 2 |")):
        (tmp_path / name).mkdir()
        (tmp_path / name / "table.md").write_text(f"| method | n |\n|---|---|\n{row}\nLoop v2: legend\n")
    doc = ("<!-- table: a -->\n<!-- end table -->\ntext\n"
           "<!-- table: b -->\n| old | 0 |\n<!-- end table -->\n")
    once, n = tables.quote_tables(doc, tmp_path)
    assert n == 2
    assert once.count("<!-- end table -->") == 2
    assert "| A | 1 |" in once and "| B | 2 |" in once and "| old | 0 |" not in once
    assert "Loop v2" not in once and "\ntext\n" in once
    assert tables.quote_tables(once, tmp_path)[0] == once
