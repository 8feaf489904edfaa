<?xml version="1.0"?>
<!-- The PhantomX Reactor arm with wrist rotate (data/arm/reactor.yaml) as a kinematic chain, in
     brace's joint convention: at 0 rad every joint points the arm straight up, the waist turns about
     +z, shoulder, elbow and wrist pitch forward (towards +y) about -x, the wrist rotate turns about
     the hand's own axis. Dimensions (m) from RobotnikAutomation/phantomx_reactor_arm,
     phantomx_reactor_arm_description/urdf/phantomx_reactor_wrist.urdf.xacro: base to waist 0.081,
     waist to shoulder 0.0265, shoulder to elbow the straight line of (0.0385, 0.1445) = 0.1495 (its
     14.9 degree bend lives in the shoulder servo's centre), elbow to wrist pitch 0.1535, wrist pitch
     to wrist roll 0.071, roll to the fingers' centre 0.05 + 0.0202. Limits (rad) as the arm file's;
     effort (N m) and velocity (rad/s) from the ROBOTIS AX-12A e-Manual (1.5 N m stall at 12 V, 59 rpm).
     brace reads it through data/arm/urdf/reactor.yaml, which maps the joints to the servos. -->
<robot name="phantomx_reactor_wrist">
  <link name="base_link"/>
  <link name="waist_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="wrist_link"/>
  <link name="hand_link"/>
  <link name="fingertip"/>
  <joint name="waist" type="revolute">
    <parent link="base_link"/>
    <child link="waist_link"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.55" upper="2.55" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="waist_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.0265" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.57" upper="1.57" effort="3.0" velocity="6.2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 0 0.1495" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-2.50" upper="2.50" effort="3.0" velocity="6.2"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_link"/>
    <origin xyz="0 0 0.1535" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.70" upper="1.90" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="wrist_rotate" type="revolute">
    <parent link="wrist_link"/>
    <child link="hand_link"/>
    <origin xyz="0 0 0.071" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.60" upper="2.60" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="fingertip_joint" type="fixed">
    <parent link="hand_link"/>
    <child link="fingertip"/>
    <origin xyz="0 0 0.0702" rpy="0 0 0"/>
  </joint>
</robot>
