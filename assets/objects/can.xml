<!-- standing cylinder (can); train object. Written by assets/generate_objects.py. -->
<mujoco model="can">
  <compiler angle="degree"/>
  <asset>
    <material name="can" rgba="0.7 0.72 0.75 1" specular="0.3" shininess="0.3"/>
    <mesh name="can_0" vertex="0.033 0 0 0.028579 0.0165 0 0.0165 0.028579 0 2.0207e-18 0.033 0 -0.0165 0.028579 0 -0.028579 0.0165 0 -0.033 4.0413e-18 0 -0.028579 -0.0165 0 -0.0165 -0.028579 0 -6.062e-18 -0.033 0 0.0165 -0.028579 0 0.028579 -0.0165 0 0.033 0 0.09 0.028579 0.0165 0.09 0.0165 0.028579 0.09 2.0207e-18 0.033 0.09 -0.0165 0.028579 0.09 -0.028579 0.0165 0.09 -0.033 4.0413e-18 0.09 -0.028579 -0.0165 0.09 -0.0165 -0.028579 0.09 -6.062e-18 -0.033 0.09 0.0165 -0.028579 0.09 0.028579 -0.0165 0.09"/>
  </asset>
  <worldbody>
    <body name="can">
      <geom type="mesh" mesh="can_0" name="can_0" material="can" mass="0.35" condim="3" friction="0.5 0.005 0.0001" pos="0 0 0"/>
    </body>
  </worldbody>
</mujoco>
