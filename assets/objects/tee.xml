<!-- T shape; train object. Written by assets/generate_objects.py. -->
<mujoco model="tee">
  <compiler angle="degree"/>
  <asset>
    <material name="tee" rgba="0.1 0.65 0.65 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="tee">
      <geom type="box" size="0.06 0.016 0.02" name="tee_0" material="tee" mass="0.15" condim="3" friction="0.5 0.005 0.0001" pos="0 0.04 0.02"/>
      <geom type="box" size="0.016 0.045 0.02" name="tee_1" material="tee" mass="0.15" condim="3" friction="0.5 0.005 0.0001" pos="0 -0.02 0.02"/>
    </body>
  </worldbody>
</mujoco>
