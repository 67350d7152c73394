"""docs/commands.md stays true: every id in its tables is the dialect's, and every command it
calls unsupported is answered MAV_RESULT_UNSUPPORTED by the vehicle."""

import re

import pytest

from conftest import REPO, command_long

DOC = REPO / "docs" / "commands.md"
ROW = re.compile(r"^\| (MAV_CMD_[A-Z0-9_]+) \| (\d+) \|")


def rows():
    """(section, name, id) of each table row, the section being the last ``##`` heading."""
    section = ""
    for line in DOC.read_text().splitlines():
        if line.startswith("## "):
            section = line[3:]
        elif m := ROW.match(line):
            yield section, m.group(1), int(m.group(2))


def test_every_command_id_in_the_doc_is_the_dialects(dialect):
    found = list(rows())
    assert len(found) > 50, f"the tables were read: {len(found)} rows"
    wrong = [(name, n, getattr(dialect, name, None)) for _, name, n in found if getattr(dialect, name, None) != n]
    assert not wrong, f"ids that are not the dialect's: {wrong}"
    names = [name for _, name, _ in found]
    assert len(names) == len(set(names)), "a command listed twice"


@pytest.mark.timeout(60)
def test_every_command_the_doc_calls_unsupported_is_answered_unsupported(sim, dialect):
    conn = sim().connect()
    unsupported = [(name, n) for section, name, n in rows() if section.startswith("Unsupported")]
    assert len(unsupported) > 20
    answers = {name: command_long(conn, n).result for name, n in unsupported}
    wrong = {k: v for k, v in answers.items() if v != dialect.MAV_RESULT_UNSUPPORTED}
    assert not wrong, f"answered otherwise than UNSUPPORTED: {wrong}"
