"""The follower's control mathematics: the robot model, the impedance law, the observer.

Pure: arrays in, arrays out, no clock and no transport; the 1 kHz arithmetic is compiled
(numba) in `impedance_kernel`.
"""

from __future__ import annotations


def warm_up() -> None:
    """Compile or load every control kernel with the types of the 1 kHz loop
    (`python -m services.kernels` fills numba's cache with it after installing)."""
    import numpy as np

    from services.follower.control.impedance_controller import CartesianImpedanceController
    from services.follower.control.impedance_kernel import flange_wrench_at_tcp
    from services.follower.control.robot_model import RobotModel
    from services.follower.control.wrench_estimator import MomentumObserver
    from services.geometry.so3_kernel import to_matrix_into

    model = RobotModel()  # task_space_terms
    CartesianImpedanceController.for_model(model)  # impedance_law
    MomentumObserver(model.n_joints)  # momentum_observer_step
    to_matrix_into(1.0, 0.0, 0.0, 0.0, np.empty((3, 3)))  # the reference's rotation
    zeros3 = np.zeros(3)
    flange_wrench_at_tcp(
        np.zeros(6), 0, 3, np.zeros(9), zeros3, zeros3, zeros3, zeros3, np.empty(6)
    )
