"""follower: the robot site's pure core (no Zenoh, no clock).

robot_description/   URDF of the iiwa 14 + probe (generated once, committed)
robot_model          Pinocchio dynamics per cycle (M, C q̇ + g, J, Λ, J̄ᵀ)
mujoco_scene         MuJoCo scene from the URDF: pedestal, patient skin height field
patient_surface      the skin height field: analytic default chest, or from any mesh
sim_robot            MuJoCo behind robot_interface.RobotInterface
impedance_controller the paper's Cartesian impedance law
wrench_estimator     momentum observer for the TCP wrench
approach_limiter     slows the reference near the skin
connection_quality   excellent/good/fair/poor of the command stream
reference_validation the checks every reference passes (twice)
safety_gate          modes idle/engaged/hold/retract/estop/fault
follower_core        one cycle composed from all of the above

Submodules are imported explicitly (MuJoCo and Pinocchio load only when needed).
"""
