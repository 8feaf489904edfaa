# The arm of data/arm/pincher.yaml with its kinematic chain read from pincher.urdf (urdfdom), the way
# ROS users describe an arm: this file only maps the URDF's joints (by name) to AX-12 IDs, centres,
# directions and limits, and holds the gripper and control sections. tests: host/tests/test_arm.cpp
# UrdfArm checks the URDF's forward kinematics against pincher.yaml's at random joint angles.
version: 1
name: urdf-phantomx-pincher
description: 4-DOF AX-12 arm with a parallel gripper (PhantomX Pincher dimensions)
urdf: pincher.urdf        # relative to this file
hand_link: fingertip     # the URDF link at the fingers' centre
joints:
  # name, AX-12 ID, raw position at 0 rad, direction (+1/-1), limits
  - {name: waist,    id: 1, center: 512, direction: 1, min: -2.60, max: 2.60, vmax: 4.0, amax: 20.0, jmax: 200.0}
  - {name: shoulder, id: 2, center: 512, direction: 1, min: -1.80, max: 1.80, vmax: 3.0, amax: 15.0, jmax: 150.0}
  - {name: elbow,    id: 3, center: 512, direction: 1, min: -2.30, max: 2.30, vmax: 3.0, amax: 15.0, jmax: 150.0}
  - {name: wrist,    id: 4, center: 512, direction: 1, min: -1.90, max: 1.90, vmax: 4.0, amax: 20.0, jmax: 200.0}
  - {name: gripper,  id: 5, center: 512, direction: 1, min: -0.50, max: 1.00, vmax: 4.0, amax: 20.0, jmax: 200.0}
gripper:
  joint: gripper
  closed_at: 0.0          # gripper joint angle with the fingers touching, rad
  opening_per_rad: 0.030  # finger separation per rad of the gripper joint, m/rad
  max_opening: 0.030      # m
  finger_width: 0.010     # m, each finger's contact width
  finger_axis: 1.5708     # rad: with the hand pointing down the fingers close across the arm (the
                          # radial direction turned by this). No wrist rotate: a held object turns
                          # with the waist, so the planner only slides it radially or about the waist.
control:
  control_hz: 200
  telemetry_hz: 100
  watchdog_ms: 200
  estop: hold             # hold | torque_off
  return_delay: 0         # AX-12 Return Delay Time register
  status_return_level: 1
