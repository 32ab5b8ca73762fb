"""Pressing the probe into the default skin: tissue stiffness, series stiffness with the
impedance, the 10 N force limit, and the wrench estimate against the flange sensor.

One closed-loop run per depth (1.2 s each), shared by the tests of this module.
"""

from __future__ import annotations

import numpy as np
import pytest

from services.follower.control.impedance_controller import (
    CartesianImpedanceController,
    ImpedanceParameters,
)
from services.follower.control.wrench_estimator import MomentumObserver
from services.follower.simulation.mujoco_scene import TissueParameters
from services.follower.simulation.sim_robot import SimRobot

from ..conftest import PROBE_LONGITUDINAL, SKIN, skin_point
from ..loops import moving_average, run_impedance

DEPTHS_MM = (2, 5, 10, 20)
CYCLES = 1200
WINDOW = 50  # 50 ms quasi-static window at 1 kHz


@pytest.fixture(scope="module")
def presses(scene, model, q_touch):
    """Reference `d` mm beyond the undeformed skin along −normal, held for 1.2 s."""
    runs = {}
    normal = SKIN.outward_normal
    for depth_mm in DEPTHS_MM:
        sim = SimRobot(scene, q0=q_touch)
        controller = CartesianImpedanceController(model.tau_limit, q_touch)
        observer = MomentumObserver(model.n_joints)
        reference = skin_point() - depth_mm * 1e-3 * normal
        runs[depth_mm] = run_impedance(
            sim, model, controller, lambda _k, r=reference: (r, PROBE_LONGITUDINAL), CYCLES,
            observer,
        )
    return runs


def _steady(values: np.ndarray) -> np.ndarray:
    return values[-WINDOW:].mean(axis=0)


def test_tissue_gives_a_few_mm_at_a_few_newtons(presses):
    """Measured stiffness = force / indentation, against TissueParameters (±3 %), and the
    probe–skin contact itself adds < 0.1 mm (the compliance is the tissue's)."""
    nominal = TissueParameters().stiffness
    for depth_mm, run in presses.items():
        force = -_steady(run["contact"])[0]  # skin pushes the probe toward −x
        indentation = _steady(run["indentation"])
        print(f"depth {depth_mm} mm: {force:.2f} N, indentation {indentation * 1e3:.2f} mm")
        assert force / indentation == pytest.approx(nominal, rel=0.03)
        tcp_depth = SKIN.distance(_steady(run["tcp"])[:3])  # < 0: inside undeformed skin
        assert abs(-tcp_depth - indentation) < 1e-4
    five_newton_indentation = 5.0 / nominal
    assert 0.002 <= five_newton_indentation <= 0.006


def test_steady_force_is_impedance_in_series_with_tissue_and_saturates(presses):
    """F = min(10 N, k_c k_t / (k_c + k_t) · d) within 2 % + 0.05 N."""
    k_c = ImpedanceParameters().translational_stiffness
    k_t = TissueParameters().stiffness
    k_series = k_c * k_t / (k_c + k_t)
    for depth_mm, run in presses.items():
        predicted = min(ImpedanceParameters().max_force_per_axis, k_series * depth_mm * 1e-3)
        force = _steady(run["contact"])
        peak = np.abs(run["contact"]).max(axis=0)
        print(f"depth {depth_mm} mm: steady {-force[0]:.3f} N (predicted {predicted:.3f}), "
              f"impact peak {peak[0]:.1f} N")
        assert -force[0] == pytest.approx(predicted, rel=0.02, abs=0.05)
        assert np.all(np.abs(force[1:]) < 0.5)


def test_quasi_static_force_never_exceeds_the_limit(presses):
    for run in presses.values():
        quasi_static = moving_average(run["contact"], WINDOW)
        assert np.abs(quasi_static).max() <= 10.0 + 0.05


def test_estimated_wrench_matches_the_flange_sensor(presses):
    """Momentum observer vs flange F/T sensor (tool weight removed), after the observer's
    10 ms time constant: force within 0.2 N + 3 %, moment within 0.03 N·m, at every
    instant after the impact transient, and at steady state within 0.05 N."""
    for run in presses.values():
        estimate, sensor = run["estimate"][300:], run["sensor"][300:]
        force_err = np.linalg.norm(estimate[:, :3] - sensor[:, :3], axis=1)
        force_mag = np.linalg.norm(sensor[:, :3], axis=1)
        assert np.all(force_err <= 0.2 + 0.03 * force_mag)
        assert np.abs(estimate[:, 3:] - sensor[:, 3:]).max() <= 0.03
        np.testing.assert_allclose(_steady(estimate)[:3], _steady(sensor)[:3], atol=0.05)
        # and the sensor itself sees the contact force the skin applies
        np.testing.assert_allclose(_steady(sensor)[:3], _steady(run["contact"]), atol=0.05)
