"""docs/ resolves: every command in docs/findings.md parses with today's CLI, every script it
names exists, and every relative link in docs/*.md points at a file of the repository."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from odyssey_sim.cli.app import build_parser

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FINDINGS = DOCS / "findings.md"


def _command_lines(prefix: str) -> list[str]:
    """Lines of the findings' code blocks that start with ``prefix`` (comments dropped)."""
    lines, inside = [], False
    for line in FINDINGS.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            inside = not inside
        elif inside and line.startswith(prefix):
            lines.append(line.split("#", 1)[0].strip())
    return lines


CLI_LINES = _command_lines("odyssey-sim ")
SCRIPT_LINES = _command_lines("python ")


def test_findings_lists_commands():
    assert len(CLI_LINES) >= 10 and len(SCRIPT_LINES) >= 4


@pytest.mark.parametrize("line", CLI_LINES)
def test_findings_command_parses(line):
    """The flags exist and their values are accepted (nothing is run)."""
    args = build_parser().parse_args(shlex.split(line)[1:])
    assert args.command == shlex.split(line)[1]


@pytest.mark.parametrize("line", SCRIPT_LINES)
def test_findings_script_exists(line):
    script = shlex.split(line)[1]
    assert (ROOT / script).is_file(), script


@pytest.mark.parametrize("doc", sorted(DOCS.glob("*.md")), ids=lambda p: p.name)
def test_relative_links_resolve(doc):
    text = doc.read_text(encoding="utf-8")
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text)
    local = [t for t in targets if "://" not in t]
    assert local, f"{doc.name} links nothing"
    missing = [t for t in local if not (doc.parent / t).exists()]
    assert not missing, missing
