<?xml version='1.0' encoding='utf-8'?>
<robot name="five_finger">
  <link name="palm">
    <inertial>
      <origin xyz="0 0.05 -0.04" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000136666666667" ixy="0" ixz="0" iyy="0.000106666666667" iyz="0" izz="0.000136666666667"/>
    </inertial>
    <visual name="palm_visual">
      <geometry>
        <box size="0.08 0.1 0.08"/>
      </geometry>
      <origin xyz="0 0.05 -0.04" rpy="0 0 0"/>
      <material name="palm"/>
    </visual>
    <collision name="palm_collision">
      <geometry>
        <box size="0.08 0.1 0.08"/>
      </geometry>
      <origin xyz="0 0.05 -0.04" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f1_proximal">
    <inertial>
      <origin xyz="0.0225 0 0" rpy="0 0 0"/>
      <mass value="0.027"/>
      <inertia ixx="3.375e-07" ixy="0" ixz="0" iyy="4.725e-06" iyz="0" izz="4.725e-06"/>
    </inertial>
    <visual name="f1_proximal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.045"/>
      </geometry>
      <origin xyz="0.0225 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f1_proximal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.045"/>
      </geometry>
      <origin xyz="0.0225 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f1_intermediate">
    <inertial>
      <origin xyz="0.0125 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="1.875e-07" ixy="0" ixz="0" iyy="8.75e-07" iyz="0" izz="8.75e-07"/>
    </inertial>
    <visual name="f1_intermediate_visual">
      <geometry>
        <cylinder radius="0.005" length="0.025"/>
      </geometry>
      <origin xyz="0.0125 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f1_intermediate_collision">
      <geometry>
        <cylinder radius="0.005" length="0.025"/>
      </geometry>
      <origin xyz="0.0125 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f1_distal">
    <inertial>
      <origin xyz="0.009 0 0" rpy="0 0 0"/>
      <mass value="0.0108"/>
      <inertia ixx="1.35e-07" ixy="0" ixz="0" iyy="3.591e-07" iyz="0" izz="3.591e-07"/>
    </inertial>
    <visual name="f1_distal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.018"/>
      </geometry>
      <origin xyz="0.009 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <visual name="f1_tip_visual">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.018 0 0" rpy="0 0 0"/>
      <material name="tip"/>
    </visual>
    <collision name="f1_distal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.018"/>
      </geometry>
      <origin xyz="0.009 0 0" rpy="0 1.57079632679 0"/>
    </collision>
    <collision name="f1_tip_collision">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.018 0 0" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f1_tip"/>
  <link name="f2_proximal">
    <inertial>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="3.75e-07" ixy="0" ixz="0" iyy="6.4375e-06" iyz="0" izz="6.4375e-06"/>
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
      <mass value="0.018"/>
      <inertia ixx="2.25e-07" ixy="0" ixz="0" iyy="1.4625e-06" iyz="0" izz="1.4625e-06"/>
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
      <inertia ixx="1.5e-07" ixy="0" ixz="0" iyy="4.75e-07" iyz="0" izz="4.75e-07"/>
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
  <link name="f3_proximal">
    <inertial>
      <origin xyz="0.0235 0 0" rpy="0 0 0"/>
      <mass value="0.0282"/>
      <inertia ixx="3.525e-07" ixy="0" ixz="0" iyy="5.3674e-06" iyz="0" izz="5.3674e-06"/>
    </inertial>
    <visual name="f3_proximal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.047"/>
      </geometry>
      <origin xyz="0.0235 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f3_proximal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.047"/>
      </geometry>
      <origin xyz="0.0235 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f3_intermediate">
    <inertial>
      <origin xyz="0.014 0 0" rpy="0 0 0"/>
      <mass value="0.0168"/>
      <inertia ixx="2.1e-07" ixy="0" ixz="0" iyy="1.2026e-06" iyz="0" izz="1.2026e-06"/>
    </inertial>
    <visual name="f3_intermediate_visual">
      <geometry>
        <cylinder radius="0.005" length="0.028"/>
      </geometry>
      <origin xyz="0.014 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f3_intermediate_collision">
      <geometry>
        <cylinder radius="0.005" length="0.028"/>
      </geometry>
      <origin xyz="0.014 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f3_distal">
    <inertial>
      <origin xyz="0.0095 0 0" rpy="0 0 0"/>
      <mass value="0.0114"/>
      <inertia ixx="1.425e-07" ixy="0" ixz="0" iyy="4.142e-07" iyz="0" izz="4.142e-07"/>
    </inertial>
    <visual name="f3_distal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.019"/>
      </geometry>
      <origin xyz="0.0095 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <visual name="f3_tip_visual">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.019 0 0" rpy="0 0 0"/>
      <material name="tip"/>
    </visual>
    <collision name="f3_distal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.019"/>
      </geometry>
      <origin xyz="0.0095 0 0" rpy="0 1.57079632679 0"/>
    </collision>
    <collision name="f3_tip_collision">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.019 0 0" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f3_tip"/>
  <link name="f4_proximal">
    <inertial>
      <origin xyz="0.019 0 0" rpy="0 0 0"/>
      <mass value="0.0228"/>
      <inertia ixx="2.85e-07" ixy="0" ixz="0" iyy="2.8861e-06" iyz="0" izz="2.8861e-06"/>
    </inertial>
    <visual name="f4_proximal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.038"/>
      </geometry>
      <origin xyz="0.019 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f4_proximal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.038"/>
      </geometry>
      <origin xyz="0.019 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f4_intermediate">
    <inertial>
      <origin xyz="0.011 0 0" rpy="0 0 0"/>
      <mass value="0.0132"/>
      <inertia ixx="1.65e-07" ixy="0" ixz="0" iyy="6.149e-07" iyz="0" izz="6.149e-07"/>
    </inertial>
    <visual name="f4_intermediate_visual">
      <geometry>
        <cylinder radius="0.005" length="0.022"/>
      </geometry>
      <origin xyz="0.011 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f4_intermediate_collision">
      <geometry>
        <cylinder radius="0.005" length="0.022"/>
      </geometry>
      <origin xyz="0.011 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f4_distal">
    <inertial>
      <origin xyz="0.008 0 0" rpy="0 0 0"/>
      <mass value="0.0096"/>
      <inertia ixx="1.2e-07" ixy="0" ixz="0" iyy="2.648e-07" iyz="0" izz="2.648e-07"/>
    </inertial>
    <visual name="f4_distal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.016"/>
      </geometry>
      <origin xyz="0.008 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <visual name="f4_tip_visual">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.016 0 0" rpy="0 0 0"/>
      <material name="tip"/>
    </visual>
    <collision name="f4_distal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.016"/>
      </geometry>
      <origin xyz="0.008 0 0" rpy="0 1.57079632679 0"/>
    </collision>
    <collision name="f4_tip_collision">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.016 0 0" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f4_tip"/>
  <link name="f5_proximal">
    <inertial>
      <origin xyz="0.02 0 0" rpy="0 0 0"/>
      <mass value="0.024"/>
      <inertia ixx="3e-07" ixy="0" ixz="0" iyy="3.35e-06" iyz="0" izz="3.35e-06"/>
    </inertial>
    <visual name="f5_proximal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.04"/>
      </geometry>
      <origin xyz="0.02 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f5_proximal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.04"/>
      </geometry>
      <origin xyz="0.02 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f5_intermediate">
    <inertial>
      <origin xyz="0.015 0 0" rpy="0 0 0"/>
      <mass value="0.018"/>
      <inertia ixx="2.25e-07" ixy="0" ixz="0" iyy="1.4625e-06" iyz="0" izz="1.4625e-06"/>
    </inertial>
    <visual name="f5_intermediate_visual">
      <geometry>
        <cylinder radius="0.005" length="0.03"/>
      </geometry>
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <collision name="f5_intermediate_collision">
      <geometry>
        <cylinder radius="0.005" length="0.03"/>
      </geometry>
      <origin xyz="0.015 0 0" rpy="0 1.57079632679 0"/>
    </collision>
  </link>
  <link name="f5_distal">
    <inertial>
      <origin xyz="0.0125 0 0" rpy="0 0 0"/>
      <mass value="0.015"/>
      <inertia ixx="1.875e-07" ixy="0" ixz="0" iyy="8.75e-07" iyz="0" izz="8.75e-07"/>
    </inertial>
    <visual name="f5_distal_visual">
      <geometry>
        <cylinder radius="0.005" length="0.025"/>
      </geometry>
      <origin xyz="0.0125 0 0" rpy="0 1.57079632679 0"/>
      <material name="phalanx"/>
    </visual>
    <visual name="f5_tip_visual">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
      <material name="tip"/>
    </visual>
    <collision name="f5_distal_collision">
      <geometry>
        <cylinder radius="0.005" length="0.025"/>
      </geometry>
      <origin xyz="0.0125 0 0" rpy="0 1.57079632679 0"/>
    </collision>
    <collision name="f5_tip_collision">
      <geometry>
        <sphere radius="0.005"/>
      </geometry>
      <origin xyz="0.025 0 0" rpy="0 0 0"/>
    </collision>
  </link>
  <link name="f5_tip"/>
  <joint name="f1_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f1_proximal"/>
    <origin xyz="0.04 0.1 -0.067" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f1_pip" type="revolute">
    <parent link="f1_proximal"/>
    <child link="f1_intermediate"/>
    <origin xyz="0.045 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f1_dip" type="revolute">
    <parent link="f1_intermediate"/>
    <child link="f1_distal"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f1_tip_joint" type="fixed">
    <parent link="f1_distal"/>
    <child link="f1_tip"/>
    <origin xyz="0.018 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="f2_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f2_proximal"/>
    <origin xyz="0.04 0.1 -0.049" rpy="0 0 0"/>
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
  <joint name="f3_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f3_proximal"/>
    <origin xyz="0.04 0.1 -0.031" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f3_pip" type="revolute">
    <parent link="f3_proximal"/>
    <child link="f3_intermediate"/>
    <origin xyz="0.047 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f3_dip" type="revolute">
    <parent link="f3_intermediate"/>
    <child link="f3_distal"/>
    <origin xyz="0.028 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f3_tip_joint" type="fixed">
    <parent link="f3_distal"/>
    <child link="f3_tip"/>
    <origin xyz="0.019 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="f4_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f4_proximal"/>
    <origin xyz="0.04 0.1 -0.013" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f4_pip" type="revolute">
    <parent link="f4_proximal"/>
    <child link="f4_intermediate"/>
    <origin xyz="0.038 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f4_dip" type="revolute">
    <parent link="f4_intermediate"/>
    <child link="f4_distal"/>
    <origin xyz="0.022 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f4_tip_joint" type="fixed">
    <parent link="f4_distal"/>
    <child link="f4_tip"/>
    <origin xyz="0.016 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="f5_mcp" type="revolute">
    <parent link="palm"/>
    <child link="f5_proximal"/>
    <origin xyz="-0.04 0.1 -0.04" rpy="-3.14159265359 0 -3.14159265359"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f5_pip" type="revolute">
    <parent link="f5_proximal"/>
    <child link="f5_intermediate"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f5_dip" type="revolute">
    <parent link="f5_intermediate"/>
    <child link="f5_distal"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="10" velocity="10" lower="-1.57079632679" upper="1.57079632679"/>
  </joint>
  <joint name="f5_tip_joint" type="fixed">
    <parent link="f5_distal"/>
    <child link="f5_tip"/>
    <origin xyz="0.025 0 0" rpy="0 0 0"/>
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
