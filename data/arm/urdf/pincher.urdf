<?xml version="1.0"?>
<!-- The PhantomX Pincher arm (data/arm/pincher.yaml) as a kinematic chain, in brace's joint
     convention: at 0 rad every joint points the arm straight up, the waist turns about +z, shoulder,
     elbow and wrist pitch forward (towards +y) about -x. Dimensions (m) are the arm file's links
     (table to shoulder axis 0.0445, upper arm 0.1059, forearm 0.1059, wrist axis to the fingertip
     centre 0.0862); limits (rad) as the arm file's; effort (N m) and velocity (rad/s) from the
     ROBOTIS AX-12A e-Manual. brace reads it through data/arm/urdf/pincher.yaml. -->
<robot name="phantomx_pincher">
  <link name="base_link"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="hand_link"/>
  <link name="fingertip"/>
  <joint name="waist" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.0445" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.60" upper="2.60" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="shoulder" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.80" upper="1.80" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="0 0 0.1059" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-2.30" upper="2.30" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="forearm_link"/>
    <child link="hand_link"/>
    <origin xyz="0 0 0.1059" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="-1.90" upper="1.90" effort="1.5" velocity="6.2"/>
  </joint>
  <joint name="fingertip_joint" type="fixed">
    <parent link="hand_link"/>
    <child link="fingertip"/>
    <origin xyz="0 0 0.0862" rpy="0 0 0"/>
  </joint>
</robot>
