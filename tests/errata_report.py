"""The errata report as rows (label, verdict, check, witness, both columns' LaTeX and kind),
read from the committed ``generated/errata.md`` or converted from computed entries, so the
same assertions run on both (``tests/test_errata.py``)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

COMMITTED = Path(__file__).resolve().parents[1] / "generated" / "errata.md"

_TABLE = re.compile(r"^\| (\d+) \| (.+?) \| (.+?) \| \*\*(\w+)\*\* \| (.*) \|$", re.M)
_SECTION = re.compile(
    r"^### (\d+)\. .*?\n\n"
    r"printed(?P<pk> \(prose: [^\n]*\)| \([^\n]*\)):\n\n\$\$ (?P<p>.*?) \$\$\n\n"
    r"derived(?P<dk> \(prose: [^\n]*\)| \([^\n]*\)):\n\n\$\$ (?P<d>.*?) \$\$\n\n"
    r"(?P<w>witness: [^\n]*\n)?", re.M | re.S)


@dataclass(frozen=True)
class Row:
    label: str
    verdict: str
    check: str
    witness: str
    printed: str  # LaTeX of the printed column
    derived: str  # LaTeX of the derived column
    printed_prose: bool
    derived_prose: bool


def committed_rows(text: str) -> dict[str, Row]:
    """Rows of a rendered ``errata.md``; raises if a table row has no form section."""
    table = {int(m[1]): m for m in _TABLE.finditer(text)}
    sections = {int(m[1]): m for m in _SECTION.finditer(text)}
    if not table or set(table) != set(sections):
        raise ValueError(f"errata.md: table rows {sorted(table)} and form sections "
                         f"{sorted(sections)} do not match")
    out = {}
    for k, m in table.items():
        sec = sections[k]
        out[m[2]] = Row(m[2], m[4], m[5], (sec["w"] or "").strip(), sec["p"], sec["d"],
                        sec["pk"].startswith(" (prose:"), sec["dk"].startswith(" (prose:"))
    return out


def rows_of(errata) -> dict[str, Row]:
    """Rows of computed :class:`~f2bp_sym.verification.errata.Erratum` entries."""
    from f2bp_sym.verification.structured import Prose

    return {e.label: Row(e.label, e.verdict, e.check, e.witness, e.printed.latex,
                         e.derived.latex, isinstance(e.printed, Prose),
                         isinstance(e.derived, Prose)) for e in errata}
