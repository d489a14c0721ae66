<!--
  Peg-in-hole scene: a square peg standing on the table and a block with a square hole 1 mm
  wider than the peg on each side, both within the UR3e's reach, for force-mode insertion
  (spiral search) tests.

  The arm is not in this file (physics/scene.py); positions are drawn for the UR3e (0.5 m
  reach, rtde_emu:layout_reach) and scaled for bigger arms; the TCP is the fingertips'
  centre and the payload the Hand-E's own.

    peg    20 x 20 mm square, 60 mm tall, 65 g (aluminium), upright at ( 0.10, -0.30), top 60 mm
    hole   22 x 22 mm square, 30 mm deep, in a 100 x 100 x 30 mm block centred at (-0.10, -0.30)

  Peg and block are smooth (friction 0.2, milled aluminium), so a peg pressed on the
  block's top slides over it instead of tilting in the grasp; the Hand-E's pads (1.2) hold it.

  Grasp the peg 15 mm below its top (TCP z = 0.045 with the tool pointing down), lift it,
  bring it over the hole and press down in force mode: the peg's tip meets the block's top at
  z = 0.030 (TCP z = 0.075) and drops in once it is within 1 mm of the hole's centre.
-->
<mujoco model="peg_in_hole">
  <!-- elliptic friction cones: a grasped peg pressed on the block does not creep in the pads -->
  <option cone="elliptic"/>
  <!-- laid out for an arm of 0.5 m reach (UR3e); scaled for the others (physics/scene.py) -->
  <custom>
    <numeric name="rtde_emu:layout_reach" data="0.5"/>
    <!-- the installation's TCP: the centre between the Hand-E's fingertips (site tcp), as
         the Robotiq URCap sets it; poses read and commanded are the fingertips' -->
    <numeric name="rtde_emu:tcp" data="0 0 0.15 0 0 0"/>
  </custom>

  <statistic center="0 0 0.2" extent="1.0"/>

  <visual>
    <global offwidth="1280" offheight="960" azimuth="150" elevation="-25"/>
    <headlight diffuse="0.35 0.35 0.35" ambient="0.25 0.25 0.25" specular="0 0 0"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.62 0.70 0.78" rgb2="0.20 0.23 0.27"
             width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.30 0.32 0.34" rgb2="0.24 0.26 0.28"
             width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="table_top" rgba="0.72 0.60 0.45 1"/>
    <material name="table_leg" rgba="0.30 0.30 0.32 1"/>
    <material name="cube" rgba="0.85 0.15 0.12 1"/>
  </asset>

  <worldbody>
    <light name="top" pos="0.2 0 2.0" dir="0 0 -1" directional="true" diffuse="0.55 0.55 0.55"
           specular="0.1 0.1 0.1"/>
    <geom name="floor" type="plane" size="3 3 0.05" pos="0 0 -0.76" material="floor"/>
    <!-- fixed camera for the live view (HTTP 4242); the wrist camera comes with the arm -->
    <camera name="overview" pos="0.75 -0.95 0.65" xyaxes="0.80 0.60 0 -0.26 0.35 0.90" fovy="50"/>

    <!-- 1.4 m x 1.4 m table around the robot (beyond its 0.65 m reach with the Hand-E), top
         surface at z = 0; the robot base stands on it -->
    <body name="table" pos="0 0 0">
      <geom name="table_top" type="box" size="0.7 0.7 0.02" pos="0 0 -0.02"
            material="table_top" friction="0.8 0.005 0.0001"/>
      <geom name="table_leg_1" type="box" size="0.025 0.025 0.36" pos="0.65 0.65 -0.40"
            material="table_leg" contype="0" conaffinity="0"/>
      <geom name="table_leg_2" type="box" size="0.025 0.025 0.36" pos="0.65 -0.65 -0.40"
            material="table_leg" contype="0" conaffinity="0"/>
      <geom name="table_leg_3" type="box" size="0.025 0.025 0.36" pos="-0.65 0.65 -0.40"
            material="table_leg" contype="0" conaffinity="0"/>
      <geom name="table_leg_4" type="box" size="0.025 0.025 0.36" pos="-0.65 -0.65 -0.40"
            material="table_leg" contype="0" conaffinity="0"/>
    </body>

    <!-- the block with the hole: four walls around a 22 mm square -->
    <body name="hole_block" pos="-0.10 -0.30 0">
      <geom name="hole_wall_px" type="box" size="0.0195 0.05 0.015" pos="0.0305 0 0.015" rgba="0.35 0.45 0.60 1" friction="0.2 0.005 0.0001"/>
      <geom name="hole_wall_nx" type="box" size="0.0195 0.05 0.015" pos="-0.0305 0 0.015" rgba="0.35 0.45 0.60 1" friction="0.2 0.005 0.0001"/>
      <geom name="hole_wall_py" type="box" size="0.011 0.0195 0.015" pos="0 0.0305 0.015" rgba="0.35 0.45 0.60 1" friction="0.2 0.005 0.0001"/>
      <geom name="hole_wall_ny" type="box" size="0.011 0.0195 0.015" pos="0 -0.0305 0.015" rgba="0.35 0.45 0.60 1" friction="0.2 0.005 0.0001"/>
    </body>
    <body name="peg" pos="0.10 -0.30 0.03">
      <freejoint name="peg_free"/>
      <geom name="peg" type="box" size="0.010 0.010 0.030" mass="0.065" rgba="0.80 0.65 0.20 1"
            friction="0.2 0.005 0.0001"/>
    </body>
  </worldbody>
</mujoco>
