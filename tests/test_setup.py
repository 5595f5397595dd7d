"""scripts/setup.sh is idempotent from inside the environment too: `make run` inside
scripts/with_env.sh (as the README tests do) must not rebuild the venv. On a machine whose python3
is a pyenv shim the venv's identity used to be the command's path, which differs inside (the
venv's python3) and outside (the shim), so every inner `make` reinstalled everything."""
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_setup_inside_the_environment_finds_the_venv_up_to_date():
    # make test ran setup just before: from inside the environment nothing is left to do
    res = subprocess.run([str(ROOT / "scripts/with_env.sh"), "bash", str(ROOT / "scripts/setup.sh")], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert "venv up to date" in res.stderr and "creating venv" not in res.stderr, res.stderr[-2000:]
    assert "workspace up to date" in res.stderr, res.stderr[-2000:]
