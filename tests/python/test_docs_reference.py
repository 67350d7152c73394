"""docs/ names what svquad has, and all of it.

Each list comes from the real thing at test time, never from a copy: the flags (and their
possible values) from the binary's ``--help`` of every subcommand, the parameters from
``svquad params`` (the table itself), the handled commands from the vehicle's own answers over
a real UDP link, the Python names from the installed ``svquad`` package, the files from the
repository. Both ways are checked: everything there is appears in docs/, and everything the
pages (README.md, CONTRIBUTING.md, docs/*.md) name exists.
"""

import importlib
import inspect
import re
import subprocess
import time
from functools import cache

import pytest
import pymavlink.mavutil  # noqa: F401  (conftest selects the dialect; the import keeps order)
from pymavlink.generator import mavparse

from conftest import DIALECT_XML, REPO, UPSTREAM_DIR, binary_path

DOCS = sorted((REPO / "docs").glob("*.md"))
PAGES = [REPO / "README.md", REPO / "CONTRIBUTING.md", *DOCS]
# clap's own flags, which every program has.
CLAP_FLAGS = {"--help", "--version"}


def run_binary(*args):
    r = subprocess.run(
        [str(binary_path()), *args], capture_output=True, text=True, timeout=60, check=True
    )
    return r.stdout


# --------------------------------------------------------------------------------------------
# What the binary has
# --------------------------------------------------------------------------------------------

OPTION = re.compile(r"^\s+(?:-\w, )?(--[a-z][a-z0-9-]*)")
POSSIBLE_INLINE = re.compile(r"\[possible values: ([^\]]+)\]")
POSSIBLE_ITEM = re.compile(r"^\s+- ([\w-]+)(?::|$)")


@cache
def subcommands():
    """The subcommands ``svquad --help`` lists (but `help`)."""
    text = run_binary("--help")
    block = text.split("Commands:", 1)[1].split("\n\n", 1)[0]
    names = [line.split()[0] for line in block.splitlines() if line.strip()]
    return [n for n in names if n != "help"]


@cache
def flags_of(sub):
    """{flag: [possible values]} of one subcommand, from its ``--help``."""
    found = {}
    current = None
    in_values = False
    for line in run_binary(sub, "--help").splitlines():
        if m := OPTION.match(line):
            current = m.group(1)
            found[current] = []
            in_values = False
            if v := POSSIBLE_INLINE.search(line):
                found[current] += [x.strip() for x in v.group(1).split(",")]
        elif current and "Possible values:" in line:
            in_values = True
        elif current and in_values and (m := POSSIBLE_ITEM.match(line)):
            found[current].append(m.group(1))
        elif current and (v := POSSIBLE_INLINE.search(line)):
            found[current] += [x.strip() for x in v.group(1).split(",")]
    return {f: vals for f, vals in found.items() if f not in CLAP_FLAGS}


DECLARED = re.compile(
    r"^# (?P<what>.*?)(?: \[(?P<unit>[^\]]+)\])? range (?P<lo>\S+) … (?P<hi>\S+)$"
)


@cache
def parameters():
    """[(name, default, unit, low, high, description)] of `svquad params`, in its order."""
    rows, comment = [], None
    for line in run_binary("params").splitlines():
        if m := DECLARED.match(line):
            comment = m
        elif line.strip() and not line.startswith("#"):
            name, value = line.split()
            assert comment, f"no declaration comment above {name}"
            rows.append((name, value, comment["unit"] or "", comment["lo"], comment["hi"],
                         comment["what"]))
            comment = None
    return rows


def parameter_names():
    return {row[0] for row in parameters()}


def parameter_table():
    """docs/parameters.md's table of every parameter, as `svquad params` declares them."""
    lines = ["| parameter | default | unit | range | what it is |", "|---|---|---|---|---|"]
    for name, value, unit, lo, hi, what in parameters():
        what = what.replace("|", "\\|")
        lines.append(f"| `{name}` | {value} | {unit} | {lo} … {hi} | {what} |")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# Reading the pages: which program each --flag belongs to
# --------------------------------------------------------------------------------------------

