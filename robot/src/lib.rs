//! Serial-chain kinematics from URDF (forward kinematics and damped-least-squares IK), with a kinematic Baxter model.
