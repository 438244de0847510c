"""The mixer's output stage: PX4's CA_ROTOR* geometry to an output map, and THR_MDL_FAC."""

from __future__ import annotations

import pytest

from mavfc.lib.mixer import Mixer, output_map, thrust_to_output

PAPER = ((0.127, 0.127, -0.127, -0.127), (-0.127, 0.127, 0.127, -0.127), (-0.016, 0.016, -0.016, 0.016))
# PX4 quad X (airframe 4001): 0 FR CCW, 1 BL CCW, 2 FL CW, 3 BR CW
PX4_QUAD_X = ((0.15, -0.15, 0.15, -0.15), (0.25, -0.19, -0.19, 0.19), (0.05, 0.05, -0.05, -0.05))


def test_paper_geometry_is_identity() -> None:
    assert output_map(*PAPER) == (0, 1, 2, 3)


def test_px4_quad_x_order() -> None:
    # mixer FL <- output 2, FR <- 0, BR <- 3, BL <- 1
    assert output_map(*PX4_QUAD_X) == (2, 0, 3, 1)


@pytest.mark.parametrize("bad", [
    ((0.15, 0.15, 0.15, -0.15), (0.25, -0.19, -0.19, 0.19), (0.05, 0.05, -0.05, -0.05)),  # two in one quadrant
    ((0.15, -0.15, 0.15, -0.15), (0.25, -0.19, -0.19, 0.19), (-0.05, 0.05, -0.05, -0.05)),  # FR spinning CW
    ((0.0, -0.15, 0.15, -0.15), (0.25, -0.19, -0.19, 0.19), (0.05, 0.05, -0.05, -0.05)),  # on an axis
])
def test_geometry_the_x_mix_cannot_fly_is_refused(bad) -> None:
    with pytest.raises(ValueError):
        output_map(*bad)


@pytest.mark.parametrize("fac", [0.0, 0.3, 0.7, 1.0])
def test_thrust_curve_inverts(fac: float) -> None:
    for t in (0.0, 0.05, 0.3, 0.574, 1.0):
        u = thrust_to_output(t, fac)
        assert 0.0 <= u <= 1.0
        assert (1 - fac) * u + fac * u * u == pytest.approx(t, abs=1e-12)


def test_px4_order_yaw_goes_to_the_ccw_outputs() -> None:
    """+yaw (nose right) raises the CCW rotors: PX4 outputs 0 (FR) and 1 (BL)."""
    motors, _, _ = Mixer(0.05).mix((0.0, 0.0, 0.1), 0.5)
    m = output_map(*PX4_QUAD_X)
    out = [0.0] * 4
    for i, n in enumerate(m):
        out[n] = motors[i]
    assert out[0] > 0.5 and out[1] > 0.5 and out[2] < 0.5 and out[3] < 0.5


def test_output_stage() -> None:
    from mavfc.lib.mixer import OutputStage

    m = (0.1, 0.2, 0.3, 0.4)
    assert OutputStage().apply(m) == m  # the default passes the commands through
    st = OutputStage.from_geometry(*PX4_QUAD_X, fac=1.0)
    assert st.apply(m) == pytest.approx((0.2 ** 0.5, 0.4 ** 0.5, 0.1 ** 0.5, 0.3 ** 0.5))
    with pytest.raises(ValueError):
        OutputStage((0, 0, 1, 2))
    with pytest.raises(ValueError):
        OutputStage((0, 1, 2, 3), fac=1.5)