FENCE = re.compile(r"^\s*```")
SPAN = re.compile(r"`([^`]+)`")
FLAG = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")
# `svquad` as a command, in code only: alone or with its subcommand.
SVQUAD = re.compile(r"(?:^|(?<=[;|&(]))\s*svquad(?:\s+([a-z]+))?(?![\w.-])")
# Other programs whose flags the pages show; named anywhere on the line.
FOREIGN = re.compile(
    r"(?<![\w-])(cargo|mavproxy\.py|MAVProxy|mavlogdump\.py|valgrind|callgrind|maturin|pip3?|"
    r"python3?|pytest|rustup|rustc|apt-get|curl|[\w./-]+\.py|scripts/[\w-]+)(?![\w-])"
)


def joined_lines(page):
    """(line number, line) of a page, a prose line whose code span runs on to the next line
    joined to it."""
    lines = page.read_text().splitlines()
    out, i, fenced = [], 0, False
    while i < len(lines):
        first, line = i + 1, lines[i]
        if FENCE.match(line):
            fenced = not fenced
        while not fenced and line.count("`") % 2 and i + 1 < len(lines) and lines[i + 1].strip():
            i += 1
            line += " " + lines[i]
        out.append((first, line))
        i += 1
    return out


def units(page):
    """(line number, [(text, kind)], paragraph number) for every line of a page. kind: "" for
    prose, "span" for a `code span`, "code" for a line of a code block (a backslash
    continuation joined to it), "output" for one of a ```text block."""
    out = []
    in_block = False
    paragraph = 0
    pending = ""
    for no, line in joined_lines(page):
        if FENCE.match(line):
            in_block = not in_block
            # A ```text block shows what a program printed: its paths are not references.
            block_kind = "output" if line.strip()[3:].startswith("text") else "code"
            paragraph += 1
            continue
        if in_block:
            if line.rstrip().endswith("\\"):
                pending += line.rstrip()[:-1] + " "
                continue
            out.append((no, [(pending + line, block_kind)], paragraph))
            pending = ""
            paragraph += 1
            continue
        if not line.strip():
            paragraph += 1
            continue
        pieces = []
        at = 0
        for m in SPAN.finditer(line):
            pieces.append((line[at : m.start()], ""))
            pieces.append((m.group(1), "span"))
            at = m.end()
        pieces.append((line[at:], ""))
        out.append((no, pieces, paragraph))
    return out


def flag_mentions(pages=PAGES):
    """Every ``--flag`` the pages show, with its owner: a subcommand of svquad, "any" (svquad,
    subcommand unknown) or None (another program's)."""
    mentions = []
    for page in pages:
        paragraph_sub = {}
        for no, pieces, paragraph in units(page):
            owner = None  # None: nothing named yet on this line
            named = False
            for text, is_code in pieces:
                events = []
                for m in FOREIGN.finditer(text):
                    events.append((m.start(), "foreign", None))
                if is_code:
                    for m in SVQUAD.finditer(text):
                        sub = m.group(1) if m.group(1) in subcommands() else "run"
                        events.append((m.start(), "svquad", sub))
                        if m.group(1) in subcommands():
                            paragraph_sub[paragraph] = m.group(1)
                    for m in FLAG.finditer(text):
                        events.append((m.start(), "flag", m.group(0)))
                for _, kind, value in sorted(events, key=lambda e: e[0]):
                    if kind == "foreign":
                        owner, named = None, True
                    elif kind == "svquad":
                        owner, named = value, True
                    elif named:
                        mentions.append((page.name, no, value, owner))
                    else:
                        mentions.append((page.name, no, value, paragraph_sub.get(paragraph, "any")))
    return mentions


def docs_text():
    return "\n".join(p.read_text() for p in DOCS)


# --------------------------------------------------------------------------------------------
# Flags
# --------------------------------------------------------------------------------------------


def test_the_help_was_read():
    assert {"run", "scenario", "sweep", "view", "params", "bench"} <= set(subcommands())
    assert "--instance" in flags_of("run") and "--out" in flags_of("scenario")
    assert flags_of("run")["--port-scheme"] == ["px4", "stride"], flags_of("run")
    assert "fleets" in flags_of("bench")["--only"]


def test_every_flag_of_every_subcommand_is_in_the_docs():
    """A flag of `run` may be shown with or without a subcommand; another subcommand's flag
    must be shown with it (on the line, or in the paragraph, of a `svquad SUB`)."""
    shown = {(flag, owner) for _, _, flag, owner in flag_mentions(DOCS)}
    missing = []
    for sub in subcommands():
        owners = {sub, "any"} if sub == "run" else {sub}
        for flag in flags_of(sub):
            if not any((flag, o) in shown for o in owners):
                missing.append(f"svquad {sub} {flag}")
    assert not missing, "flags no page of docs/ shows:\n" + "\n".join(missing)


