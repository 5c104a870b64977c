<!--
  The poking world: a wooden arena on a table, a Baxter-style robot whose finger does all
  poking, and a Kinect-like RGB-D camera looking down at the arena.

  Frame: origin at the centre of the table top (z = 0), x to the right and y away from the
  robot as seen by the camera. The arena's inner faces are at |x|, |y| = 0.3 m.

  Geom groups: 0 table and wall visuals, 1 objects (added by poke_jax.sim.scene),
  2 scenery the Kinect never sees (robot, table frame, floor), 3 collision-only
  (invisible), 4 the finger.
  Collision bits: static world contype 1 / conaffinity 1, finger contype 2 / conaffinity 0,
  objects contype 1 / conaffinity 3, so the finger touches objects only.
-->
<mujoco model="poke_arena">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast" iterations="6" ls_iterations="8"
          cone="pyramidal">
    <flag eulerdamp="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.3 0.3 0.3" diffuse="0.5 0.5 0.5"/>
  </visual>

  <default>
    <geom contype="1" conaffinity="1" solref="0.01 1" solimp="0.95 0.99 0.001"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="0"/>
    </default>
    <default class="robot">
      <geom contype="0" conaffinity="0" group="2" material="baxter_red"/>
    </default>
  </default>

  <asset>
    <texture name="wood" type="2d" file="textures/wood.png"/>
    <material name="wood" texture="wood" texrepeat="2 2" texuniform="true" specular="0.1"/>
    <material name="wall_wood" texture="wood" texrepeat="6 6" texuniform="true" rgba="0.85 0.8 0.75 1"
              specular="0.1"/>
    <material name="floor" rgba="0.35 0.36 0.38 1"/>
    <material name="table_frame" rgba="0.3 0.3 0.32 1"/>
    <material name="baxter_red" rgba="0.7 0.1 0.1 1" specular="0.4"/>
    <material name="baxter_dark" rgba="0.15 0.15 0.17 1" specular="0.4"/>
    <material name="finger" rgba="0.12 0.12 0.12 1" specular="0.5"/>
    <material name="invisible" rgba="1 1 1 0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0.3 -0.4 1.5" dir="-0.25 0.35 -1" diffuse="0.75 0.75 0.75"
           castshadow="true"/>

    <!-- Table top (collision and look) and its frame. -->
    <geom name="table" type="plane" size="0.5 0.5 0.02" material="wood" condim="3" friction="0.5 0.005 0.0001"/>
    <geom name="table_slab" class="visual" group="2" type="box" pos="0 0 -0.026" size="0.5 0.5 0.025" material="table_frame"/>
    <geom name="floor" class="visual" group="2" type="plane" pos="0 0 -0.75" size="3 3 0.1" material="floor"/>
    <geom name="table_leg0" class="visual" group="2" type="box" pos="0.45 0.45 -0.4" size="0.03 0.03 0.35" material="table_frame"/>
    <geom name="table_leg1" class="visual" group="2" type="box" pos="-0.45 0.45 -0.4" size="0.03 0.03 0.35" material="table_frame"/>
    <geom name="table_leg2" class="visual" group="2" type="box" pos="0.45 -0.45 -0.4" size="0.03 0.03 0.35" material="table_frame"/>
    <geom name="table_leg3" class="visual" group="2" type="box" pos="-0.45 -0.45 -0.4" size="0.03 0.03 0.35" material="table_frame"/>

    <!-- Arena walls: infinite collision planes at the inner faces, wooden boxes for the look. -->
    <geom name="wall_px" type="plane" pos="0.3 0 0.05" euler="0 -90 0" size="0.05 0.3 0.01" material="invisible" group="3"/>
    <geom name="wall_nx" type="plane" pos="-0.3 0 0.05" euler="0 90 0" size="0.05 0.3 0.01" material="invisible" group="3"/>
    <geom name="wall_py" type="plane" pos="0 0.3 0.05" euler="90 0 0" size="0.3 0.05 0.01" material="invisible" group="3"/>
    <geom name="wall_ny" type="plane" pos="0 -0.3 0.05" euler="-90 0 0" size="0.3 0.05 0.01" material="invisible" group="3"/>
    <geom name="wall_px_look" class="visual" type="box" pos="0.32 0 0.04" size="0.02 0.34 0.04" material="wall_wood"/>
    <geom name="wall_nx_look" class="visual" type="box" pos="-0.32 0 0.04" size="0.02 0.34 0.04" material="wall_wood"/>
    <geom name="wall_py_look" class="visual" type="box" pos="0 0.32 0.04" size="0.3 0.02 0.04" material="wall_wood"/>
    <geom name="wall_ny_look" class="visual" type="box" pos="0 -0.32 0.04" size="0.3 0.02 0.04" material="wall_wood"/>

    <!-- Kinect-like RGB-D camera on a boom from the robot's head mast, looking straight down
         at the arena, which fills its view: 0.33 m either side of the centre at the table. -->
    <camera name="kinect" pos="0 0 1.0" xyaxes="1 0 0 0 1 0" fovy="36.53"/>
    <!-- An oblique view from the head mast, as the paper's Kinect saw its table: the arena
         fills about 80% of its width, less at the far side (render.camera=kinect_oblique). -->
    <camera name="kinect_oblique" pos="0 -0.36 0.95" xyaxes="1 0 0 0 0.94 0.342" fovy="42"/>
    <camera name="overview" pos="1.45 -1.55 1.05" xyaxes="0.73 0.683 0 -0.27 0.29 0.918" fovy="50"/>

    <!-- Baxter-style robot: scenery only, outside the Kinect's view. -->
    <body name="baxter" pos="0 -0.78 0">
      <geom name="pedestal" class="robot" type="box" pos="0 0 -0.55" size="0.22 0.22 0.2" material="baxter_dark"/>
      <geom name="pedestal_column" class="robot" type="capsule" fromto="0 0 -0.35 0 0 0.05" size="0.08" material="baxter_dark"/>
      <geom name="torso" class="robot" type="box" pos="0 0 0.28" size="0.16 0.12 0.24"/>
      <geom name="shoulders" class="robot" type="capsule" fromto="-0.24 0 0.5 0.24 0 0.5" size="0.07"/>
      <geom name="mast" class="robot" type="capsule" fromto="0 0.05 0.52 0 0.34 0.95" size="0.02" material="baxter_dark"/>
      <geom name="camera_boom" class="robot" type="capsule" fromto="0 0.34 0.95 0 0.78 1.07" size="0.015" material="baxter_dark"/>
      <geom name="kinect_box" class="robot" type="box" pos="0 0.78 1.05" size="0.12 0.03 0.025" material="baxter_dark"/>
      <geom name="head_screen" class="robot" type="box" pos="0 0.1 0.72" size="0.11 0.02 0.08" material="baxter_dark"/>
      <geom name="right_upper_arm" class="robot" type="capsule" fromto="0.24 0 0.5 0.33 0.2 0.62" size="0.055"/>
      <geom name="right_forearm" class="robot" type="capsule" fromto="0.33 0.2 0.62 0.12 0.2 0.75" size="0.045"/>
      <geom name="left_upper_arm" class="robot" type="capsule" fromto="-0.24 0 0.5 -0.35 0.08 0.25" size="0.055"/>
      <geom name="left_forearm" class="robot" type="capsule" fromto="-0.35 0.08 0.25 -0.3 0.3 0.05" size="0.045"/>
    </body>

    <!-- The end effector: a gripper finger servoed in Cartesian space (x, y, z position actuators).
         Its frame is at the table centre; joint z is the finger's height. -->
    <body name="finger" pos="0 0 0" gravcomp="1">
      <joint name="finger_x" type="slide" axis="1 0 0" range="-1 1" damping="2" armature="0.05"/>
      <joint name="finger_y" type="slide" axis="0 1 0" range="-1.2 1" damping="2" armature="0.05"/>
      <joint name="finger_z" type="slide" axis="0 0 1" range="-0.05 1" damping="2" armature="0.05"/>
      <geom name="finger_tip" type="capsule" fromto="0 0 0.022 0 0 0.16" size="0.012" mass="0.3"
            contype="2" conaffinity="0" group="4" material="finger" condim="3" friction="0.3 0.005 0.0001"/>
      <geom name="gripper_palm" type="box" pos="0 0 0.2" size="0.05 0.02 0.04" mass="0.2"
            contype="0" conaffinity="0" group="4" material="baxter_dark"/>
      <geom name="gripper_cuff" type="capsule" fromto="0 0 0.24 0 0 0.34" size="0.03" mass="0.2"
            contype="0" conaffinity="0" group="4" material="baxter_red"/>
    </body>
  </worldbody>

  <actuator>
    <position name="finger_x" joint="finger_x" kp="4000" kv="120" ctrlrange="-1 1" forcerange="-80 80"/>
    <position name="finger_y" joint="finger_y" kp="4000" kv="120" ctrlrange="-1.2 1" forcerange="-80 80"/>
    <position name="finger_z" joint="finger_z" kp="4000" kv="120" ctrlrange="-0.05 1" forcerange="-80 80"/>
  </actuator>
</mujoco>
