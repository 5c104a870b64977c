<!-- triangular prism; train object. Written by assets/generate_objects.py. -->
<mujoco model="triangle">
  <compiler angle="degree"/>
  <asset>
    <material name="triangle" rgba="0.95 0.4 0.6 1" specular="0.3" shininess="0.3"/>
    <mesh name="triangle_0" vertex="3.0616e-18 0.05 0 -0.043301 -0.025 0 0.043301 -0.025 0 3.0616e-18 0.05 0.04 -0.043301 -0.025 0.04 0.043301 -0.025 0.04"/>
  </asset>
  <worldbody>
    <body name="triangle">
      <geom type="mesh" mesh="triangle_0" name="triangle_0" material="triangle" mass="0.2" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>
