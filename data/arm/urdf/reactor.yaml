# The arm of data/arm/reactor.yaml with its kinematic chain read from reactor.urdf (urdfdom), the way
# ROS users describe an arm: this file only maps the URDF's joints (by name) to AX-12 IDs, centres,
# directions and limits, and holds the gripper and control sections. tests: host/tests/test_arm.cpp
# UrdfArm checks the URDF's forward kinematics against reactor.yaml's at random joint angles.
# [urdf], [ids], [ax12] below: the sources cited in data/arm/reactor.yaml.
version: 1
name: urdf-phantomx-reactor-wrist
description: 6-DOF AX-12 arm with wrist rotate and a parallel gripper (PhantomX Reactor dimensions)
urdf: reactor.urdf        # relative to this file
hand_link: fingertip     # the URDF link at the fingers' centre
joints:
  # name, AX-12 ID, raw position at 0 rad, direction (+1/-1), limits. Waist, elbow and roll keep
  # 0.02..0.12 rad inside the servo's +-2.618 [ax12]; the shoulder and wrist take [urdf]'s limits
  # (the shoulder's +-pi/2 is where the upper arm meets the base). The mirrored servo's raw position
  # is 1023 minus the first's: centre 511, direction -1 [ids]. Centres are nominal: calibrate the
  # real arm's zero pose (the upper arm's 14.9 deg bend [urdf] lives in the shoulder's centre).
  - {name: waist,        id: 1, center: 512, direction: 1,  min: -2.55, max: 2.55, vmax: 4.0, amax: 20.0, jmax: 200.0}
  - {name: shoulder,     id: 2, center: 512, direction: 1,  min: -1.57, max: 1.57, vmax: 3.0, amax: 15.0, jmax: 150.0,
     pair: {id: 3, center: 511, direction: -1}}
  - {name: elbow,        id: 5, center: 512, direction: 1,  min: -2.50, max: 2.50, vmax: 3.0, amax: 15.0, jmax: 150.0,
     pair: {id: 4, center: 511, direction: -1}}
  - {name: wrist,        id: 6, center: 512, direction: -1, min: -1.70, max: 1.90, vmax: 4.0, amax: 20.0, jmax: 200.0}
  - {name: wrist_rotate, id: 7, center: 512, direction: 1,  min: -2.60, max: 2.60, vmax: 4.0, amax: 20.0, jmax: 200.0}
  - {name: gripper,      id: 8, center: 512, direction: 1,  min: -0.10, max: 1.60, vmax: 4.0, amax: 20.0, jmax: 200.0}
gripper:
  joint: gripper
  closed_at: 0.0          # gripper joint angle with the fingers touching, rad
  opening_per_rad: 0.0191 # m/rad: the opening over the servo's 90 deg (1.5708 rad) of travel [ids]
  max_opening: 0.030      # m: the finger travel [urdf], taken as the whole separation (conservative)
  finger_width: 0.010     # m, each finger's contact width
  finger_axis: 1.5708     # rad: at roll 0 the fingers close across the arm (the radial direction
                          # turned by this); the wrist_rotate joint adds its angle, so the finger
                          # line takes any yaw (a line: it repeats every pi, and the roll spans more)
control:
  control_hz: 200
  telemetry_hz: 100
  watchdog_ms: 200
  estop: hold             # hold | torque_off
  return_delay: 0         # AX-12 Return Delay Time register
  status_return_level: 1
  pair_tolerance: 0.10    # rad: the most a mirrored pair may disagree before the controller faults
