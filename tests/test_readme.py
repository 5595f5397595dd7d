"""Every `scripts/with_env.sh ...` command that README.md and docs/bags.md show runs as written
(on the session's graph run, which stands in for runs/<run>, runs/a and runs/b) and exits 0."""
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
