"""The controller's own rod (controller.controller_rod): overrides of the arm's rod, given as
values or, with `scale`, as factors of the arm's own values."""
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_control.controller import controller_rod
from soft_arm_model.rod_params import ROD

ARM = {"model": "physical", "youngs_modulus": 5.0e5, "density": 1070.0, "radius": 0.02}


def test_a_scaled_model_is_the_arm_times_the_factor_as_if_given_as_values():
    scaled = controller_rod(ARM, {"model": {"scale": {"youngs_modulus": 0.8, "density": 1.1}}})
    given = controller_rod(ARM, {"model": {"youngs_modulus": 0.8 * 5.0e5, "density": 1.1 * 1070.0}})
    assert scaled == given and scaled["youngs_modulus"] == 4.0e5 and scaled["radius"] == 0.02


def test_a_factor_of_a_field_the_arm_leaves_at_its_default_scales_the_default():
    out = controller_rod({}, {"model": {"scale": {"density": 2.0}}})
    assert out["density"] == 2.0 * ROD.defaults()["density"]


@pytest.mark.parametrize("scale, named", [
    ({"youngs_modulus": 0.0}, "controller.model.scale.youngs_modulus = 0.0: must be a finite number > 0"),
    ({"youngs_modulus": float("inf")}, "controller.model.scale.youngs_modulus = inf"),
    ({"youngs_modulus": "low"}, "controller.model.scale.youngs_modulus = 'low'"),
    ({"model": 2.0}, "controller.model.scale.model: rod.model = 'paper' is not a number to scale"),
    ({"lenght": 1.0}, "controller.model.scale: unknown field(s) ['lenght']"),
    ([0.8], "controller.model.scale: must be a mapping of rod fields to factors, got [0.8]"),
])
def test_a_bad_factor_is_refused_by_name(scale, named):
    with pytest.raises(ParameterError) as e:
        controller_rod({}, {"model": {"scale": scale}})
    assert named in str(e.value)
