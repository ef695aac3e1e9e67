<?xml version="1.0"?>
<!--
  SCORBOT-ER VII (Eshed Robotec), 5 revolute axes, with a wrist F/T sensor (NITTA UFS-3012A)
  and a spherical probe tool (r = 5 mm), for the scorbot-sim contour-tracking testbed.

  SOURCES. [M] ER VII user manual, 2nd ed. 1998 (geometry, axis ranges, payload, reach).
           [CAD] public CAD-derived model (link masses; motors are not in the CAD).
           [P] the paper (probe radius 5 mm, sensor model).   [A] assumption (ours).
  Units: SI (m, kg, rad, N, N*m, rad/s). Every link frame is parallel to its joint frame.

  ===================================== CONVENTIONS ======================================
  Base frame (link base_link): origin at the centre of the base plate, on the floor;
  z up, x forward (towards the workpiece), y = z cross x (to the left seen from behind the arm).

  ZERO CONFIGURATION (all joints 0): the arm is stretched STRAIGHT FORWARD along +x:
  upper arm, forearm, wrist and tool all horizontal, the tool axis pointing along +x.
  base_link .. wrist have frames parallel to the base frame at zero; from flange on, the
  frame z axis is the tool (approach) axis, pointing out of the flange towards the tool tip.
  At zero the tool centre (link tool_centre) is at
      x = 0.050 + 0.300 + 0.250 + 0.251 = 0.851 m (the manual's reach [M]),  y = 0,  z = 0.3585 m.

  AXIS SIGNS:
    q1 base        axis +z of the base      q1 > 0 turns the arm counter-clockwise seen from above
    q2 shoulder    axis -y                  q2 > 0 raises the upper arm   (elevation angle)
    q3 elbow       axis -y                  q3 > 0 raises the forearm relative to the upper arm
    q4 wrist_pitch axis -y                  q4 > 0 raises the tool relative to the forearm
    q5 wrist_roll  axis +z of the flange    right-handed about the outgoing tool axis
  So q2, q2+q3, q2+q3+q4 are the absolute elevations of upper arm, forearm and tool, and
  (with c2 = cos q2, c23 = cos(q2+q3), c234 = cos(q2+q3+q4), s.. likewise)
      r = 0.050 + 0.300 c2 + 0.250 c23 + 0.251 c234        (horizontal distance from the z axis)
      z = 0.3585 + 0.300 s2 + 0.250 s23 + 0.251 s234
      x = r cos q1,   y = r sin q1,   tool axis = (c1 c234, s1 c234, s234)
  for the tool centre (probe centre). q5 only spins the tool about its own axis.

  TOOL POINTING STRAIGHT DOWN (q2 + q3 + q4 = -pi/2), verified by hand and by a script:
      q = (q1, q2, q3, q4, q5) = (0, +30 deg, -90 deg, -30 deg, 0)
        = (0, 0.5235988, -1.5707963, -0.5235988, 0) rad     ("elbow up")
      r = 0.050 + 0.300 cos30 + 0.250 cos(-60) + 0 = 0.050 + 0.259808 + 0.125 = 0.434808 m
      z = 0.3585 + 0.300 sin30 + 0.250 sin(-60) - 0.251 = 0.3585 + 0.150 - 0.216506 - 0.251
        = 0.040994 m
      => tool centre at (0.434808, 0, 0.040994) m; lowest point of the probe at z = 0.035994 m.
      The tool frame is then Rx(pi) in the base frame: tool x = +x, y = -y, z = -z (down).
  Closed-form IK for tool-down at a tool-centre point (x, y, z), elbow up:
      q1 = atan2(y, x);  wr = hypot(x, y) - 0.050;  wz = z + 0.251 - 0.3585   (wrist pitch axis)
      q3 = -acos((wr^2 + wz^2 - 0.300^2 - 0.250^2) / (2 * 0.300 * 0.250))
      q2 = atan2(wz, wr) - atan2(0.250 sin q3, 0.300 + 0.250 cos q3);   q4 = -pi/2 - q2 - q3
  The whole work box x in [0.30, 0.50] m, y in [-0.10, 0.10] m, z in [0, 0.10] m is reachable
  tool-down (elbow up) inside the limits below, needing q1 in [-18.4, 18.4] deg,
  q2 in [14.7, 51.4] deg, q3 in [-126.8, -61.9] deg, q4 in [-52.2, 3.3] deg (checked on a 10 mm
  grid by composing the URDF transforms).

  SPLIT OF THE 251 mm WRIST-PITCH-AXIS -> TOOL-CENTRE DISTANCE [M: 251 mm to the gripper tip]:
      wrist pitch axis -> wrist roll joint      0.050 m  [A] (wrist housing)
      roll joint       -> flange face           0.026 m  [A] (roll flange)
      flange face      -> sensor measuring face 0.030 m  [A] (UFS-3012A thickness, no datasheet)
      measuring face   -> probe centre          0.145 m  [A] (adapter plate 10 + stylus 130 + r 5)
                                          sum = 0.251 m  [M]

  MASSES: base 3.56, body 9.79, upper_arm 5.45, forearm 2.19 [CAD]; the CAD's 0.24 kg "wrist
  flange" is split wrist 0.16 + flange 0.08 [A]; the CAD gripper (1.59 kg) is replaced by the
  sensor 0.25 kg [A] + tool 0.12 kg [A] = 0.37 kg. Robot total 21.6 kg (CAD has no motors).

  INERTIAS, about the centre of mass, axes parallel to the link frame (rapier3d-urdf ignores
  the rpy of <inertial><origin>, so it is kept 0 everywhere). Uniform solids of the visual size:
      box a x b x c (along x, y, z):  Ixx = m(b^2+c^2)/12, Iyy = m(a^2+c^2)/12, Izz = m(a^2+b^2)/12
      solid cylinder r, h along z:    Ixx = Iyy = m(3r^2+h^2)/12,  Izz = m r^2/2
      solid sphere r:                 I = 2 m r^2 / 5
      composite (tool): parallel axis I = sum_i [ I_i + m_i ((d_i.d_i) E - d_i d_i^T) ]
  All products of inertia are 0; all moments are positive and satisfy the triangle inequality.

  COLLISION GEOMETRY: boxes/cylinders smaller than the visuals, leaving gaps at every joint
  so that adjacent links never overlap anywhere inside the joint limits (separating-axis check
  in the x-z plane over each range, 1 deg steps: body/upper_arm >= 4.1 mm, upper_arm/forearm
  >= 5.4 mm, forearm/wrist >= 17 mm; wrist/flange 6 mm and flange/ft_sensor 3 mm along the
  axis). The tool collides with its probe sphere ONLY (r = 5 mm [P]); the stylus (r = 4 mm)
  and adapter are visual-only, so the only contact with the workpiece is the probe, as in the
  paper.

  LIMITS: positions from the manual's ranges [M] (the split of each range about our zero is
  [A]). effort / velocity are ESTIMATES [A] for 127:1 (axes 1-3) and 65:1 (wrist) harmonic
  drives: about 2.5-3x the static gravity torque at full stretch with the 2 kg payload
  (shoulder 37, elbow 14, pitch 5 N*m); velocity ~ 3000 rpm motor / ratio, derated
  (1.5 rad/s * 0.85 m ~ 1.3 m/s, above the 1 m/s path-speed spec [M]).

  NOTES FOR rapier3d-urdf 0.36: URDF effort/velocity are ignored by the loader (kept here for
  our own servo model); set make_roots_fixed = true or base_link falls; tool_centre is an empty
  leaf link and is DROPPED by the default squeeze_empty_fixed_links = true: take the tool centre
  as the `tool` link pose * translation (0, 0, 0.145).
  ==========================================================================================