def test_every_possible_value_of_a_flag_is_in_the_docs():
    text = docs_text()
    missing = []
    for sub in subcommands():
        for flag, values in flags_of(sub).items():
            for value in values:
                shown = rf"{re.escape(flag)}[\s=]+(?:[\w-]+,)*{re.escape(value)}(?![\w-])"
                if not re.search(shown, text):
                    missing.append(f"svquad {sub} {flag} {value}")
    assert not missing, "values docs/ never shows as `--flag VALUE`:\n" + "\n".join(missing)


def test_every_flag_the_pages_give_svquad_exists():
    every = set().union(*(flags_of(s) for s in subcommands()))
    wrong = []
    for page, no, flag, owner in flag_mentions():
        if owner is None:
            continue
        known = every if owner == "any" else set(flags_of(owner)) | CLAP_FLAGS
        if flag not in known:
            wrong.append(f"{page}:{no}: {flag} (as a flag of {owner})")
    assert not wrong, "flags svquad does not have:\n" + "\n".join(wrong)


# --------------------------------------------------------------------------------------------
# Parameters
# --------------------------------------------------------------------------------------------

UPPER_NAME = re.compile(r"(?<![\w.])([A-Z][A-Z0-9]*_[A-Z0-9_]*[A-Z0-9]|[A-Z][A-Z0-9]*_\*)(?![\w])")


def test_the_parameter_table_is_the_declarations():
    """docs/parameters.md lists every parameter with its default, unit, range and meaning,
    as the binary declares them; on a change, the message holds the table to paste."""
    text = (REPO / "docs" / "parameters.md").read_text()
    start = text.find("| parameter | default |")
    assert start >= 0, "docs/parameters.md has no table of every parameter"
    end = text.find("\n\n", start)
    shown = text[start : end + 1 if end >= 0 else len(text)]
    assert shown == parameter_table(), (
        "docs/parameters.md's parameter table differs from `svquad params`; replace it with:\n"
        + parameter_table()
    )


def test_every_parameter_is_in_the_docs():
    text = docs_text()
    names = parameter_names()
    assert len(names) > 50, f"`svquad params` was read: {len(names)} names"
    missing = sorted(n for n in names if not re.search(rf"(?<!\w){n}(?!\w)", text))
    assert not missing, "parameters no page of docs/ names:\n" + "\n".join(missing)


@cache
def dialect_names():
    """Every name the dialect defines (messages, enums, entries), and each MAV_CMD entry's
    name without MAV_CMD_ (the pages' NAV_WAYPOINT, DO_SET_PLATES)."""
    xml = mavparse.MAVXML(str(UPSTREAM_DIR / "common.xml"), mavparse.PROTOCOL_2_0)
    ours = mavparse.MAVXML(str(DIALECT_XML), mavparse.PROTOCOL_2_0)
    names = set()
    for x in (xml, ours):
        names |= {m.name for m in x.message}
        for e in x.enum:
            names.add(e.name)
            for entry in e.entry:
                names.add(entry.name)
                if entry.name.startswith("MAV_CMD_"):
                    names.add(entry.name[len("MAV_CMD_") :])
                if entry.name.startswith(e.name + "_"):
                    names.add(entry.name[len(e.name) + 1 :])
    return names


def test_every_parameter_the_pages_name_exists():
    """A name in capitals with a parameter group's prefix (SV_, SIM_, MPC_ …) that is no
    MAVLink name must be a parameter; `BAT1_*` must match one."""
    names = parameter_names()
    prefixes = {n.split("_", 1)[0] for n in names}
    wrong = []
    for page in PAGES:
        for no, line in enumerate(page.read_text().splitlines(), 1):
            for token in UPPER_NAME.findall(line):
                if token.split("_", 1)[0] not in prefixes or token in dialect_names():
                    continue
                if token.endswith("*"):
                    if not any(n.startswith(token[:-1]) for n in names):
                        wrong.append(f"{page.name}:{no}: {token}")
                elif token not in names:
                    wrong.append(f"{page.name}:{no}: {token}")
    assert not wrong, "parameters svquad does not have:\n" + "\n".join(wrong)


