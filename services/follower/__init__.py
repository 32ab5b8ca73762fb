"""follower: the robot site, in four parts that import downward only.

core/        one control cycle from the pure pieces: safety gate, reference validation,
             connection quality, approach limiter, the fixtures' slot, the workspace
control/     the control mathematics: Pinocchio robot model, Cartesian impedance law,
             momentum observer, their numba kernels, the robot's URDF
simulation/  MuJoCo: the scene, the patient's skin height field, the simulated arm
site/        the follower on Zenoh: the 1 kHz loop around `core.FollowerCore`

Submodules are imported explicitly (MuJoCo and Pinocchio load only when needed).
"""
