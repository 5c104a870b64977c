<!-- hammer lying flat; train object. Written by assets/generate_objects.py. -->
<mujoco model="hammer">
  <compiler angle="degree"/>
  <asset>
    <material name="hammer" rgba="0.55 0.35 0.2 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="hammer">
      <geom type="box" size="0.075 0.012 0.012" name="hammer_0" material="hammer" mass="0.225" condim="3" friction="0.5 0.005 0.0001" pos="-0.02 0 0.012"/>
      <geom type="box" size="0.016 0.045 0.02" name="hammer_1" material="hammer" mass="0.225" condim="3" friction="0.5 0.005 0.0001" pos="0.07 0 0.02"/>
    </body>
  </worldbody>
</mujoco>
