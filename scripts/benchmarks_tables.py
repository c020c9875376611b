"""Quote each committed results folder's table in docs/BENCHMARKS.md, between its markers
`<!-- table: docs/results/<folder> -->` and `<!-- end table -->`. Run after a row lands:

    python scripts/benchmarks_tables.py

The tables themselves are rebuilt from the logs by `glocdiff eval`; this only copies them."""
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RECORD = "procedural-test"
# a marker's old table (none for a new marker) runs to its own end marker, never across another marker
MARKED = re.compile(r"<!-- table: (\S+) -->\n(?:(?:(?!<!-- table:).)*?<!-- end table -->|)", re.S)


def quote_tables(text: str, root: Path) -> tuple[str, int]:
    """text with every marker's table quoted from root/<folder>/table.md, and how many markers."""
    def fill(m):
        folder = root / m.group(1)
        if not (folder / "table.md").is_file():
            print(f"benchmarks_tables: {folder} has no table.md yet; its marker stays empty")
            return m.group(0)
        table = (folder / "table.md").read_text().strip()
        if folder.name != RECORD:       # the loops' legend once, under the record's table
            table = "\n".join(line for line in table.splitlines() if not line.startswith("Loop v"))
        return f"<!-- table: {m.group(1)} -->\n{table}\n<!-- end table -->"

    return MARKED.subn(fill, text)


def main() -> int:
    doc = ROOT / "docs" / "BENCHMARKS.md"
    new, n = quote_tables(doc.read_text(), ROOT)
    doc.write_text(new)
    print(f"benchmarks_tables: {n} tables quoted in {doc}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
