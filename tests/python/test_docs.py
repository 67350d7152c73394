"""The docs stay true: every relative link in README.md, CONTRIBUTING.md and docs/*.md names a
file of the repository, and every #anchor a heading of the page it points into; and every block
marked runnable runs against the real binary with the output it shows."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO, binary_path

PAGES = [REPO / "README.md", REPO / "CONTRIBUTING.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def anchors(page):
    """GitHub's anchors of a Markdown page's headings."""
    found = set()
    for line in page.read_text().splitlines():
        if line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            slug = re.sub(r"[^\w\- ]", "", title).replace(" ", "-")
            found.add(slug)
    return found


def test_every_relative_link_in_the_docs_resolves():
    broken = []
    checked = 0
    for page in PAGES:
        text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)  # code is not prose
        for target in LINK.findall(text):
            if re.match(r"^[a-z]+://", target) or target.startswith("mailto:"):
                continue
            checked += 1
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists():
                broken.append(f"{page.name}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                broken.append(f"{page.name}: {target} (no such heading)")
    assert checked >= 5, f"only {checked} links were read"
    assert not broken, "\n".join(broken)


# A block is run when its fence says so: ```sh run or ```python run. A ```text output block
# right after it holds lines the output must contain, in order ("…" stands for anything).
RUNNABLE = re.compile(
    r"^```(sh|python) run\n(.*?)^```\n(?:\n```text output\n(.*?)^```\n)?", re.S | re.M
)


def runnable_blocks():
    for page in PAGES:
        for k, m in enumerate(RUNNABLE.finditer(page.read_text())):
            yield pytest.param(m.group(1), m.group(2), m.group(3), id=f"{page.name}-{k}")


def test_the_docs_show_runnable_blocks():
    assert len(list(runnable_blocks())) >= 5


@pytest.mark.parametrize(("lang", "code", "expected"), list(runnable_blocks()))
def test_each_runnable_block_in_the_docs_runs_as_shown(lang, code, expected, tmp_path):
    """Runs the block in a scratch folder that holds the repository's scenarios, missions and
    parameter files, with the binary under test on PATH as `svquad`."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "svquad").symlink_to(binary_path().resolve())
    work = tmp_path / "work"
    work.mkdir()
    for name in ("scenarios", "missions", "params", "svquad.xml", "benches", "sweeps"):
        (work / name).symlink_to(REPO / name)
    env = {
        **os.environ,
        "PATH": f"{bin_dir}:{Path(sys.executable).parent}:{os.environ['PATH']}",
        "XDG_STATE_HOME": str(tmp_path / "state"),
    }
    cmd = ["bash", "-euo", "pipefail", "-c", code] if lang == "sh" else [sys.executable, "-c", code]
    r = subprocess.run(cmd, cwd=work, env=env, capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, f"exit {r.returncode}:\n{code}\n--- output ---\n{out}"
    lines = out.splitlines()
    at = 0
    for want in (expected or "").splitlines():
        if not want.strip():
            continue
        pattern = re.compile(".*".join(re.escape(part) for part in want.split("…")))
        while at < len(lines) and not pattern.search(lines[at]):
            at += 1
        assert at < len(lines), f"no line like {want!r} (in order) in:\n{out}"
        at += 1


def test_the_readmes_plot_is_the_one_its_command_draws(tmp_path):
    """docs/images/ep1_step_15cm.svg is what `svquad scenario scenarios/paper/ep1_step_15cm.toml`
    writes (the run is deterministic, so byte for byte)."""
    out = tmp_path / "ep1"
    subprocess.run(
        [str(binary_path()), "scenario", str(REPO / "scenarios/paper/ep1_step_15cm.toml"),
         "--out", str(out)],
        check=True, capture_output=True, timeout=120,
    )
    shown = REPO / "docs" / "images" / "ep1_step_15cm.svg"
    assert (out / "plot.svg").read_bytes() == shown.read_bytes(), (
        f"{shown} is stale: copy {out / 'plot.svg'} over it"
    )
