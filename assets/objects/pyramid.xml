<!-- square pyramid; novel object. Written by assets/generate_objects.py. -->
<mujoco model="pyramid">
  <compiler angle="degree"/>
  <asset>
    <material name="pyramid" rgba="0.9 0.75 0.1 1" specular="0.3" shininess="0.3"/>
    <mesh name="pyramid_0" vertex="-0.045 -0.045 0 0.045 -0.045 0 -0.045 0.045 0 0.045 0.045 0 0 0 0.06"/>
  </asset>
  <worldbody>
    <body name="pyramid">
      <geom type="mesh" mesh="pyramid_0" name="pyramid_0" material="pyramid" mass="0.2" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>
