<?xml version="1.0"?>
<!-- The IIS binocular head (Shih, Hung and Lin 1998): an X-Y table carrying pan, tilt and two
     vergence joints; each vergence link carries a nine-disk calibration plate facing +x, where
     the measurement system stands. SI units. Nominal geometry: the "drawings". -->
<robot name="iis_head">
  <material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>
  <material name="blue"><color rgba="0.15 0.3 0.7 1"/></material>
  <material name="black"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="white"><color rgba="0.95 0.95 0.95 1"/></material>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <mass value="10.0"/>
      <inertia ixx="0.210417" ixy="0" ixz="0" iyy="0.210417" iyz="0" izz="0.416667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry>
        <box size="0.5 0.5 0.05"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.025" rpy="0 0 0"/>
      <geometry>
        <box size="0.5 0.5 0.05"/>
      </geometry>
    </collision>
  </link>
  <joint name="table_x" type="prismatic">
    <parent link="base_link"/>
    <child link="table_x_link"/>
    <origin xyz="0 0 0.05" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.15" upper="0.15" effort="200" velocity="0.05"/>
    <dynamics damping="50" friction="1"/>
  </joint>
  <link name="table_x_link">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="3.0"/>
      <inertia ixx="0.040225" ixy="0" ixz="0" iyy="0.03085" iyz="0" izz="0.070625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.35 0.4 0.03"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.35 0.4 0.03"/>
      </geometry>
    </collision>
  </link>
  <joint name="table_y" type="prismatic">
    <parent link="table_x_link"/>
    <child link="table_y_link"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.15" upper="0.15" effort="200" velocity="0.05"/>
    <dynamics damping="50" friction="1"/>
  </joint>
  <link name="table_y_link">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.0189375" ixy="0" ixz="0" iyy="0.0189375" iyz="0" izz="0.0375"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.3 0.3 0.03"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.3 0.3 0.03"/>
      </geometry>
    </collision>
  </link>
  <joint name="pan" type="revolute">
    <parent link="table_y_link"/>
    <child link="pan_link"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.5707963267948966" upper="1.5707963267948966" effort="20" velocity="1.5"/>
    <dynamics damping="0.5" friction="0.05"/>
  </joint>
  <link name="pan_link">
    <inertial>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.0024" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.0012"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.04" length="0.12"/>
      </geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry>
        <cylinder radius="0.04" length="0.12"/>
      </geometry>
    </collision>
  </link>
  <joint name="tilt" type="revolute">
    <parent link="pan_link"/>
    <child link="tilt_link"/>
    <origin xyz="0 0 0.15" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="20" velocity="1.5"/>
    <dynamics damping="0.5" friction="0.05"/>
  </joint>
  <link name="tilt_link">
    <inertial>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.00970833" ixy="0" ixz="0" iyy="0.000375" iyz="0" izz="0.00993333"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.06 0.34 0.03"/>
      </geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.015" rpy="0 0 0"/>
      <geometry>
        <box size="0.06 0.34 0.03"/>
      </geometry>
    </collision>
  </link>
  <joint name="verge_left" type="revolute">
    <parent link="tilt_link"/>
    <child link="verge_left_link"/>
    <origin xyz="0 0.125 0.03" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="5" velocity="2.0"/>
    <dynamics damping="0.1" friction="0.02"/>
  </joint>
  <link name="verge_left_link">
    <inertial>
      <origin xyz="0.0175 0 0.02" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000136667" ixy="0" ixz="0" iyy="0.000240833" iyz="0" izz="0.000270833"/>
    </inertial>
    <visual>
      <origin xyz="0.0175 0 0.02" rpy="0 0 0"/>
      <geometry>
        <box size="0.075 0.05 0.04"/>
      </geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.0175 0 0.02" rpy="0 0 0"/>
      <geometry>
        <box size="0.075 0.05 0.04"/>
      </geometry>
    </collision>
  </link>
  <joint name="plate_left_mount" type="fixed">
    <parent link="verge_left_link"/>
    <child link="plate_left"/>
    <origin xyz="0.06 0 0.02" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="plate_left">
    <inertial>
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="5.34667e-05" ixy="0" ixz="0" iyy="5.34667e-05" iyz="0" izz="0.000106667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <geometry>
        <box size="0.08 0.08 0.004"/>
      </geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <geometry>
        <box size="0.08 0.08 0.004"/>
      </geometry>
    </collision>
  </link>
  <joint name="verge_right" type="revolute">
    <parent link="tilt_link"/>
    <child link="verge_right_link"/>
    <origin xyz="0 -0.125 0.03" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="5" velocity="2.0"/>
    <dynamics damping="0.1" friction="0.02"/>
  </joint>
  <link name="verge_right_link">
    <inertial>
      <origin xyz="0.0175 0 0.02" rpy="0 0 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.000136667" ixy="0" ixz="0" iyy="0.000240833" iyz="0" izz="0.000270833"/>
    </inertial>
    <visual>
      <origin xyz="0.0175 0 0.02" rpy="0 0 0"/>
      <geometry>
        <box size="0.075 0.05 0.04"/>
      </geometry>
      <material name="blue"/>
    </visual>
    <collision>
      <origin xyz="0.0175 0 0.02" rpy="0 0 0"/>
      <geometry>
        <box size="0.075 0.05 0.04"/>
      </geometry>
    </collision>
  </link>
  <joint name="plate_right_mount" type="fixed">
    <parent link="verge_right_link"/>
    <child link="plate_right"/>
    <origin xyz="0.06 0 0.02" rpy="0 1.5707963267948966 0"/>
  </joint>
  <link name="plate_right">
    <inertial>
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="5.34667e-05" ixy="0" ixz="0" iyy="5.34667e-05" iyz="0" izz="0.000106667"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <geometry>
        <box size="0.08 0.08 0.004"/>
      </geometry>
      <material name="white"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.002" rpy="0 0 0"/>
      <geometry>
        <box size="0.08 0.08 0.004"/>
      </geometry>
    </collision>
  </link>
</robot>
