"""The outer loop's sweep: the compiled kernel against its Python reference, and the design
equation checked independently of the sweep on states from a real closed-loop run."""
from pathlib import Path

import numpy as np
import pytest

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup/config"


@pytest.fixture(scope="module")
def recorded():
    """(outer loop, [(p, v, target)] every 10th step of 1 s of paper_damped, sweep target)."""
    from soft_arm_bringup.closed_loop import run_closed_loop
    from soft_arm_bringup.scenario import load_scenario
    from soft_arm_control.outer_loop import OuterLoop
    from soft_arm_control.targets import build_target

    cases = []
    for name in ("paper_damped", "sweep"):
        sc = load_scenario(CONFIG / f"{name}.yaml", {"sim.duration": 1.0})
        log = run_closed_loop(sc)
        target = build_target(sc.sections.get("target"), sc.sim.rod)
        cases += [(log.p[k], log.v[k], target(log.t[k]), log.theta_star[max(k - 1, 0)])
                  for k in range(0, len(log.t), 10)]
    return OuterLoop(sc.sim.rod), cases


def _inputs(ol, p, v, tg, warm):
    g = ol.gains
    b, pt, _, _ = ol.design_terms(p, v, tg)
    a = (p[1:] - p[:-1]) / ol.grid.ds
    ks, ka = ol.params.k1
    return (a, b, pt, ol.mass, warm, float(ks), float(ka), float(g.k_v_ref[0]), float(g.k_v_ref[1]),
            float(g.k_v_min), float(g.k_v_max), float(g.ref_weight), float(g.smoothing), ol.max_iter)


def test_compiled_sweep_equals_its_python_reference_bit_for_bit(recorded):
    from soft_arm_control.sweep_kernel import sweep
    ol, cases = recorded
    for p, v, tg, warm in cases:
        args = _inputs(ol, p, v, tg, warm)
        fast, ref = sweep(*args), sweep.py_func(*args)
        for x, y in zip(fast[:4], ref[:4], strict=True):
            assert np.array_equal(x, y)
        assert fast[4:] == ref[4:]
    print(f"\n{len(cases)} recorded states: compiled and Python sweeps identical")


def test_sweep_output_satisfies_the_discretised_design_equation(recorded):
    """Independently of the sweep: with the element forces recomputed from theta* (vectorised),
    N_j - N_{j-1} over the node mass + g - p*_tt - [(K_q p~_s)_s] + K_v p~_t + K_p p~ must equal
    the residual the solver reports, and K_v must stay within [k_v_min, k_v_max]."""
    from soft_arm_model.rod import element_forces
    ol, cases = recorded
    g = ol.gains
    worst, saturated = 0.0, 0
    for p, v, tg, _ in cases:
        r = ol.solve(p, v, tg)
        a = (p[1:] - p[:-1]) / ol.grid.ds
        forces = np.zeros((p.shape[0], 2))
        forces[:-1] = element_forces(r.theta_star, a, np.asarray(ol.params.k1))
        _, pt, lap, kp = ol.design_terms(p, v, tg)
        lhs = (forces[1:] - forces[:-1]) / ol.mass[1:, None] + ol.gravity - tg.p_tt[1:]
        rhs = lap[1:] - r.k_v[1:] * pt[1:] - kp[1:]
        scale = np.abs(lhs).max() + np.abs(rhs).max()
        err = np.abs((rhs - lhs) - r.residual[1:]).max()  # residual = right-hand side - left-hand side
        worst = max(worst, err / scale)
        assert np.all(r.k_v >= g.k_v_min) and np.all(r.k_v <= g.k_v_max)
        saturated += int(np.any(np.abs(r.residual[1:]) > 1e-9 * scale))
    print(f"\ndesign equation vs reported residual over {len(cases)} states: worst {worst:.2e} (relative); "
          f"{saturated} states with a saturated gain")
    assert worst < 1e-12


def test_the_closed_loop_start_can_be_moved_for_sensitivity_studies_and_a_bad_offset_is_named():
    """run_closed_loop(initial_offset=...) (studies/outer_global.py): a zero offset is the run
    itself, bit for bit; 1e-9 m moves the result, by less than 1e-6 over 0.5 s;
    an offset that moves the clamped base is refused by name."""
    import numpy as np
    from soft_arm_bringup.closed_loop import run_closed_loop
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / "paper_damped.yaml", {"sim.duration": 0.5})
    n = sc.sim.rod.n_nodes
    plain = run_closed_loop(sc).p_err
    assert np.array_equal(run_closed_loop(sc, initial_offset=np.zeros((n, 2))).p_err, plain)
    offset = np.zeros((n, 2))
    offset[1:] = 1e-9 * np.random.default_rng(0).standard_normal((n - 1, 2))
    moved = run_closed_loop(sc, initial_offset=offset).p_err
    assert not np.array_equal(moved, plain)
    assert np.max(np.abs(moved - plain)) < 1e-6
    offset[0, 1] = 1e-9
    with pytest.raises(ValueError, match=r"initial_offset: .*row 0 \(the clamped base\) zero"):
        run_closed_loop(sc, initial_offset=offset)


def test_the_not_converged_text_is_built_only_when_read(recorded, monkeypatch):
    """The NOT_CONVERGED reasons (not_converged_text) cost more than the sweep: solve builds them
    only when the result's message is read, once, and the text is what it was before (the nodes
    with a gain at a bound, from the solve's own arrays)."""
    import soft_arm_control.outer_loop as ol_mod
    from soft_arm_control.outer_loop import STATUS_NOT_CONVERGED, OuterLoop
    ol, cases = recorded
    ol = OuterLoop(ol.params)
    built = []
    real = ol_mod.not_converged_text
    monkeypatch.setattr(ol_mod, "not_converged_text", lambda *a: built.append(a) or real(*a))
    results = [ol.solve(p, v, tg) for p, v, tg, _ in cases]
    failed = [r for r in results if r.status == STATUS_NOT_CONVERGED]
    assert failed and built == []
    text = failed[0].message
    assert len(built) == 1 and failed[0].message == text and len(built) == 1
    assert text == real(ol.gains, failed[0].residual, failed[0].k_v, built[0][3], built[0][4], failed[0].residual_rel)
    assert "least-squares point returned" in text or "above the tolerance" in text
    assert all(r.message == "" for r in results if r.status != STATUS_NOT_CONVERGED)


def test_the_graph_sends_the_text_only_when_the_status_changes(recorded, monkeypatch):
    """outer_loop.text_on_change, as the outer-loop node sends it: the message of a step whose
    status differs from the previous step's, "" otherwise, and for those the text is never built."""
    import soft_arm_control.outer_loop as ol_mod
    from soft_arm_control.outer_loop import OuterLoop, text_on_change

    ol, cases = recorded
    ol = OuterLoop(ol.params)
    built = []
    real = ol_mod.not_converged_text
    monkeypatch.setattr(ol_mod, "not_converged_text", lambda *a: built.append(a) or real(*a))
    previous, sent, changes = None, [], 0
    for p, v, tg, _ in cases:
        r = ol.solve(p, v, tg)
        sent.append((r.status, text_on_change(r, previous)))
        changes += r.status != previous and r.status != ol_mod.STATUS_OK
        previous = r.status
    statuses = [s for s, _ in sent]
    assert len(set(statuses)) > 1, "the recorded states should hold more than one status"
    first = [i == 0 or statuses[i] != statuses[i - 1] for i in range(len(sent))]
    assert all((text != "") == (is_first and status != ol_mod.STATUS_OK)
               for (status, text), is_first in zip(sent, first, strict=True))
    assert len(built) == changes > 0
