<!-- long rectangular block; train object. Written by assets/generate_objects.py. -->
<mujoco model="block">
  <compiler angle="degree"/>
  <asset>
    <material name="block" rgba="0.15 0.3 0.85 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="block">
      <geom type="box" size="0.065 0.022 0.025" name="block_0" material="block" mass="0.3" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0.025"/>
    </body>
  </worldbody>
</mujoco>
