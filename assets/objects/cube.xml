<!-- 6 cm cube; train object. Written by assets/generate_objects.py. -->
<mujoco model="cube">
  <compiler angle="degree"/>
  <asset>
    <material name="cube" rgba="0.85 0.15 0.12 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="cube">
      <geom type="box" size="0.03 0.03 0.03" name="cube_0" material="cube" mass="0.2" condim="3" friction="0.6 0.005 0.0001" pos="0 0 0.03"/>
    </body>
  </worldbody>
</mujoco>