# --------------------------------------------------------------------------------------------
# Commands
# --------------------------------------------------------------------------------------------

COMMANDS_DOC = REPO / "docs" / "commands.md"
ROW = re.compile(r"^\| (MAV_CMD_[A-Z0-9_]+) \| (\d+) \|")


def documented_commands():
    """{name: handled?} of commands.md's tables: the "Unsupported" section's are not."""
    section, found = "", {}
    for line in COMMANDS_DOC.read_text().splitlines():
        if line.startswith("## "):
            section = line[3:]
        elif m := ROW.match(line):
            found[m.group(1)] = not section.startswith("Unsupported")
    return found


def probes():
    """{command id: [params, …]} to try, from common.xml and svquad.xml: all zeros first, then
    each value of each parameter that takes an enum (the unit of INJECT_FAILURE, the output
    function of ACTUATOR_TEST …), the others zero."""
    enums, commands = {}, {}
    for path in (UPSTREAM_DIR / "common.xml", DIALECT_XML):
        x = mavparse.MAVXML(str(path), mavparse.PROTOCOL_2_0)
        for e in x.enum:
            enums.setdefault(e.name, []).extend(
                entry.value for entry in e.entry if not entry.name.endswith("_ENUM_END")
            )
        for e in x.enum:
            if e.name != "MAV_CMD":
                continue
            for entry in e.entry:
                if entry.name.endswith("_ENUM_END"):
                    continue
                tries = [[0.0] * 7]
                for p in entry.param:
                    if getattr(p, "enum", "") and p.enum in enums:
                        for v in enums[p.enum]:
                            params = [0.0] * 7
                            params[int(p.index) - 1] = float(v)
                            tries.append(params)
                commands[entry.value] = (entry.name, tries)
    return commands


def handled_commands(sim_factory):
    """Names of the commands the vehicle answers otherwise than UNSUPPORTED for some probe.
    Commands are sent in waves, one outstanding per command id (an ACK names only the id)."""
    sim = sim_factory("--speedup", "1")
    conn = sim.connect()
    dialect = sim.dialect
    todo = {cid: (name, list(tries)) for cid, (name, tries) in probes().items()}
    handled = set()
    unanswered = []
    while todo:
        wave = {cid: tries.pop(0) for cid, (_, tries) in todo.items()}
        ids = list(wave)
        answers = {}
        for start in range(0, len(ids), 16):
            batch = ids[start : start + 16]
            for cid in batch:
                conn.mav.command_long_send(1, 1, cid, 0, *wave[cid])
            deadline = time.monotonic() + 5.0
            while set(batch) - set(answers) and time.monotonic() < deadline:
                msg = conn.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
                if msg is not None and msg.command in batch:
                    answers.setdefault(msg.command, msg.result)
            unanswered += [todo[c][0] for c in batch if c not in answers]
        for cid in ids:
            if cid in answers and answers[cid] != dialect.MAV_RESULT_UNSUPPORTED:
                handled.add(todo[cid][0])
        todo = {
            cid: v for cid, v in todo.items() if v[0] not in handled and v[1] and cid in answers
        }
    assert not unanswered, f"commands without an ACK: {sorted(set(unanswered))}"
    return frozenset(handled)


@pytest.fixture(scope="module")
def handled(dialect, tmp_path_factory):
    """The handled commands, probed once on a vehicle of this module's own."""
    from conftest import Sim, merge_args

    state = tmp_path_factory.mktemp("state")
    started = []

    def factory(*args):
        s = Sim(merge_args(args) + ["--state-dir", str(state)], dialect)
        started.append(s)
        s.wait_ready()
        return s

    try:
        yield handled_commands(factory)
    finally:
        for s in started:
            s.stop()


@pytest.mark.timeout(300)
def test_every_handled_command_is_in_the_commands_page(handled):
    assert len(handled) > 20, f"the probe found too few: {sorted(handled)}"
    doc = documented_commands()
    missing = sorted(c for c in handled if not doc.get(c))
    assert not missing, (
        "handled, but in no table of docs/commands.md (outside Unsupported):\n"
        + "\n".join(missing)
    )


@pytest.mark.timeout(300)
def test_every_command_the_page_lists_as_handled_is_handled(handled):
    listed = documented_commands()
    wrong = sorted(c for c, is_handled in listed.items() if is_handled and c not in handled)
    assert not wrong, (
        "listed as handled in docs/commands.md, answered UNSUPPORTED:\n" + "\n".join(wrong)
    )


