"""Every `scripts/with_env.sh ...` command that README.md and docs/bags.md show runs as written
(on the session's graph run, which stands in for runs/<run>, runs/a and runs/b) and exits 0; so
does every `make run ...` that README.md shows, in its prose or its blocks."""
import re
import shlex
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.ros


def shown_commands(path: Path) -> list[str]:
    text = path.read_text()
    blocks = re.findall(r"```bash\n(.*?)```", text, flags=re.S)
    lines = [line.split("  #")[0].strip() for block in blocks for line in block.splitlines()]
    return [line for line in lines if line.startswith("scripts/with_env.sh ")]


COMMANDS = [(doc, cmd) for doc in ("README.md", "docs/bags.md") for cmd in shown_commands(ROOT / doc)]


def test_the_docs_show_commands():
    assert len(COMMANDS) >= 8, COMMANDS


@pytest.mark.parametrize("doc, command", COMMANDS, ids=[c for _, c in COMMANDS])
def test_a_shown_command_runs_as_written(doc, command, graph_run, tmp_path):
    out, res = graph_run
    assert res.returncode == 0
    run = tmp_path / "run"
    subprocess.run(["cp", "-r", str(out), str(run)], check=True)
    args = [a.replace("runs/<run>", str(run)).replace("runs/a", str(run)).replace("runs/b", str(run))
            for a in shlex.split(command)]
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (doc, command, done.stdout[-2000:], done.stderr[-2000:])
    assert done.stdout.strip(), (doc, command)


def make_run_commands(path: Path) -> list[str]:
    """The `make run ...` commands the text shows: inline (`make run ARGS="..."`) and as block lines;
    `ARGS=name` (the placeholder of the table) is left out."""
    text = path.read_text()
    inline = re.findall(r"`(make run(?: ARGS=(?:\"[^\"]*\"|[^`\s]+))?)`", text)
    blocks = [line.split("#")[0].strip() for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S)
              for line in block.splitlines()]
    found = inline + [line for line in blocks if line.startswith("make run")]
    return sorted({c for c in found if c != "make run ARGS=name"})


MAKE_RUNS = make_run_commands(ROOT / "README.md")


def test_the_readme_shows_make_run_commands():
    assert "make run" in MAKE_RUNS and len(MAKE_RUNS) >= 5, MAKE_RUNS


@pytest.mark.parametrize("command", MAKE_RUNS)
def test_a_shown_make_run_runs_as_written(command):
    """As written, from the repository's root: it writes runs/<scenario>-<time>/, which is removed
    after; only the folder this run names is removed (a user's run beside it is left alone)."""
    import shutil

    made = []
    try:
        done = subprocess.run(shlex.split(command), cwd=ROOT, capture_output=True, text=True, timeout=600)
        made = [ROOT / m for m in re.findall(r"^\[main\] scenario .*, output (\S+)$", done.stdout, re.M)]
        assert done.returncode == 0, (command, done.stdout[-2000:], done.stderr[-2000:])
        assert "messages published / recorded" in done.stdout, (command, done.stdout[-2000:])
        assert len(made) == 1 and (made[0] / "metrics.json").is_file() and (made[0] / "bag").is_dir(), (command, made)
    finally:
        for d in made:
            if d.resolve().parent == (ROOT / "runs").resolve():
                shutil.rmtree(d, ignore_errors=True)
