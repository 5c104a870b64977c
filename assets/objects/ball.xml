<!-- ball (rolling friction); train object. Written by assets/generate_objects.py. -->
<mujoco model="ball">
  <compiler angle="degree"/>
  <asset>
    <material name="ball" rgba="1 0.5 0.05 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="ball">
      <geom type="sphere" size="0.034" name="ball_0" material="ball" mass="0.15" condim="6" friction="0.7 0.005 0.002" pos="0 0 0.034"/>
    </body>
  </worldbody>
</mujoco>
