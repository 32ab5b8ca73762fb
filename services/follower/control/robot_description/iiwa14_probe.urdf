<?xml version="1.0"?>
<robot name="iiwa14_probe">
  <link name="link_0">
    <inertial>
      <origin xyz="-0.01 0 0.07875" rpy="0 0 0"/>
      <mass value="7.05"/>
      <inertia ixx="0.0358999219" ixy="0" ixz="0" iyy="0.0358999219" iyz="0" izz="0.0426525"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.07875" rpy="0 0 0"/>
      <geometry><cylinder radius="0.088" length="0.1375"/></geometry>
    </collision>
  </link>
  <joint name="joint_a1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="320" velocity="1.48352986"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0 -0.02 0.10125" rpy="0 0 0"/>
      <mass value="5.29"/>
      <inertia ixx="0.0287891719" ixy="0" ixz="0" iyy="0.0287891719" iyz="0" izz="0.0214245"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10125" rpy="0 0 0"/>
      <geometry><cylinder radius="0.072" length="0.1825"/></geometry>
    </collision>
  </link>
  <joint name="joint_a2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2025" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="320" velocity="1.48352986"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0 0.02 0.10225" rpy="0 0 0"/>
      <mass value="5.689"/>
      <inertia ixx="0.0301020398" ixy="0" ixz="0" iyy="0.0301020398" iyz="0" izz="0.0205515125"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.068" length="0.1845"/></geometry>
    </collision>
  </link>
  <joint name="joint_a3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0 0.2045" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="176" velocity="1.74532925"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0.02 0.10775" rpy="0 0 0"/>
      <mass value="3.461"/>
      <inertia ixx="0.0182611734" ixy="0" ixz="0" iyy="0.0182611734" iyz="0" izz="0.0097340625"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.1955"/></geometry>
    </collision>
  </link>
  <joint name="joint_a4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="176" velocity="1.30899694"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0.02 0.09225" rpy="0 0 0"/>
      <mass value="4.123"/>
      <inertia ixx="0.0167463376" ixy="0" ixz="0" iyy="0.0167463376" iyz="0" izz="0.01010135"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.09225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.056" length="0.1645"/></geometry>
    </collision>
  </link>
  <joint name="joint_a5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0 0.1845" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.96705973" upper="2.96705973" effort="110" velocity="2.26892803"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0 0.015 0.10775" rpy="0 0 0"/>
      <mass value="1.564"/>
      <inertia ixx="0.00770468758" ixy="0" ixz="0" iyy="0.00770468758" iyz="0" izz="0.00330395"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.10775" rpy="0 0 0"/>
      <geometry><cylinder radius="0.052" length="0.1955"/></geometry>
    </collision>
  </link>
  <joint name="joint_a6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.2155" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.0943951" upper="2.0943951" effort="40" velocity="2.35619449"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <mass value="2.458"/>
      <inertia ixx="0.0035561115" ixy="0" ixz="0" iyy="0.0035561115" iyz="0" izz="0.0044244"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0405" rpy="0 0 0"/>
      <geometry><cylinder radius="0.048" length="0.061"/></geometry>
    </collision>
  </link>
  <joint name="joint_a7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0 0.081" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05432619" upper="3.05432619" effort="40" velocity="2.35619449"/>
    <dynamics damping="0" friction="0"/>
  </joint>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <mass value="0.265"/>
      <inertia ixx="0.00021034375" ixy="0" ixz="0" iyy="0.00021034375" iyz="0" izz="0.00033125"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.0225" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.025"/></geometry>
    </collision>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="link_7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-06"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
  <joint name="adapter_joint" type="fixed">
    <parent link="flange"/>
    <child link="probe_adapter"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="probe_adapter">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.08"/>
      <inertia ixx="3.46666667e-05" ixy="0" ixz="0" iyy="3.46666667e-05" iyz="0" izz="6.4e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.02"/></geometry>
    </collision>
  </link>
  <joint name="probe_joint" type="fixed">
    <parent link="probe_adapter"/>
    <child link="probe"/>
    <origin xyz="0 0 0.02" rpy="0 0 0"/>
  </joint>
  <link name="probe">
    <inertial>
      <origin xyz="0 0 0.07" rpy="0 0 0"/>
      <mass value="0.31"/>
      <inertia ixx="0.000529583333" ixy="0" ixz="0" iyy="0.000570916667" iyz="0" izz="8.78333333e-05"/>
    </inertial>
    <collision>
      <origin xyz="0 0 0.065" rpy="0 0 0"/>
      <geometry><box size="0.05 0.03 0.13"/></geometry>
    </collision>
    <collision name="transducer_face">
      <origin xyz="0 0 0.135" rpy="0 1.57079633 0"/>
      <geometry><cylinder radius="0.005" length="0.03"/></geometry>
    </collision>
  </link>
  <joint name="tcp_joint" type="fixed">
    <parent link="probe"/>
    <child link="tcp"/>
    <origin xyz="0 0 0.14" rpy="0 0 0"/>
  </joint>
  <link name="tcp">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1e-06"/>
      <inertia ixx="1e-09" ixy="0" ixz="0" iyy="1e-09" iyz="0" izz="1e-09"/>
    </inertial>
  </link>
</robot>
