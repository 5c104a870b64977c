<!-- L shape; train object. Written by assets/generate_objects.py. -->
<mujoco model="ell">
  <compiler angle="degree"/>
  <asset>
    <material name="ell" rgba="0.6 0.2 0.7 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="ell">
      <geom type="box" size="0.06 0.016 0.02" name="ell_0" material="ell" mass="0.15" condim="3" friction="0.5 0.005 0.0001" pos="0 -0.03 0.02"/>
      <geom type="box" size="0.016 0.046 0.02" name="ell_1" material="ell" mass="0.15" condim="3" friction="0.5 0.005 0.0001" pos="-0.044 0.032 0.02"/>
    </body>
  </worldbody>
</mujoco>
