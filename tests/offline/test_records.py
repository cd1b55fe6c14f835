"""The experiment records hold together: every script under runs/ that the manual, the docs, the model card or a
committed run script names is in the tree (a clean clone has no ignored files, so an ignored script fails here)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = re.compile(r"(?<![\w/.-])runs/[\w./+-]+\.(?:py|sh)\b")


def _named_scripts() -> dict[str, set[str]]:
    """{script path: the files that name it}, from README.md, docs/, edge/models/ and runs/ (.md, .sh, .txt)."""
    texts = [ROOT / "README.md", *(ROOT / "docs").glob("*.md"), *(ROOT / "edge" / "models").glob("*.md")]
    texts += [p for p in (ROOT / "runs").rglob("*") if p.suffix in {".sh", ".txt", ".md"} and p.is_file()]
    named: dict[str, set[str]] = {}
    for t in texts:
        for m in SCRIPT.findall(t.read_text(errors="replace")):
            named.setdefault(m, set()).add(str(t.relative_to(ROOT)))
    return named


def test_every_runs_script_the_records_name_exists() -> None:
    named = _named_scripts()
    assert len(named) > 50  # the records do name their scripts: the pattern still finds them
    missing = {s: sorted(by)[:3] for s, by in named.items() if not (ROOT / s).is_file()}
    assert not missing, f"scripts named but not in the tree (ignored by .gitignore?): {missing}"
