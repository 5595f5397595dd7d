"""controller.physical.design: what each design adds to a scenario of the physical law, where the
scenario gives none (physical.DESIGNS, design_settings)."""
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_control.physical import ADAPTIVE, DEFAULT_DESIGN, DESIGNS, STEP17, PhysicalGains, design_settings

CHAMBERS = {"allocation": {"n_segments": 4, "offsets": [0.005, -0.005], "areas": [4e-5, 4e-5]}}


def law(physical=None, **sections):
    return {"controller": {"law": "physical", "physical": physical or {}}, **sections}


def test_the_default_design_is_step17_with_the_scales_estimated_online_and_the_moment_kept_at_p_min():
    assert DEFAULT_DESIGN == PhysicalGains().design == "adaptive_at_p_min"
    assert DESIGNS["adaptive"] == ADAPTIVE == {**STEP17, "controller.physical.adapt": 2.0}
    assert DESIGNS["adaptive_at_p_min"] == {**ADAPTIVE, "allocation.design_weight": "at_p_min"}
    assert DESIGNS["step17"] == STEP17
    assert design_settings(law(), chambers=True, at_rest=True) == DESIGNS["adaptive_at_p_min"]
    assert design_settings(law({"design": "adaptive"}), chambers=True, at_rest=True) == ADAPTIVE
    assert design_settings(law({"design": "step17"}), chambers=True, at_rest=True) == STEP17


def test_without_chambers_the_design_adds_no_allocation_setting():
    """An allocation: section turns the allocation on (allocation_on): a design must not add one to
    a scenario with ideal actuation."""
    added = design_settings(law(), chambers=False, at_rest=True)
    assert not [key for key in added if key.startswith("allocation.")]
    assert added["controller.physical.adapt"] == 2.0


def test_step17_fills_in_every_setting_the_scenario_does_not_give():
    added = design_settings(law({"design": "step17"}), chambers=True, at_rest=True)
    assert added == DESIGNS["step17"]
    given = design_settings(law({"integral_filter": 0.1, "shear_hold": False}, preflight={"k_i_rule": "decay"}),
                            chambers=True, at_rest=True)
    assert "controller.physical.integral_filter" not in given and "controller.physical.shear_hold" not in given
    assert "preflight.k_i_rule" not in given and given["preflight.design_k_i"] is True


def test_step17_takes_the_rest_offset_only_from_rest_and_n_c_mode_only_with_chambers():
    added = design_settings(law(), chambers=False, at_rest=False)
    assert "controller.physical.rest_offset" not in added and "allocation.n_c_mode" not in added
    assert added["controller.physical.axial"] is True   # ideal actuation applies n_c* as it is


def test_step10_is_the_fields_own_defaults():
    assert design_settings(law({"design": "step10"}), chambers=True, at_rest=True) == {}
    fields = PhysicalGains()
    for key, value in DESIGNS[DEFAULT_DESIGN].items():   # each design setting differs from the field's default
        section, name = key.split(".")[-2:] if key.startswith("controller") else key.split(".")
        if section == "physical":
            assert getattr(fields, name) != value, key


def test_a_design_the_chambers_cannot_realise_is_refused_by_name():
    with pytest.raises(ParameterError, match=r"allocation.n_c_mode = 'account'.*design: step10"):
        design_settings(law(allocation={**CHAMBERS["allocation"], "n_c_mode": "account"}), chambers=True,
                        at_rest=True)
    ok = design_settings(law({"axial": False}, allocation={**CHAMBERS["allocation"], "n_c_mode": "account"}),
                         chambers=True, at_rest=True)
    assert "allocation.n_c_mode" not in ok and "controller.physical.axial" not in ok
    with pytest.raises(ParameterError, match=r"controller.physical.design = 'step99'"):
        design_settings(law({"design": "step99"}), chambers=True, at_rest=True)
