"""What the leader renders: F_ee, the 80 Hz cue along the probe axis, T_c, limits, delay, loss."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from services.geometry import so3
from services.leader.force_rendering import ForceRenderer, RenderingParams, delay_gain

MS = 1_000_000
PROBE_ALONG_X = so3.exp((0.0, math.pi / 2, 0.0))  # TCP z along base +x


def state(wrench=(0.0,) * 6, orientation=PROBE_ALONG_X):
    return SimpleNamespace(wrench=wrench, tcp_orientation=orientation)


def vf(position=False, orientation=False, omega=(0.0, 0.0, 0.0), a=0.45, h=80.0, b=0.2):
    return SimpleNamespace(
        position_active=position,
        orientation_active=orientation,
        orientation_error=omega,
        cue_amplitude_n=a,
        cue_frequency_hz=h,
        cue_torque_gain=b,
    )


def run(renderer, n, st, status, start=0):
    out = []
    for k in range(start, start + n):
        renderer.on_state(st, k * MS)
        renderer.on_vf(status, k * MS)
        out.append(renderer.wrench(k * MS))
    return np.array(out)


def test_the_measured_wrench_is_rendered_as_it_is_without_delay():
    w = run(ForceRenderer(), 10, state((1.0, -2.0, 3.0, 0.1, 0.0, -0.1)), vf())
    np.testing.assert_allclose(w[-1], (1.0, -2.0, 3.0, 0.1, 0.0, -0.1))


def test_the_vibration_is_80_hz_045_n_along_the_probe_axis_only_while_active():
    renderer = ForceRenderer(RenderingParams(cue_ramp_s=0.0))
    off = run(renderer, 500, state(), vf(position=False))
    assert np.abs(off).max() == 0.0
    on = run(renderer, 1000, state(), vf(position=True), start=500)
    np.testing.assert_allclose(on[:, 1:], 0.0, atol=1e-12)  # along base x = probe z only
    assert math.sqrt(2.0) * np.sqrt((on[:, 0] ** 2).mean()) == pytest.approx(0.45, rel=1e-6)
    spectrum = np.abs(np.fft.rfft(on[:, 0]))
    assert np.fft.rfftfreq(1000, 0.001)[np.argmax(spectrum)] == pytest.approx(80.0)
    # the axis follows the probe: a probe along base z vibrates along z
    along_z = run(renderer, 50, state(orientation=so3.IDENTITY), vf(position=True), start=1500)
    np.testing.assert_allclose(along_z[:, :2], 0.0, atol=1e-12)
    assert np.abs(along_z[:, 2]).max() > 0.4


def test_the_vibration_phase_runs_on_through_a_toggle():
    renderer = ForceRenderer(RenderingParams(cue_ramp_s=0.0))
    samples = {}
    for k in range(400):
        active = not 100 <= k < 237  # off for an odd stretch, then on again
        renderer.on_state(state(), k * MS)
        renderer.on_vf(vf(position=active), k * MS)
        samples[k] = renderer.wrench(k * MS)[0]
    expected = [0.45 * math.sin(2 * math.pi * 80.0 * k / 1000) for k in range(400)]
    for k in list(range(0, 100)) + list(range(237, 400)):
        assert samples[k] == pytest.approx(expected[k], abs=1e-9)


def test_the_envelope_fades_the_vibration_in_without_a_step():
    renderer = ForceRenderer(RenderingParams(cue_ramp_s=0.005))
    w = run(renderer, 20, state(), vf(position=True))
    assert np.abs(w[:5, 0]).max() < 0.45 * 0.9
    assert np.abs(np.diff(w[:, 0])).max() < 0.45 * 2 * math.pi * 80 * 0.001 + 0.1


def test_the_orientation_cue_is_b_times_omega_err_while_active():
    omega = (0.1, -0.3, 0.05)
    on = run(ForceRenderer(), 3, state(), vf(orientation=True, omega=omega))
    np.testing.assert_allclose(on[-1, 3:], 0.2 * np.array(omega))
    off = run(ForceRenderer(), 3, state(), vf(orientation=False, omega=omega))
    np.testing.assert_allclose(off[-1, 3:], 0.0)


def test_forces_and_torques_saturate_per_axis_at_the_device_limits():
    renderer = ForceRenderer(RenderingParams(force_limit_n=10.0, torque_limit_nm=0.5))
    renderer.on_state(state((15.0, -12.0, 3.0, 0.9, -0.2, -2.0)), 0)
    renderer.on_vf(vf(), 0)
    out = renderer.render(0)
    assert out.wrench == (10.0, -10.0, 3.0, 0.5, -0.2, -0.5)
    assert out.saturated


@pytest.mark.parametrize("delay_s", [0.0, 0.05, 0.2])
def test_with_delay_the_contact_force_is_attenuated_and_the_cues_are_not(delay_s):
    renderer = ForceRenderer(delay_s=delay_s)
    out = run(
        renderer,
        5,
        state((0.0, 0.0, 4.0, 0.0, 0.0, 0.0)),
        vf(orientation=True, omega=(0.0, 0.0, 0.5)),
    )
    gain = 1.0 / (1.0 + delay_s / 0.05)
    assert out[-1, 2] == pytest.approx(4.0 * gain)
    assert out[-1, 5] == pytest.approx(0.1)
    assert delay_gain(delay_s, 0.05) == pytest.approx(gain)


def test_a_new_delay_is_followed_smoothly_and_attenuation_can_be_turned_off():
    renderer = ForceRenderer()
    st = state((0.0, 0.0, 4.0, 0.0, 0.0, 0.0))
    run(renderer, 10, st, vf())
    renderer.set_delay(0.05)
    soon = run(renderer, 20, st, vf(), start=10)
    later = run(renderer, 4000, st, vf(), start=30)
    assert soon[-1, 2] > 3.5  # 20 ms after the change: still near the old gain
    assert later[-1, 2] == pytest.approx(2.0, rel=1e-3)
    plain = ForceRenderer(RenderingParams(attenuate_with_delay=False), delay_s=0.3)
    assert run(plain, 3, st, vf())[-1, 2] == pytest.approx(4.0)


def test_stale_follower_data_fades_to_zero():
    params = RenderingParams(stale_after_s=0.05, fade_s=0.1)
    renderer = ForceRenderer(params)
    renderer.on_state(state((0.0, 0.0, 4.0, 0.0, 0.0, 0.2)), 0)
    renderer.on_vf(vf(position=True, orientation=True, omega=(1.0, 0.0, 0.0)), 0)
    assert renderer.render(50 * MS).wrench[2] == pytest.approx(4.0, abs=0.46)
    half = renderer.render(100 * MS)
    assert half.freshness == pytest.approx(0.5)
    assert half.contact[2] == pytest.approx(2.0)
    gone = renderer.render(151 * MS)
    assert gone.wrench == (0.0,) * 6
    assert ForceRenderer().render(0).wrench == (0.0,) * 6  # nothing received yet
