"""The studies' own measuring functions, on signals whose answer is known."""
import numpy as np
import pytest


def test_decay_fits_the_rate_and_frequency_of_a_damped_mode():
    """studies.outer_global.decay: ||p~|| of one damped mode, |A e^(-r t) cos(w t + phi)|, gives
    back r and w (docs/controller.md's late-mode figures rest on it); a growing mode gives r < 0."""
    from studies.outer_global import decay

    t = np.arange(0.0, 10.0 + 1e-9, 0.005)
    for rate, omega, phase in ((0.7, 3.8, 0.3), (1.3, 2.6, 1.1), (-0.1, 35.0, 0.0)):
        e = 0.07 * np.abs(np.exp(-rate * t) * np.cos(omega * t + phase))
        d = decay(t, e)
        assert d["rate"] == pytest.approx(rate, abs=0.01) and d["omega"] == pytest.approx(omega, rel=0.01), (rate, d)
