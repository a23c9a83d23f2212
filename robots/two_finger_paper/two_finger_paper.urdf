<?xml version='1.0' encoding='utf-8'?>
<robot name="two_finger_paper">
  <link name="palm">
    <inertial>
      <origin xyz="0 0.05 -0.025" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000104166666667" ixy="0" ixz="0" iyy="6.16666666667e-05" iyz="0" izz="0.000124166666667"/>
    </inertial>
    <visual name="palm_visual">
      <geometry>
        <box size="0.07 0.1 0.05"/>
      </geometry>
      <origin xyz="0 0.05 -0.025" rpy="0 0 0"/>
      <material name="palm"/>
    </visual>
    <collision name="palm_collision">
      <geometry>
        <box size="0.07 0.1 0.05"/>
      </geometry>
      <origin xyz="0 0.05 -0.025" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f1_proximal">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.034"/>
      <inertia ixx="4.25e-07" ixy="0" ixz="0" iyy="7.083e-06" iyz="0" izz="7.083e-06"/>
    </inertial>
    <visual name="f1_proximal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.05"/>
      </geometry>
      <origin xyz="0.025 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f1_proximal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.05"/>
      </geometry>
      <origin xyz="0.025 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f1_intermediate">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="1.875e-07" ixy="0" ixz="0" iyy="1.125e-06" iyz="0" izz="1.125e-06"/>
    </inertial>
    <visual name="f1_intermediate_visual">
      <geometry>
        <cylinder radius="0.005" length="0.03"/>
      </geometry>
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f1_intermediate_collision">
      <geometry>
        <cylinder radius="0.005" length="0.03"/>
      </geometry>
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f1_distal">
    <inertial>
      <origin xyz="0.01 0 0" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.5e-07" ixy="0" ixz="0" iyy="4e-07" iyz="0" izz="4e-07"/>
    </inertial>
    <visual name="f1_distal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.02"/>
      </geometry>
      <origin xyz="0.01 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <visual name="f1_tip_visual">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <material name="tip"/>
    </visual>
    <collision name="f1_distal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.02"/>
      </geometry>
      <origin xyz="0.01 0 0" rpy="0 1.57079632679 0"/>
    </collision>
    <collision name="f1_tip_collision">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f1_tip"/>
  <link name="f2_proximal">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.034"/>
      <inertia ixx="4.25e-07" ixy="0" ixz="0" iyy="7.083e-06" iyz="0" izz="7.083e-06"/>
    </inertial>
    <visual name="f2_proximal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.05"/>
      </geometry>
      <origin xyz="0.025 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f2_proximal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.05"/>
      </geometry>
      <origin xyz="0.025 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f2_intermediate">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="1.875e-07" ixy="0" ixz="0" iyy="1.125e-06" iyz="0" izz="1.125e-06"/>
    </inertial>
    <visual name="f2_intermediate_visual">
      <geometry>
        <cylinder radius="0.005" length="0.03"/>
      </geometry>
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f2_intermediate_collision">
      <geometry>
        <cylinder radius="0.005" length="0.03"/>
      </geometry>
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f2_distal">
    <inertial>
      <origin xyz="0.01 0 0" rpy="0 0 0"/>
      <mass value="0.012"/>
      <inertia ixx="1.5e-07" ixy="0" ixz="0" iyy="4e-07" iyz="0" izz="4e-07"/>
    </inertial>
    <visual name="f2_distal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.02"/>
      </geometry>
      <origin xyz="0.01 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <visual name="f2_tip_visual">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <material name="tip"/>
    </visual>
    <collision name="f2_distal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.02"/>
      </geometry>
      <origin xyz="0.01 0 0" rpy="0 1.57079632679 0"/>
    </collision>
    <collision name="f2_tip_collision">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f2_tip"/>
  <joint name="f1_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f1_proximal"/>
    <origin xyz="0.035 0.1 -0.025" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f1_pip" type="revolute">
    <parent link="f1_proximal"/>
    <child link="f1_intermediate"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f1_dip" type="revolute">
    <parent link="f1_intermediate"/>
    <child link="f1_distal"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f1_tip_joint" type="fixed">
    <parent link="f1_distal"/>
    <child link="f1_tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="f2_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f2_proximal"/>
    <origin xyz="-0.035 0.1 -0.025" rpy="-3.14159265359 0 -3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f2_pip" type="revolute">
    <parent link="f2_proximal"/>
    <child link="f2_intermediate"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f2_dip" type="revolute">
    <parent link="f2_intermediate"/>
    <child link="f2_distal"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f2_tip_joint" type="fixed">
    <parent link="f2_distal"/>
    <child link="f2_tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/>
  </joint>
  <material name="palm">
    <color rgba="0.55 0.57 0.6 1"/>
  </material>
  <material name="phalanx">
    <color rgba="0.2 0.45 0.8 1"/>
  </material>
  <material name="tip">
    <color rgba="0.95 0.55 0.15 1"/>
  </material>
</robot>
