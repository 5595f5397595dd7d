"""blas.py: a soft_arm process runs its BLAS pools with one thread (or $SOFT_ARM_BLAS_THREADS)."""
import os
import subprocess
import sys

import pytest

PROBE = ("from soft_arm_common.blas import limit_blas_threads\n"
         "import numpy, scipy.linalg\n"
         "from threadpoolctl import threadpool_info\n"
         "limit_blas_threads()\n"
         "print(sorted({p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'}))\n")


@pytest.mark.parametrize(("env", "expected"), [({}, "[1]"), ({"SOFT_ARM_BLAS_THREADS": "2"}, "[2]")])
def test_every_blas_pool_gets_the_threads_asked(env, expected):
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "OPENBLAS_NUM_THREADS": "2", **env})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == expected


@pytest.mark.parametrize("raw", ["0", "two", "-1"])
def test_a_bad_thread_count_is_named(raw, monkeypatch):
    from soft_arm_common.blas import blas_threads

    monkeypatch.setenv("SOFT_ARM_BLAS_THREADS", raw)
    with pytest.raises(ValueError, match=f"SOFT_ARM_BLAS_THREADS = '{raw}': must be an integer >= 1"):
        blas_threads()


def test_the_in_process_loop_runs_one_thread_and_gives_the_pool_back():
    out = subprocess.run([sys.executable, "-c",
                          "from unittest import mock\n"
                          "from threadpoolctl import threadpool_info\n"
                          "import soft_arm_bringup.closed_loop as cl\n"
                          "seen = []\n"
                          "def inner(*a):\n"
                          "    seen.append({p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'})\n"
                          "with mock.patch.object(cl, '_run_closed_loop', inner):\n"
                          "    cl.run_closed_loop(None)\n"
                          "after = {p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'}\n"
                          "print(seen[0] == {1}, after == {2})\n"],
                         capture_output=True, text=True, timeout=120, env={**os.environ, "OPENBLAS_NUM_THREADS": "2"})
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "True True"


def test_a_node_with_a_bad_thread_count_stops_before_joining_the_graph():
    from soft_arm_bringup.launcher import executable

    res = subprocess.run([str(executable("soft_arm_sim", "sim_node"))], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "SOFT_ARM_BLAS_THREADS": "two"})
    assert res.returncode != 0
    assert "SOFT_ARM_BLAS_THREADS = 'two': must be an integer >= 1" in res.stderr, res.stderr[-2000:]
