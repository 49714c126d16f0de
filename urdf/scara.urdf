<?xml version="1.0"?>
<!-- A four-axis SCARA: two horizontal revolute joints, a downward prismatic quill (axis -z) and a
     roll about -z, with a calibration point offset on the flange. SI units. -->
<robot name="scara">
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="blue"><color rgba="0.15 0.3 0.7 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <mass value="8.0"/>
      <inertia ixx="0.126667" ixy="0" ixz="0" iyy="0.126667" iyz="0" izz="0.04"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.1" length="0.4"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.2" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.1" length="0.4"/>
      </geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.4" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="50" velocity="2"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.15 0 0.025" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00148333" ixy="0" ixz="0" iyy="0.0154167" iyz="0" izz="0.0160667"/>
    </inertial>
    <visual>
      <origin xyz="0.15 0 0.025" rpy="0 0 0"/>
      <geometry>
        <box size="0.3 0.08 0.05"/>
      </geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.15 0 0.025" rpy="0 0 0"/>
      <geometry>
        <box size="0.3 0.08 0.05"/>
      </geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.3 0 0.05" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="30" velocity="2"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.125 0 0.025" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.000925" ixy="0" ixz="0" iyy="0.008125" iyz="0" izz="0.008425"/>
    </inertial>
    <visual>
      <origin xyz="0.125 0 0.025" rpy="0 0 0"/>
      <geometry>
        <box size="0.25 0.07 0.05"/>
      </geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.125 0 0.025" rpy="0 0 0"/>
      <geometry>
        <box size="0.25 0.07 0.05"/>
      </geometry>
    </collision>
  </link>
  <joint name="quill" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0" upper="0.2" effort="100" velocity="0.5"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.3"/>
      <inertia ixx="0.0022575" ixy="0" ixz="0" iyy="0.0022575" iyz="0" izz="1.5e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.01" length="0.3"/>
      </geometry>
    </collision>
  </link>
  <joint name="roll" type="revolute">
    <parent link="link3"/>
    <child link="flange"/>
    <origin xyz="0 0 -0.15" rpy="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.0" upper="3.0" effort="5" velocity="3"/>
  </joint>
  <link name="flange">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="5.16667e-05" ixy="0" ixz="0" iyy="5.16667e-05" iyz="0" izz="9e-05"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.03" length="0.02"/>
      </geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.03" length="0.02"/>
      </geometry>
    </collision>
  </link>
  <joint name="tool_mount" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0.04 0 -0.03" rpy="0 0 0"/>
  </joint>
  <link name="tool0">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.02"/>
      <inertia ixx="2e-07" ixy="0" ixz="0" iyy="2e-07" iyz="0" izz="2e-07"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
    </collision>
  </link>
</robot>
