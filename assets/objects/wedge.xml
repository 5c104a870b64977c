<!-- ramp-shaped wedge; train object. Written by assets/generate_objects.py. -->
<mujoco model="wedge">
  <compiler angle="degree"/>
  <asset>
    <material name="wedge" rgba="0.75 0.55 0.35 1" specular="0.3" shininess="0.3"/>
    <mesh name="wedge_0" vertex="-0.045 -0.035 0 0.045 -0.035 0 -0.045 0.035 0 0.045 0.035 0 -0.045 -0.035 0.045 -0.045 0.035 0.045"/>
  </asset>
  <worldbody>
    <body name="wedge">
      <geom type="mesh" mesh="wedge_0" name="wedge_0" material="wedge" mass="0.25" condim="3" friction="0.6 0.005 0.0001" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>
