<?xml version="1.0"?>
<!--
  The anthropometric two-link arm of Dong, Luo & Nagano (2011), Table 1
  (segment data of Fukashiro et al. 2005).

  Conventions (docs/dynamics.md):
  * The arm moves in the vertical x-z plane of the torso frame; gravity is -z.
  * q = (0, 0) is the arm straight along +x (horizontal). Both joint axes are
    -y, so a positive angle turns the arm from +x towards +z: flexion is upward.
  * Segment frames: x along the bone from the proximal joint, y the flexion
    (medio-lateral) axis, z the antero-posterior axis. In the ISB labels of the
    paper (1 antero-posterior, 2 longitudinal, 3 medio-lateral) that gives
    ixx = I22, iyy = I33 (the flexion axis), izz = I11.
  * Joint limits: shoulder -20..100 deg, elbow 0..170 deg.
-->
<robot name="biarticular_arm">
  <material name="torso_grey"><color rgba="0.55 0.55 0.6 1"/></material>
  <material name="bone"><color rgba="0.90 0.86 0.76 1"/></material>

  <link name="torso">
    <visual>
      <origin xyz="-0.06 0 -0.22" rpy="0 0 0"/>
      <geometry><box size="0.10 0.30 0.50"/></geometry>
      <material name="torso_grey"/>
    </visual>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="torso"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.3490658503988659" upper="1.7453292519943295" effort="200" velocity="20"/>
  </joint>

  <link name="upper_arm">
    <inertial>
      <origin xyz="0.1626 0 0" rpy="0 0 0"/>
      <mass value="1.98"/>
      <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.011" iyz="0" izz="0.013"/>
    </inertial>
    <visual>
      <origin xyz="0.14085 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.035" length="0.2817"/></geometry>
      <material name="bone"/>
    </visual>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.2817 0 0" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="2.9670597283903604" effort="200" velocity="20"/>
  </joint>

  <link name="forearm">
    <inertial>
      <origin xyz="0.1230 0 0" rpy="0 0 0"/>
      <mass value="1.18"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.007"/>
    </inertial>
    <visual>
      <origin xyz="0.13445 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.028" length="0.2689"/></geometry>
      <material name="bone"/>
    </visual>
  </link>

  <joint name="wrist" type="fixed">
    <parent link="forearm"/>
    <child link="hand"/>
    <origin xyz="0.2689 0 0" rpy="0 0 0"/>
  </joint>

  <link name="hand">
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><sphere radius="0.035"/></geometry>
      <material name="bone"/>
    </visual>
  </link>
</robot>