MISSIONS_DOC = REPO / "docs" / "missions.md"
ITEM_ROW = re.compile(r"^\| ([A-Z][A-Z0-9_]+) \| (\d+) \|")


def documented_mission_items():
    """{name: id} of missions.md's table of mission items (the one whose header says item)."""
    found, in_table = {}, False
    for line in MISSIONS_DOC.read_text().splitlines():
        if line.startswith("| item |"):
            in_table = True
        elif in_table and (m := ITEM_ROW.match(line)):
            found[m.group(1)] = int(m.group(2))
        elif in_table and not line.startswith("|"):
            break
    return found


def mission_items_flown(sim):
    """Names (without MAV_CMD_) of the commands the vehicle takes as a mission item: each is
    uploaded alone, at 10 m above a point near home, and what the MISSION_ACK does not call
    MAV_MISSION_UNSUPPORTED is flown."""
    conn = sim.connect()
    d = sim.dialect
    home = conn.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=10)
    assert home is not None, "no GLOBAL_POSITION_INT"
    taken = set()
    for cid, (name, _) in probes().items():
        conn.mav.mission_count_send(1, 1, 1, mission_type=d.MAV_MISSION_TYPE_MISSION)
        ack = None
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            msg = conn.recv_match(type=["MISSION_REQUEST_INT", "MISSION_ACK"], blocking=True,
                                  timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "MISSION_ACK":
                ack = msg
                break
            conn.mav.mission_item_int_send(
                1, 1, 0, d.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, cid, 0, 1, 0, 0, 0, 0,
                home.lat, home.lon, 10.0, mission_type=d.MAV_MISSION_TYPE_MISSION,
            )
        assert ack is not None, f"no MISSION_ACK for a mission of {name}"
        if ack.type != d.MAV_MISSION_UNSUPPORTED:
            taken.add(name.removeprefix("MAV_CMD_"))
    return taken


@pytest.mark.timeout(300)
def test_the_mission_items_page_lists_every_item_flown_and_no_other(sim, dialect):
    flown = mission_items_flown(sim("--speedup", "1"))
    listed = documented_mission_items()
    assert len(listed) >= 8, f"the table was read: {listed}"
    wrong_id = {n: i for n, i in listed.items() if getattr(dialect, "MAV_CMD_" + n, None) != i}
    assert not wrong_id, f"ids that are not the dialect's: {wrong_id}"
    assert flown == set(listed), (
        f"flown but not in docs/missions.md's table: {sorted(flown - set(listed))}; "
        f"in the table but refused as MAV_MISSION_UNSUPPORTED: {sorted(set(listed) - flown)}"
    )


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

TOP = (
    "src|tests|docs|scripts|python|web|benches|missions|params|scenarios|sweeps|integrations|"
    "validation|dialect|fuzz|fuzz-harness|examples|\\.ci"
)
PATH = re.compile(rf"(?<![\w./~-])((?:{TOP})/[\w./*-]*|[\w-]+\.(?:toml|xml|md|lock))(?![\w/-])")
PLACEHOLDER = re.compile(r"(?:^|/)[A-Z][A-Z_-]*(?:[./]|$)")  # missions/FILE.waypoints, runs/NNNN/


def test_every_file_the_pages_name_exists():
    wrong = []
    checked = 0
    for page in PAGES:
        for no, pieces, _ in units(page):
            for text, is_code in pieces:
                if not is_code:
                    continue
                if is_code == "output":
                    continue
                for token in PATH.findall(text):
                    token = token.rstrip(".").split("::")[0]
                    if PLACEHOLDER.search(token):
                        continue
                    if "/" not in token and not (REPO / token).exists():
                        # A bare file name: a root file, or one named as a type (`.plan`).
                        if token in ("Cargo.toml", "Cargo.lock", "svquad.xml", "README.md"):
                            wrong.append(f"{page.name}:{no}: {token}")
                        continue
                    checked += 1
                    if "*" in token:
                        if not list(REPO.glob(token)):
                            wrong.append(f"{page.name}:{no}: {token} (matches nothing)")
                    elif not (REPO / token).exists():
                        wrong.append(f"{page.name}:{no}: {token}")
    assert checked > 50, f"only {checked} paths were read"
    assert not wrong, "files the pages name that do not exist:\n" + "\n".join(wrong)


# --------------------------------------------------------------------------------------------
# Python names
# --------------------------------------------------------------------------------------------

PY_NAME = re.compile(r"(?<![\w./-])svquad((?:\.[A-Za-z_]\w*)+)")
NOT_PYTHON = {"xml", "py", "toml"}  # svquad.xml, svquad.py: files


def resolve(dotted):
    """The object ``svquad.a.b.c`` names, importing submodules on the way; None if none."""
    parts = dotted.split(".")
    obj = importlib.import_module(parts[0])
    for i, part in enumerate(parts[1:], 1):
        if hasattr(obj, part):
            obj = getattr(obj, part)
            continue
        try:
            obj = importlib.import_module(".".join(parts[: i + 1]))
        except ImportError:
            return None
    return obj


BLOCK = re.compile(r"^\s*```[^\n]*\n(.*?)^\s*```", re.S | re.M)
# In a block that imports the dialect module as `svquad`, svquad.X is the dialect's.
DIALECT_ALIAS = re.compile(r"from svquad\.mavlink import [^\n]*\bsvquad\b")


def python_names(page):
    """(line number, dotted name) of each svquad.X the page's code shows, the dialect
    module's names (svquad.MAV_CMD_DO_SET_PLATES after `from svquad.mavlink import svquad`)
    given as svquad.mavlink.svquad.X."""
    text = page.read_text()
    found = []
    for m in BLOCK.finditer(text):
        block = m.group(1)
        prefix = "svquad.mavlink.svquad" if DIALECT_ALIAS.search(block) else "svquad"
        first = text.count("\n", 0, m.start(1)) + 1
        for k, line in enumerate(block.splitlines()):
            if line.lstrip().startswith(("from ", "import ")):
                continue
            found += [(first + k, prefix + n.group(1)) for n in PY_NAME.finditer(line)]
    prose = BLOCK.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    for no, line in enumerate(prose.splitlines(), 1):
        for span in SPAN.findall(line):
            found += [(no, "svquad" + n.group(1)) for n in PY_NAME.finditer(span)]
    return [(no, d) for no, d in found if d.split(".")[1] not in NOT_PYTHON]


def test_every_python_name_the_pages_give_exists():
    importlib.import_module("svquad")  # scripts/test installs it; a missing package fails here
    wrong = []
    checked = 0
    for page in PAGES:
        for no, dotted in python_names(page):
            checked += 1
            if resolve(dotted) is None:
                wrong.append(f"{page.name}:{no}: {dotted}")
    assert checked > 10, f"only {checked} names were read"
    assert not wrong, "Python names the package does not have:\n" + "\n".join(wrong)


CALL = re.compile(r"^(\w+)\((.*)\)$", re.S)


def test_every_call_python_md_shows_takes_the_arguments_it_shows():
    """`name(a, b=, c=None)` in python.md: a method of Sim or Batch (or a function of the
    package) that has parameters named a, b and c. Literal arguments ([t1, …], "manual") and
    `…` are not names and are not checked."""
    import svquad

    owners = [svquad.Sim, svquad.Batch, svquad]
    wrong = []
    checked = 0
    text = (REPO / "docs" / "python.md").read_text()
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    for span in SPAN.findall(text):
        span = " ".join(span.split())
        m = CALL.match(span.removeprefix("svquad.").removeprefix("gym."))
        if not m:
            continue
        name, args = m.groups()
        candidates = [getattr(o, name) for o in owners if callable(getattr(o, name, None))]
        if name in ("Sim", "Batch"):
            candidates = [getattr(svquad, name)]
        if not candidates:
            continue
        wanted = []
        for arg in re.split(r",\s*(?![^\[\]{}()]*[\]})])", args):
            arg = arg.strip()
            key = re.match(r"^([a-z_]\w*)\s*(?:=|$)", arg)
            if key:
                wanted.append(key.group(1))
        checked += 1
        ok = False
        for c in candidates:
            try:
                sig = inspect.signature(c)
            except (TypeError, ValueError):
                continue
            if set(wanted) <= set(sig.parameters):
                ok = True
        if not ok:
            wrong.append(f"{span}: {name} takes no parameter named {', '.join(wanted)}")
    assert checked > 15, f"only {checked} calls were read"
    assert not wrong, "calls python.md shows with arguments they do not take:\n" + "\n".join(wrong)
