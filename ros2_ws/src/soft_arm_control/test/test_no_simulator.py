"""The controller stands on the rod model alone: importing every module of soft_arm_control (its
nodes included) must not import the simulator, so that the same controller runs against a real arm."""
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path


def test_no_module_of_the_controller_imports_the_simulator():
    # A fresh interpreter: this test session has imported soft_arm_sim already.
    code = (
        "import importlib, pkgutil, sys\n"
        "import soft_arm_control\n"
        "mods = [m.name for m in pkgutil.iter_modules(soft_arm_control.__path__, 'soft_arm_control.')]\n"
        "for m in mods:\n"
        "    importlib.import_module(m)\n"
        "bad = sorted(k for k in sys.modules if k == 'soft_arm_sim' or k.startswith('soft_arm_sim.'))\n"
        "print(len(mods), ' '.join(bad))\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    count, *bad = res.stdout.split()
    package = Path(__file__).resolve().parents[1] / "soft_arm_control"
    assert int(count) == len(list(package.glob("[!_]*.py"))), res.stdout   # every module (the nodes too)
    assert bad == [], f"soft_arm_control imports the simulator: {bad}"


def test_the_check_fails_when_a_module_imports_the_simulator(monkeypatch, tmp_path):
    """The check above can fail: a module that imports soft_arm_sim shows up in sys.modules."""
    (tmp_path / "probe_pkg").mkdir()
    (tmp_path / "probe_pkg" / "__init__.py").write_text("")
    (tmp_path / "probe_pkg" / "uses_sim.py").write_text("import soft_arm_sim.stepper\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    for name in [k for k in sys.modules if k.startswith("soft_arm_sim")]:
        monkeypatch.delitem(sys.modules, name)
    import probe_pkg

    for m in pkgutil.iter_modules(probe_pkg.__path__, "probe_pkg."):
        importlib.import_module(m.name)
    assert "soft_arm_sim" in sys.modules
