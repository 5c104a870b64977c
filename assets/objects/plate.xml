<!-- flat plate; train object. Written by assets/generate_objects.py. -->
<mujoco model="plate">
  <compiler angle="degree"/>
  <asset>
    <material name="plate" rgba="0.95 0.85 0.2 1" specular="0.3" shininess="0.3"/>
  </asset>
  <worldbody>
    <body name="plate">
      <geom type="box" size="0.05 0.04 0.013" name="plate_0" material="plate" mass="0.15" condim="3" friction="0.4 0.005 0.0001" pos="0 0 0.013"/>
    </body>
  </worldbody>
</mujoco>