-->
<robot name="scorbot_er7">

  <material name="eshed_orange"><color rgba="0.93 0.45 0.10 1"/></material>
  <material name="dark_grey"><color rgba="0.25 0.25 0.25 1"/></material>
  <material name="aluminium"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="steel"><color rgba="0.55 0.57 0.60 1"/></material>

  <!-- =============================== base_link (fixed base) =============================== -->
  <link name="base_link">
    <!-- Envelope of the fixed base housing: solid cylinder r 0.110 m, h 0.140 m standing on the
         floor [A: size estimated]; its top (z = 0.140) carries the waist bearing. -->
    <inertial>
      <origin xyz="0 0 0.070" rpy="0 0 0"/>                     <!-- cylinder centre [A] -->
      <mass value="3.56"/>                                       <!-- [CAD] -->
      <!-- cylinder: Ixx = Iyy = 3.56(3*0.11^2 + 0.14^2)/12, Izz = 3.56*0.11^2/2 -->
      <inertia ixx="0.016584" ixy="0" ixz="0" iyy="0.016584" iyz="0" izz="0.021538"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.070" rpy="0 0 0"/>
      <geometry><cylinder radius="0.110" length="0.140"/></geometry>   <!-- [A] -->
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.070" rpy="0 0 0"/>
      <geometry><cylinder radius="0.110" length="0.140"/></geometry>   <!-- = visual -->
    </collision>
  </link>

  <!-- q1: base / waist. Vertical axis; 250 deg range centred on the forward direction [M]. -->
  <joint name="base" type="revolute">
    <parent link="base_link"/>
    <child link="body"/>
    <origin xyz="0 0 0.140" rpy="0 0 0"/>        <!-- on the z axis at the top of the base [A] -->
    <axis xyz="0 0 1"/>                           <!-- q1 > 0: counter-clockwise from above -->
    <!-- +-125 deg = 250 deg [M]; effort/velocity are estimates for a 127:1 harmonic drive [A] -->
    <limit lower="-2.181662" upper="2.181662" effort="60" velocity="1.5"/>
  </joint>

  <!-- ================================== body (waist) ====================================== -->
  <link name="body">
    <!-- Frame on the base axis, 0.140 m above the floor. Housing: box 0.20 x 0.20 x 0.26 m
         from z = 0 to 0.26 [A: size estimated], enclosing the shoulder axis at
         (0.050, 0, 0.2185) = base plate to shoulder 0.3585 m [M], forward offset 0.050 m [M]. -->
    <inertial>
      <origin xyz="0 0 0.130" rpy="0 0 0"/>                     <!-- box centre [A] -->
      <mass value="9.79"/>                                       <!-- [CAD] -->
      <!-- box 0.20 x 0.20 x 0.26: Ixx = Iyy = 9.79(0.20^2 + 0.26^2)/12, Izz = 9.79(0.20^2+0.20^2)/12 -->
      <inertia ixx="0.087784" ixy="0" ixz="0" iyy="0.087784" iyz="0" izz="0.065267"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.130" rpy="0 0 0"/>
      <geometry><box size="0.20 0.20 0.26"/></geometry>          <!-- [A] -->
      <material name="eshed_orange"/>
    </visual>
    <collision>
      <!-- z from 0.005 to 0.255: 5 mm gap above the base; front face x = 0.100 stays clear of
           the upper arm's collision box down to q2 = -40 deg [A] -->
      <origin xyz="0 0 0.130" rpy="0 0 0"/>
      <geometry><box size="0.20 0.20 0.25"/></geometry>
    </collision>
  </link>

  <!-- q2: shoulder. Horizontal axis; 170 deg range [M], split -40 .. +130 deg [A]. -->
  <joint name="shoulder" type="revolute">
    <parent link="body"/>
    <child link="upper_arm"/>
    <!-- 0.3585 m above the base plate [M] (0.140 + 0.2185), 0.050 m forward of the base axis [M] -->
    <origin xyz="0.050 0 0.2185" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>                          <!-- q2 > 0 raises the upper arm -->
    <!-- -40 .. +130 deg [M range, A split]; effort/velocity: 127:1 harmonic drive estimate [A]
         (static gravity torque at full stretch with 2 kg payload ~ 37 N*m) -->
    <limit lower="-0.698132" upper="2.268928" effort="100" velocity="1.5"/>
  </joint>

  <!-- =================================== upper_arm ======================================= -->
  <link name="upper_arm">
    <!-- Frame on the shoulder axis, x along the arm. Box 0.30 x 0.09 x 0.08 m from the
         shoulder to the elbow axis (0.300 m [M]); section [A]. -->
    <inertial>
      <origin xyz="0.150 0 0" rpy="0 0 0"/>                     <!-- mid-length [A] -->
      <mass value="5.45"/>                                       <!-- [CAD] -->
      <!-- box 0.30 x 0.09 x 0.08 -->
      <inertia ixx="0.006585" ixy="0" ixz="0" iyy="0.043782" iyz="0" izz="0.044554"/>
    </inertial>
    <visual>
      <origin xyz="0.150 0 0" rpy="0 0 0"/>
      <geometry><box size="0.30 0.09 0.08"/></geometry>
      <material name="eshed_orange"/>
    </visual>
    <collision>
      <!-- x from 0.100 to 0.215: clear of the body (>= 4.1 mm, worst at q2 = -40 deg) and of
           the forearm (>= 5.4 mm, worst at q3 = -135 deg) over the whole range [A] -->
      <origin xyz="0.1575 0 0" rpy="0 0 0"/>
      <geometry><box size="0.115 0.09 0.07"/></geometry>
    </collision>
  </link>

  <!-- q3: elbow. Horizontal axis parallel to the shoulder; 225 deg range [M], split -135 .. +90 [A]. -->
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.300 0 0" rpy="0 0 0"/>         <!-- upper arm length 0.300 m [M] -->
    <axis xyz="0 -1 0"/>                          <!-- q3 > 0 raises the forearm -->
    <!-- -135 .. +90 deg = 225 deg [M range, A split: biased to "elbow up" so that tool-down
         poses as close as 0.30 m to the base (q3 = -122 deg) stay inside the range];
         127:1 harmonic drive estimate [A] (static gravity torque at full stretch with
         2 kg payload ~ 14 N*m) -->
    <limit lower="-2.356194" upper="1.570796" effort="50" velocity="1.5"/>
  </joint>

  <!-- ==================================== forearm ========================================= -->
  <link name="forearm">
    <!-- Frame on the elbow axis, x along the forearm. Box 0.25 x 0.07 x 0.06 m to the wrist
         pitch axis (0.250 m [M]; 0.050 + 0.300 + 0.250 + 0.251 = 0.851 m reach [M]). -->
    <inertial>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>                     <!-- mid-length [A] -->
      <mass value="2.19"/>                                       <!-- [CAD] -->
      <!-- box 0.25 x 0.07 x 0.06 -->
      <inertia ixx="0.001551" ixy="0" ixz="0" iyy="0.012063" iyz="0" izz="0.012301"/>
    </inertial>
    <visual>
      <origin xyz="0.125 0 0" rpy="0 0 0"/>
      <geometry><box size="0.25 0.07 0.06"/></geometry>
      <material name="eshed_orange"/>
    </visual>
    <collision>
      <!-- x from 0.085 to 0.190: 0.085 m past the elbow axis, 0.060 m short of the pitch
           axis [A] -->
      <origin xyz="0.1375 0 0" rpy="0 0 0"/>
      <geometry><box size="0.105 0.07 0.06"/></geometry>
    </collision>
  </link>

  <!-- q4: wrist pitch. Horizontal axis parallel to the elbow; 180 deg range [M], centred [A]. -->
  <joint name="wrist_pitch" type="revolute">
    <parent link="forearm"/>
    <child link="wrist"/>
    <origin xyz="0.250 0 0" rpy="0 0 0"/>         <!-- forearm length 0.250 m [M] -->
    <axis xyz="0 -1 0"/>                          <!-- q4 > 0 raises the tool -->
    <!-- +-90 deg = 180 deg [M range, A centring]; 65:1 harmonic drive estimate [A]
         (static gravity torque with 2 kg payload ~ 5 N*m) -->
    <limit lower="-1.570796" upper="1.570796" effort="15" velocity="3.0"/>
  </joint>

  <!-- ================================= wrist (pitch) ====================================== -->
  <link name="wrist">
    <!-- Frame on the wrist pitch axis, x along the tool axis. Housing box 0.08 x 0.07 x 0.06 m
         from x = -0.030 to 0.050 (the roll joint) [A]. -->
    <inertial>
      <origin xyz="0.010 0 0" rpy="0 0 0"/>                     <!-- box centre [A] -->
      <mass value="0.16"/>                                       <!-- [A: 2/3 of CAD wrist flange 0.24] -->
      <!-- box 0.08 x 0.07 x 0.06 -->
      <inertia ixx="0.00011333" ixy="0" ixz="0" iyy="0.00013333" iyz="0" izz="0.00015067"/>
    </inertial>
    <visual>
      <origin xyz="0.010 0 0" rpy="0 0 0"/>
      <geometry><box size="0.08 0.07 0.06"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <!-- x from -0.030 to 0.045: every point within 0.054 m of the pitch axis, so it never
           reaches the forearm box (0.060 m away); 5 mm short of the flange [A] -->
      <origin xyz="0.0075 0 0" rpy="0 0 0"/>
      <geometry><box size="0.075 0.07 0.06"/></geometry>
    </collision>
  </link>

  <!-- q5: wrist roll, about the tool axis; 360 deg [M]. The joint frame is rotated so that its
       z is the tool axis (= wrist x) and, with the tool pointing down, tool x = base x:
       R = Rz(0) Ry(-pi/2) Rx(pi) = [[0,0,1],[0,-1,0],[1,0,0]] (columns = flange x, y, z in the
       wrist frame: flange x = wrist z, flange y = -wrist y, flange z = wrist x). -->
  <joint name="wrist_roll" type="revolute">
    <parent link="wrist"/>
    <child link="flange"/>
    <origin xyz="0.050 0 0" rpy="3.14159265358979 -1.5707963267949 0"/>  <!-- 0.050 m [A] -->
    <axis xyz="0 0 1"/>                           <!-- right-handed about the outgoing tool axis -->
    <!-- +-180 deg = 360 deg [M]; 65:1 harmonic drive estimate [A] -->
    <limit lower="-3.141593" upper="3.141593" effort="10" velocity="3.0"/>
  </joint>

  <!-- ================================= flange (roll) ====================================== -->
  <link name="flange">
    <!-- Frame on the roll axis, z = tool axis. Disc r 0.030 m, 0.026 m thick; the flange
         (mounting) face is at z = 0.026, i.e. 0.076 m from the pitch axis [A]. -->
    <inertial>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>                     <!-- disc centre [A] -->
      <mass value="0.08"/>                                       <!-- [A: 1/3 of CAD wrist flange 0.24] -->
      <!-- cylinder r 0.030, h 0.026 -->
      <inertia ixx="0.000022507" ixy="0" ixz="0" iyy="0.000022507" iyz="0" izz="0.000036"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>
      <geometry><cylinder radius="0.030" length="0.026"/></geometry>
      <material name="aluminium"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.013" rpy="0 0 0"/>                     <!-- z 0.001 .. 0.025 [A] -->
      <geometry><cylinder radius="0.030" length="0.024"/></geometry>
    </collision>
  </link>

  <!-- F/T sensor, bolted to the flange face. The sensor frame origin is the sensor's MEASURING
       FACE (the tool-side face, 0.030 m above the flange face), axes = flange axes (z along
       the tool axis, out of the flange). -->
  <joint name="ft_sensor_mount" type="fixed">
    <parent link="flange"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0.056" rpy="0 0 0"/>         <!-- flange face 0.026 + thickness 0.030 [A] -->
  </joint>

  <!-- ================================== ft_sensor ========================================= -->
  <link name="ft_sensor">
    <!-- NITTA UFS-3012A: no public datasheet. ASSUMED body: cylinder r 0.030 m (diameter 60 mm),
         0.030 m thick, 0.25 kg (a solid aluminium cylinder of this size is 0.23 kg) [A].
         The body occupies z = -0.030 .. 0 in this frame. -->
    <inertial>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>                    <!-- mid-thickness [A] -->
      <mass value="0.25"/>                                       <!-- [A] -->
      <!-- cylinder r 0.030, h 0.030 -->
      <inertia ixx="0.000075" ixy="0" ixz="0" iyy="0.000075" iyz="0" izz="0.0001125"/>
    </inertial>
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.030" length="0.030"/></geometry>
      <material name="dark_grey"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>                    <!-- z -0.028 .. -0.002 [A] -->
      <geometry><cylinder radius="0.030" length="0.026"/></geometry>
    </collision>
  </link>

  <!-- Tool, bolted to the sensor's measuring face: the tool frame coincides with the sensor
       frame (z along the tool axis). Kept as its own link so that the simulator can replace
       this fixed joint by a compliant sensor element. -->
  <joint name="tool_mount" type="fixed">
    <parent link="ft_sensor"/>
    <child link="tool"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <!-- ===================================== tool =========================================== -->
  <link name="tool">
    <!-- Adapter plate: aluminium cylinder r 0.025, z 0 .. 0.010 [A]
         Stylus:        steel cylinder r 0.004, z 0.010 .. 0.140 [A]
         Probe:         steel sphere r 0.005 [P], centre z = 0.145 = tool centre [A: 0.251 split]
         Mass 0.12 kg [A] (0.108 kg as solid Al 2700 / steel 7850 kg/m^3, +11 % for screws),
         shared in proportion to the solid masses: plate 0.0587, stylus 0.0568, probe 0.0045 kg.
         COM z = sum(m_i z_i)/m = 0.043426 m. Composite inertia about the COM (parallel axis):
           Ixx = Iyy = sum m_i[(3r_i^2+h_i^2)/12 or 2r_i^2/5] + m_i (z_i - 0.043426)^2 = 2.8006e-4
           Izz = 0.0587*0.025^2/2 + 0.0568*0.004^2/2 + 2*0.0045*0.005^2/5   = 1.8836e-5 -->
    <inertial>
      <origin xyz="0 0 0.043426" rpy="0 0 0"/>
      <mass value="0.12"/>
      <inertia ixx="0.00028006" ixy="0" ixz="0" iyy="0.00028006" iyz="0" izz="0.000018836"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.005" rpy="0 0 0"/>
      <geometry><cylinder radius="0.025" length="0.010"/></geometry>  <!-- adapter plate [A] -->
      <material name="aluminium"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.075" rpy="0 0 0"/>
      <geometry><cylinder radius="0.004" length="0.130"/></geometry>  <!-- stylus [A] -->
      <material name="steel"/>
    </visual>
    <visual>
      <origin xyz="0 0 0.145" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>                   <!-- probe, r 5 mm [P] -->
      <material name="steel"/>
    </visual>
    <collision>
      <!-- the ONLY tool collider: the probe sphere, r = 0.005 m [P], centred on the tool point -->
      <origin xyz="0 0 0.145" rpy="0 0 0"/>
      <geometry><sphere radius="0.005"/></geometry>
    </collision>
  </link>

  <!-- Tool centre point = probe centre, 0.145 m along the tool axis from the measuring face
       (wrist pitch axis -> here = 0.050 + 0.026 + 0.030 + 0.145 = 0.251 m [M]). -->
  <joint name="tool_centre_joint" type="fixed">
    <parent link="tool"/>
    <child link="tool_centre"/>
    <origin xyz="0 0 0.145" rpy="0 0 0"/>
  </joint>

  <!-- Empty frame (no mass, no geometry): dropped by rapier3d-urdf's default squeeze. -->
  <link name="tool_centre"/>

</robot>
