<!-- The 2-D study's red rectangle, 10 x 5 cm and 1 cm thick, lying on the plane. It carries
     its own planar joints (x, y and a turn about z), so the scene gives it no free joint.
     Damping is the plane's friction: a poke of force F at the centre held for t seconds
     moves it F t / 2 metres (damping 2 N s/m) and comes to rest within about 0.2 s. The
     ranges keep its centre 4 cm inside the camera's view. -->
<mujoco model="rectangle">
  <compiler angle="degree"/>
  <asset>
    <material name="rectangle" rgba="0.85 0.1 0.1 1" specular="0"/>
  </asset>
  <worldbody>
    <body name="rectangle" pos="0 0 0.005">
      <joint name="x" type="slide" axis="1 0 0" damping="2" limited="true" range="-0.26 0.26"/>
      <joint name="y" type="slide" axis="0 1 0" damping="2" limited="true" range="-0.26 0.26"/>
      <joint name="yaw" type="hinge" axis="0 0 1" damping="0.01"/>
      <geom type="box" size="0.05 0.025 0.005" name="rectangle_0" material="rectangle" mass="0.1"/>
    </body>
  </worldbody>
</mujoco>
