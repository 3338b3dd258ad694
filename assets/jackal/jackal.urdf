<?xml version="1.0"?>
<!-- Clearpath Jackal, written from the published figures of jackal_description (BSD-3) with
     primitive shapes only (see DESIGN.md section 4). Lengths in m, masses in kg.
     base_link is 0.0635 m above the ground (wheel radius 0.098 - wheel z 0.0345).
     The laser link sits at the Hokuyo UTM-30LX focal point, 0.30 m above the ground. -->
<robot name="jackal">
  <link name="base_link">
    <inertial>
      <origin xyz="0.012 0.002 0.067" rpy="0 0 0"/>
      <mass value="16.523"/>
      <inertia ixx="0.3136" ixy="-0.0008" ixz="0.0164" iyy="0.3922" iyz="-0.0009" izz="0.4485"/>
    </inertial>
  </link>

  <link name="chassis_link">
    <visual>
      <origin xyz="0 0 0.092" rpy="0 0 0"/>
      <geometry><box size="0.420 0.310 0.184"/></geometry>
      <material name="dark_grey"><color rgba="0.2 0.2 0.2 1.0"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.092" rpy="0 0 0"/>
      <geometry><box size="0.420 0.310 0.184"/></geometry>
    </collision>
  </link>
  <joint name="chassis_joint" type="fixed">
    <parent link="base_link"/>
    <child link="chassis_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- wheels: radius 0.098, width 0.040, mass 0.477; continuous joints about y -->
  <link name="front_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.0013"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
      <material name="black"><color rgba="0.05 0.05 0.05 1.0"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
    </collision>
  </link>
  <joint name="front_left_wheel" type="continuous">
    <parent link="chassis_link"/>
    <child link="front_left_wheel_link"/>
    <origin xyz="0.131 0.1878 0.0345" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="front_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.0013"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
    </collision>
  </link>
  <joint name="front_right_wheel" type="continuous">
    <parent link="chassis_link"/>
    <child link="front_right_wheel_link"/>
    <origin xyz="0.131 -0.1878 0.0345" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="rear_left_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.0013"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
    </collision>
  </link>
  <joint name="rear_left_wheel" type="continuous">
    <parent link="chassis_link"/>
    <child link="rear_left_wheel_link"/>
    <origin xyz="-0.131 0.1878 0.0345" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <link name="rear_right_wheel_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.477"/>
      <inertia ixx="0.0013" ixy="0" ixz="0" iyy="0.0024" iyz="0" izz="0.0013"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
      <material name="black"/>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry><cylinder radius="0.098" length="0.040"/></geometry>
    </collision>
  </link>
  <joint name="rear_right_wheel" type="continuous">
    <parent link="chassis_link"/>
    <child link="rear_right_wheel_link"/>
    <origin xyz="-0.131 -0.1878 0.0345" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>

  <!-- front accessory mount on the top plate -->
  <link name="front_mount"/>
  <joint name="front_mount_joint" type="fixed">
    <parent link="chassis_link"/>
    <child link="front_mount"/>
    <origin xyz="0.12 0 0.184" rpy="0 0 0"/>
  </joint>

  <!-- Hokuyo UTM-30LX: 0.37 kg body on the mount; laser frame at the focal point
       (0.30 m above ground = 0.2365 m above base_link = 0.0525 m above the mount). -->
  <link name="laser_mount_link">
    <inertial>
      <origin xyz="0 0 0.0435" rpy="0 0 0"/>
      <mass value="0.37"/>
      <inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0002"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.0435" rpy="0 0 0"/>
      <geometry><box size="0.060 0.060 0.087"/></geometry>
      <material name="orange"><color rgba="0.9 0.5 0.1 1.0"/></material>
    </visual>
    <collision>
      <origin xyz="0 0 0.0435" rpy="0 0 0"/>
      <geometry><box size="0.060 0.060 0.087"/></geometry>
    </collision>
  </link>
  <joint name="laser_mount_joint" type="fixed">
    <parent link="front_mount"/>
    <child link="laser_mount_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="laser"/>
  <joint name="laser_joint" type="fixed">
    <parent link="front_mount"/>
    <child link="laser"/>
    <origin xyz="0 0 0.0525" rpy="0 0 0"/>
  </joint>
</robot>
